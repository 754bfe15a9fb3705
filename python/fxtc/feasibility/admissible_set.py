"""The admissible starts of Example A over the ``(x1, x2)`` plane, and their figures."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from fxtc import _checks, presets
from fxtc._docs import shared_parameters
from fxtc._fxtc import Controller
from fxtc.ensemble import simulate_many
from fxtc.errors import ConfigError
from fxtc.feasibility.start import admissibility
from fxtc.plants import ExampleA
from fxtc.references import Reference, Sine

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


__all__ = [
    "AdmissibleSet",
    "admissible_document",
    "admissible_set",
    "example_a_admissible",
    "plot_admissible_set",
    "plot_admissible_sets",
]

FloatArray = npt.NDArray[np.float64]


@dataclass
class AdmissibleSet:
    """The admissible starts of Example A on an ``(x1, x2)`` grid at ``t = 0``.

    Parameters
    ----------
    mode : str
        Control-law mode.
    x1 : numpy.ndarray
        ``(nx,)`` grid values of ``x_1`` (cell centres of the box).
    x2 : numpy.ndarray
        ``(ny,)`` grid values of ``x_2``.
    admissible : numpy.ndarray
        ``(ny, nx)`` bool, the first sample is accepted (row ``j`` is ``x2[j]``).
    exceeds : numpy.ndarray
        ``(ny, nx)`` bool, an admissible start whose run reaches ``|x_i| >= kc_i``.
    violated : numpy.ndarray
        ``(ny, nx)`` bool, an admissible start whose run is stopped later by the law.
    state_bounds : tuple of float
        The constraint box ``kc``.
    horizon : float
        Length of the runs [s] (0: no run).
    dt : float
        Sampling period of the runs [s].
    info : dict, optional
        Free-form metadata.
    peak_u : numpy.ndarray, optional
        ``(ny, nx)`` peak ``|u|`` of the run of each admissible start (NaN elsewhere);
        ``None`` when there was no run.
    """

    mode: str
    x1: FloatArray
    x2: FloatArray
    admissible: npt.NDArray[np.bool_]
    exceeds: npt.NDArray[np.bool_]
    violated: npt.NDArray[np.bool_]
    state_bounds: tuple[float, ...]
    horizon: float
    dt: float
    info: dict[str, Any] = field(default_factory=dict)
    peak_u: FloatArray | None = None

    @property
    def fraction_admissible(self) -> float:
        """float: Share of the grid points whose first sample is accepted."""
        return float(np.mean(self.admissible))

    @property
    def fraction_admissible_exceeding_x_bounds(self) -> float | None:
        """Share of the admissible starts that reach ``|x_i| >= kc_i`` later (``None``: no run)."""
        return self._share_of_admissible(self.exceeds)

    @property
    def fraction_admissible_violated(self) -> float | None:
        """Share of the admissible starts stopped later by the law (``None``: no run)."""
        return self._share_of_admissible(self.violated)

    def _share_of_admissible(self, flags: npt.NDArray[np.bool_]) -> float | None:
        count = int(np.sum(self.admissible))
        if count == 0 or self.horizon <= 0.0:
            return None
        return float(np.sum(flags)) / count

    def to_dict(self) -> dict[str, Any]:
        """Return the summary for ``results/admissible.json`` (one mode).

        Returns
        -------
        dict
            ``fraction_admissible``, ``fraction_admissible_exceeding_x_bounds``,
            ``fraction_admissible_violated``, ``grid`` (``[nx, ny]``), ``box``
            (``[[x1_lo, x1_hi], [x2_lo, x2_hi]]``), ``state_bounds``, ``horizon``, ``dt``.
        """
        h1 = 0.5 * (self.x1[1] - self.x1[0]) if self.x1.size > 1 else 0.0
        h2 = 0.5 * (self.x2[1] - self.x2[0]) if self.x2.size > 1 else 0.0
        return {
            "fraction_admissible": self.fraction_admissible,
            "fraction_admissible_exceeding_x_bounds": self.fraction_admissible_exceeding_x_bounds,
            "fraction_admissible_violated": self.fraction_admissible_violated,
            "grid": [int(self.x1.size), int(self.x2.size)],
            "box": [
                [float(self.x1[0] - h1), float(self.x1[-1] + h1)],
                [float(self.x2[0] - h2), float(self.x2[-1] + h2)],
            ],
            "state_bounds": list(self.state_bounds),
            "horizon": self.horizon,
            "dt": self.dt,
        }


def _centres(lo: float, hi: float, count: int) -> FloatArray:
    step = (hi - lo) / count
    return lo + (np.arange(count, dtype=np.float64) + 0.5) * step


@shared_parameters
def admissible_set(
    mode: str = "paper",
    grid: tuple[int, int] = (41, 41),
    *,
    box: tuple[tuple[float, float], tuple[float, float]] | None = None,
    horizon: float = 2.0,
    dt: float = 1e-3,
    reference: Reference | None = None,
    controller_factory: Callable[[], Any] | None = None,
) -> AdmissibleSet:
    """Map the admissible starts of Example A over the ``(x1, x2)`` plane at ``t = 0``.

    Each cell centre of the box is checked with :func:`admissibility`; each admissible one is
    then run for ``horizon`` seconds (the plant :class:`fxtc.plants.ExampleA` without fault)
    to see whether it stays inside the constraint box; the runs go all at once through
    :func:`fxtc.simulate_many`.

    Parameters
    ----------
    mode : {"paper", "compensated"}, optional
        Control-law mode of :func:`fxtc.presets.example_a`.
    {grid/admissible}
    box : tuple, optional
        ``((x1_lo, x1_hi), (x2_lo, x2_hi))``; default the constraint box
        ``|x1| < 0.6, |x2| < 1``.
    {horizon/admissible, dt/admissible, reference/default}
    controller_factory : callable, optional
        Returns the controller to examine, an :class:`fxtc.Controller` or a baseline (what
        :func:`fxtc.simulate_many` runs); default ``fxtc.presets.example_a(mode)``.

    Returns
    -------
    AdmissibleSet
        The masks, the fractions and the peak ``|u|`` of each run.

    Raises
    ------
    TypeError
        A ``grid`` entry that is not an integer, or a ``horizon`` or ``dt`` that is not a
        real number.
    fxtc.errors.ConfigError
        For a bad ``mode``, ``grid``, ``box``, ``horizon`` or ``dt``.
    """
    cells = _checks.items(grid, "grid", length=2)
    n1, n2 = (_checks.integer(g, "grid", index=i, minimum=1) for i, g in enumerate(cells))
    horizon = _checks.finite(horizon, "horizon")
    if not horizon >= 0.0:
        raise _checks.fail("horizon", horizon, "must be >= 0")
    dt = _checks.positive(dt, "dt")
    factory = controller_factory or (lambda: presets.example_a(mode))
    ref = reference or Sine(0.5, 1.0)
    kc = tuple(float(b) for b in ExampleA.state_bounds)
    (a1, b1), (a2, b2) = box if box is not None else ((-kc[0], kc[0]), (-kc[1], kc[1]))
    if not (a1 < b1 and a2 < b2):
        raise ConfigError(f"box = {box!r}: each range must be (low, high), low < high", "box")
    x1 = _centres(float(a1), float(b1), n1)
    x2 = _centres(float(a2), float(b2), n2)
    ctrl = factory()
    r0 = ref(0.0)
    adm = np.zeros((x2.size, x1.size), dtype=bool)
    exc = np.zeros_like(adm)
    vio = np.zeros_like(adm)
    for j, v2 in enumerate(x2.tolist()):
        for i, v1 in enumerate(x1.tolist()):
            adm[j, i] = admissibility(ctrl, [v1, v2], *r0, dt=dt).admissible
    peak_u = np.full(adm.shape, np.nan) if horizon > 0.0 else None
    rows, cols = np.nonzero(adm)
    if peak_u is not None and rows.size:
        t_end = max(1, round(horizon / dt)) * dt
        starts = np.column_stack([x1[cols], x2[rows]])
        res = simulate_many(ExampleA(), ctrl, starts, t_end, dt, ref, T0=math.inf, progress=False)
        met = res.metrics
        exc[rows, cols] = ~(met["state_margin_min"].to_numpy(dtype=np.float64) > 0.0)
        vio[rows, cols] = ~np.asarray(res.ok, dtype=bool)
        peak_u[rows, cols] = np.maximum(
            np.abs(met["u_min"].to_numpy(dtype=np.float64)),
            np.abs(met["u_max"].to_numpy(dtype=np.float64)),
        )
    return AdmissibleSet(
        mode=str(mode),
        x1=x1,
        x2=x2,
        admissible=adm,
        exceeds=exc,
        violated=vio,
        state_bounds=kc,
        horizon=float(round(horizon / dt) * dt) if horizon > 0.0 else 0.0,
        dt=float(dt),
        peak_u=peak_u,
    )


def plot_admissible_set(
    result: AdmissibleSet, *, ax: Axes | None = None, title: str | None = None
) -> Figure:
    """Draw an admissible set with the constraint box.

    Cells: refused at the first sample (white), admissible and staying in the box (green),
    admissible but leaving the box later (orange). The dashed rectangle is the constraint box
    ``|x_1| < kc_1, |x_2| < kc_2``.

    Parameters
    ----------
    result : AdmissibleSet
        Output of :func:`admissible_set`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; default a new figure.
    title : str, optional
        Axes title; default the mode and the fractions.

    Returns
    -------
    matplotlib.figure.Figure
        The figure holding the axes.
    """
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch, Rectangle

    if ax is None:
        _, ax = plt.subplots(figsize=(5.0, 4.2), layout="constrained")
    figure = ax.get_figure()
    assert figure is not None
    code = result.admissible.astype(np.int8) + (result.admissible & result.exceeds)
    cmap = ListedColormap(["#ffffff", "#4caf50", "#ff9800"])
    h1 = 0.5 * (result.x1[1] - result.x1[0]) if result.x1.size > 1 else 0.5
    h2 = 0.5 * (result.x2[1] - result.x2[0]) if result.x2.size > 1 else 0.5
    extent = (
        float(result.x1[0] - h1),
        float(result.x1[-1] + h1),
        float(result.x2[0] - h2),
        float(result.x2[-1] + h2),
    )
    ax.imshow(
        code, origin="lower", extent=extent, cmap=cmap, vmin=0, vmax=2, aspect="auto",
        interpolation="nearest",
    )  # fmt: skip
    kc1, kc2 = result.state_bounds[0], result.state_bounds[1]
    ax.add_patch(Rectangle((-kc1, -kc2), 2 * kc1, 2 * kc2, fill=False, ls="--", lw=1.2, color="k"))
    ax.set_xlabel("$x_1(0)$")
    ax.set_ylabel("$x_2(0)$")
    exceed = result.fraction_admissible_exceeding_x_bounds
    if title is None:
        title = (
            f"Example A, {result.mode} mode: {100 * result.fraction_admissible:.0f} % admissible"
        )
        if exceed is not None:
            title += f", {100 * exceed:.0f} % of them leave the box"
    ax.set_title(title, fontsize=9)
    ax.legend(
        handles=[
            Patch(facecolor="#ffffff", edgecolor="0.5", label="refused at t = 0"),
            Patch(facecolor="#4caf50", label="admissible"),
            Patch(facecolor="#ff9800", label="admissible, leaves the box"),
            Patch(fill=False, ls="--", edgecolor="k", label="constraint box"),
        ],
        loc="lower left",
        fontsize=7,
    )
    return figure  # type: ignore[return-value]


@shared_parameters
def example_a_admissible(
    grid: tuple[int, int] = (41, 41),
    *,
    horizon: float = 2.0,
    dt: float = 1e-3,
    filter_init: str = "virtual",
) -> dict[str, AdmissibleSet]:
    """Compute the admissible set of Example A in both modes (:func:`admissible_set`).

    Parameters
    ----------
    {grid/admissible, horizon/admissible, dt/admissible}
    filter_init : {"virtual", "state"}, optional
        Filter initialisation of the law (``docs/law.md`` §3.2), kept in each set's
        ``info["filter_init"]``.

    Returns
    -------
    dict of str to AdmissibleSet
        ``{"paper": ..., "compensated": ...}``.

    Raises
    ------
    TypeError
        As :func:`admissible_set`.
    fxtc.errors.ConfigError
        As :func:`admissible_set`, and for a bad ``filter_init``.
    """
    sets = {}
    for mode in ("paper", "compensated"):
        cfg = presets.example_a_config(mode)
        cfg["filter_init"] = filter_init
        factory = functools.partial(Controller.from_config, cfg)
        sets[mode] = admissible_set(mode, grid, horizon=horizon, dt=dt, controller_factory=factory)
        sets[mode].info["filter_init"] = filter_init
    return sets


def admissible_document(sets: dict[str, AdmissibleSet]) -> dict[str, Any]:
    """Return the JSON document of the admissible sets of Example A.

    Parameters
    ----------
    sets : dict of str to AdmissibleSet
        Output of :func:`example_a_admissible` (mode -> set).

    Returns
    -------
    dict
        ``{"example_a": {"paper": {...}, "compensated": {...}}}``, each mode as
        :meth:`AdmissibleSet.to_dict` (``fraction_admissible``,
        ``fraction_admissible_exceeding_x_bounds``, ``grid``, ...).
    """
    return {"example_a": {mode: result.to_dict() for mode, result in sets.items()}}


def plot_admissible_sets(sets: dict[str, AdmissibleSet]) -> Figure:
    """Draw several admissible sets side by side (:func:`plot_admissible_set`).

    Parameters
    ----------
    sets : dict of str to AdmissibleSet
        Mode -> set, e.g. the output of :func:`example_a_admissible`.

    Returns
    -------
    matplotlib.figure.Figure
        One axes per set.
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        1, len(sets), figsize=(5.0 * len(sets), 4.2), layout="constrained", squeeze=False
    )
    for ax, result in zip(axes[0], sets.values(), strict=True):
        plot_admissible_set(result, ax=ax)
    return fig
