"""The paper's figures for a :class:`fxtc.SimulationResult` (matplotlib).

Every function returns a :class:`matplotlib.figure.Figure` built without
:mod:`matplotlib.pyplot`: nothing is shown, no backend is selected and no global figure
registry is touched, so the functions work under any backend (including Agg) and in worker
processes. Save a figure with ``fig.savefig(path)``, or all of them with
:func:`save_figures`. The functions that draw a single axes accept ``ax=`` to draw into an
axes of the caller's figure (and then return that figure).

A result without samples (a start refused at the first sample) cannot be plotted: every
function, :func:`save_figures` included, raises :class:`fxtc.errors.InputError` before it
draws or writes anything.

Long runs are drawn from a min/max envelope of at most ``max_points`` samples per line,
which keeps every peak visible.

=========================  ====================================================
function                   paper figure
=========================  ====================================================
:func:`plot_tracking_error`  tracking error ``z_1`` (Figs. 1, 6)
:func:`plot_control_input`   control input (Figs. 2, 7)
:func:`plot_tracking`        ``x_1`` with ``xd`` and the bound (Figs. 3, 8)
:func:`plot_states`          ``x_2`` (and ``x_3``) with bounds (Figs. 4, 9)
:func:`plot_theta_hat`       adaptive estimates ``Theta_hat_i`` (Figs. 5, 10)
=========================  ====================================================
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
import numpy.typing as npt

from fxtc._atomic import write_with
from fxtc.errors import InputError

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from fxtc.simulation import SimulationResult

__all__ = [
    "FIGURES",
    "envelope",
    "figure_of",
    "plot_all",
    "plot_control_input",
    "plot_states",
    "plot_theta_hat",
    "plot_tracking",
    "plot_tracking_error",
    "save_figures",
]

_MAX_POINTS = 4000

_Plot = TypeVar("_Plot", bound=Callable[..., Any])


def envelope(
    t: npt.ArrayLike, y: npt.ArrayLike, max_points: int = _MAX_POINTS
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Reduce a long signal to its per-bucket minima and maxima, in time order.

    Parameters
    ----------
    t : array_like
        ``(K,)`` sample times.
    y : array_like
        ``(K,)`` values.
    max_points : int, optional
        Upper bound on the number of points returned (``>= 4``).

    Returns
    -------
    t_out, y_out : numpy.ndarray
        The original arrays if ``K <= max_points``, else the minimum and the maximum of each of
        ``max_points // 2`` buckets (global extrema are preserved exactly).
    """
    tt = np.asarray(t, dtype=np.float64)
    yy = np.asarray(y, dtype=np.float64)
    if max_points < 4:
        raise ValueError(f"max_points = {max_points}: must be >= 4")
    k = tt.shape[0]
    if k <= max_points:
        return tt, yy
    buckets = max_points // 2
    size = -(-k // buckets)  # ceil
    pad = buckets * size - k
    yp = np.concatenate([yy, np.full(pad, yy[-1])]).reshape(buckets, size)
    base = np.arange(buckets) * size
    imin = np.minimum(base + np.argmin(yp, axis=1), k - 1)
    imax = np.minimum(base + np.argmax(yp, axis=1), k - 1)
    idx = np.unique(np.concatenate([imin, imax, [0, k - 1]]))
    return tt[idx], yy[idx]


def _check_result(result: SimulationResult) -> None:
    """Refuse a result without samples (nothing to draw)."""
    if len(result) == 0:
        why = "" if result.violation is None else f": stopped at sample 0 ({result.violation.kind})"
        raise InputError(f"result: no sample to plot{why}", argument="result")


def figure_of(ax: Axes) -> Figure:
    """Return the figure that holds an axes.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        An axes of the caller's.

    Returns
    -------
    matplotlib.figure.Figure
        Its (root) figure.

    Raises
    ------
    fxtc.errors.InputError
        If the axes belongs to no figure.
    """
    fig = ax.get_figure(root=True)
    if fig is None:
        raise InputError("ax: belongs to no figure", argument="ax")
    return fig


def _new_figure(
    result: SimulationResult, rows: int = 1, ax: Axes | None = None
) -> tuple[Figure, Any]:
    """Check the result; return a new figure with ``rows`` axes, or the figure of ``ax``."""
    _check_result(result)
    if ax is not None:
        if rows != 1:
            raise InputError(f"ax: this figure needs {rows} axes", argument="ax")
        return figure_of(ax), [ax]
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 2.6 + 1.9 * rows), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    return fig, axes


def _mark_fault(ax: Axes, result: SimulationResult) -> None:
    if result.T0 is not None and len(result) and result.t[0] <= result.T0 <= result.t[-1]:
        ax.axvline(
            result.T0,
            color="0.5",
            linestyle=":",
            linewidth=1.0,
            label=f"fault, T0 = {result.T0:g} s",
        )


def _mark_violation(ax: Axes, result: SimulationResult) -> None:
    if result.violation is not None:
        ax.axvline(
            result.violation.time,
            color="red",
            linestyle="-.",
            linewidth=1.0,
            label=f"stopped: {result.violation.kind}",
        )


def _label(result: SimulationResult, i: int) -> str:
    names = result.info.get("state_names") or [f"x{j + 1}" for j in range(result.x.shape[1])]
    units = result.info.get("state_units") or [""] * result.x.shape[1]
    unit = units[i] if i < len(units) else ""
    return f"{names[i]} [{unit}]" if unit else str(names[i])


def _finish(fig: Figure, axes: Any, title: str | None) -> Figure:
    axes[-1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize="small")
    if title:
        if len(axes) == 1 and fig.axes != list(axes):
            axes[0].set_title(title)  # the caller's figure: title the axes only
        else:
            fig.suptitle(title)
    return fig


_SECTIONS = """
    Parameters
    ----------
    result : SimulationResult
        A closed-loop run.
    title : str, optional
        Figure title.
    ax : matplotlib.axes.Axes, optional
        Draw into this axes instead of a new figure{ax_note}.

    Returns
    -------
    matplotlib.figure.Figure
        {returns}

    Raises
    ------
    fxtc.errors.InputError
        The result has no sample{raises_note}.
"""


def _documented(returns: str, ax_note: str = "", raises_note: str = "") -> Callable[[_Plot], _Plot]:
    """Append the sections shared by the figure functions to a one-line docstring."""

    def decorate(fn: _Plot) -> _Plot:
        extra = _SECTIONS.format(returns=returns, ax_note=ax_note, raises_note=raises_note)
        fn.__doc__ = (fn.__doc__ or "").rstrip() + "\n" + extra
        return fn

    return decorate


def _single_axes(
    result: SimulationResult,
    title: str | None,
    ax: Axes | None,
    ylabel: str,
    draw: Callable[[Axes], object],
) -> Figure:
    """Draw one axes: the curves of ``draw``, the fault onset, a violation, the labels."""
    fig, axes = _new_figure(result, 1, ax)
    draw(axes[0])
    _mark_fault(axes[0], result)
    _mark_violation(axes[0], result)
    axes[0].set_ylabel(ylabel)
    return _finish(fig, axes, title)


def _bounds(ax: Axes, result: SimulationResult, i: int) -> None:
    """Draw ``+-kc_i`` when the plant has state bounds."""
    if result.state_bounds is not None:
        kc = result.state_bounds[i]
        ax.axhline(kc, color="k", linewidth=0.8, linestyle="--", label=f"bound +-{kc:g}")
        ax.axhline(-kc, color="k", linewidth=0.8, linestyle="--")


@_documented(
    "One axes with ``z_1`` and the fault onset (the barrier ``kb_1`` is usually far outside\n"
    "        the range of ``z_1``; :func:`plot_states` draws the state bounds)."
)
def plot_tracking_error(
    result: SimulationResult, title: str | None = None, *, ax: Axes | None = None
) -> Figure:
    """Tracking error ``z_1 = x_1 - xd`` over time (paper Figs. 1 and 6)."""

    def draw(a: Axes) -> None:
        a.plot(*envelope(result.t, result.z[:, 0]), label="z1", linewidth=1.0)

    return _single_axes(result, title, ax, "tracking error z1", draw)


@_documented("One axes with the input applied by the zero-order hold.")
def plot_control_input(
    result: SimulationResult, title: str | None = None, *, ax: Axes | None = None
) -> Figure:
    """Physical control input over time (paper Figs. 2 and 7)."""
    name = result.info.get("input_name", "u")
    unit = result.info.get("input_unit", "")

    def draw(a: Axes) -> None:
        a.plot(*envelope(result.t, result.v), label=name, linewidth=1.0, drawstyle="steps-post")

    ylabel = f"control input {name}" + (f" [{unit}]" if unit else "")
    return _single_axes(result, title, ax, ylabel, draw)


@_documented("One axes with ``x_1``, ``xd`` and ``+-kc_1`` (when the plant has state bounds).")
def plot_tracking(
    result: SimulationResult, title: str | None = None, *, ax: Axes | None = None
) -> Figure:
    """State ``x_1`` against the reference ``xd`` and the constraint (paper Figs. 3 and 8)."""

    def draw(a: Axes) -> None:
        a.plot(*envelope(result.t, result.xd[:, 0]), "--", label="xd", linewidth=1.0)
        a.plot(*envelope(result.t, result.x[:, 0]), label=_label(result, 0), linewidth=1.0)
        _bounds(a, result, 0)

    return _single_axes(result, title, ax, _label(result, 0), draw)


@_documented(
    "One axes per state ``x_i``, ``i >= 2`` (physical units), with ``+-kc_i``.",
    ax_note="; only for a second-order plant (one axes)",
    raises_note=", or ``ax`` is given for a plant of order 3 or more",
)
def plot_states(
    result: SimulationResult, title: str | None = None, *, ax: Axes | None = None
) -> Figure:
    """States ``x_2 .. x_n`` with their constraints (paper Figs. 4 and 9)."""
    nx = result.x.shape[1]
    fig, axes = _new_figure(result, max(nx - 1, 1), ax)
    for row, i in enumerate(range(1, nx)):
        a = axes[row]
        a.plot(*envelope(result.t, result.x[:, i]), label=_label(result, i), linewidth=1.0)
        _bounds(a, result, i)
        _mark_fault(a, result)
        _mark_violation(a, result)
        a.set_ylabel(_label(result, i))
    return _finish(fig, axes, title)


@_documented("One axes with every ``Theta_hat_i``.")
def plot_theta_hat(
    result: SimulationResult, title: str | None = None, *, ax: Axes | None = None
) -> Figure:
    """Adaptive estimates ``Theta_hat_i`` over time (paper Figs. 5 and 10)."""

    def draw(a: Axes) -> None:
        for i in range(result.theta_hat.shape[1]):
            line = envelope(result.t, result.theta_hat[:, i])
            a.plot(*line, label=f"Theta_hat{i + 1}", linewidth=1.0)

    return _single_axes(result, title, ax, "adaptive estimates", draw)


#: Figure name -> plotting function, in the paper's order.
FIGURES = {
    "tracking_error": plot_tracking_error,
    "control_input": plot_control_input,
    "tracking": plot_tracking,
    "states": plot_states,
    "theta_hat": plot_theta_hat,
}


def plot_all(result: SimulationResult, title: str | None = None) -> dict[str, Figure]:
    """Produce every figure of :data:`FIGURES` for one result.

    Parameters
    ----------
    result : SimulationResult
        A closed-loop run.
    title : str, optional
        Title shared by all figures.

    Returns
    -------
    dict of str to matplotlib.figure.Figure
        Keys ``tracking_error``, ``control_input``, ``tracking``, ``states``, ``theta_hat``.
    """
    return {name: fn(result, title=title) for name, fn in FIGURES.items()}


def save_figures(
    result: SimulationResult,
    directory: str | Path,
    prefix: str = "",
    title: str | None = None,
    dpi: int = 100,
    fmt: str = "png",
) -> list[Path]:
    """Render and save every figure of :func:`plot_all`.

    Parameters
    ----------
    result : SimulationResult
        A closed-loop run.
    directory : str or pathlib.Path
        Output directory (created if missing).
    prefix : str, optional
        File-name prefix; files are ``{prefix}{name}.{fmt}``.
    title : str, optional
        Title shared by all figures.
    dpi : int, optional
        Resolution.
    fmt : str, optional
        Image format understood by matplotlib (default ``"png"``).

    Returns
    -------
    list of pathlib.Path
        The files written.

    Raises
    ------
    fxtc.errors.InputError
        If the result has no sample (nothing is written).
    """
    _check_result(result)
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fig in plot_all(result, title=title).items():
        p = out / f"{prefix}{name}.{fmt}"
        write_with(p, functools.partial(fig.savefig, dpi=dpi, format=fmt))
        paths.append(p)
    return paths
