"""Figures of the analysis (matplotlib, imported when a figure is drawn)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from fxtc.analysis.fixed_time import FixedTimeResult
from fxtc.analysis.runs import ADMISSIBLE, VIOLATED
from fxtc.errors import InputError
from fxtc.plotting import figure_of

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["plot_fixed_time"]


def plot_fixed_time(
    results: Mapping[str, FixedTimeResult], title: str | None = None, *, ax: Axes | None = None
) -> Figure:
    """Plot settling time against the initial error, with ``T_max`` marked.

    Parameters
    ----------
    results : Mapping of str to FixedTimeResult
        Label -> result (one marker series each).
    title : str, optional
        Figure title.
    ax : matplotlib.axes.Axes, optional
        Draw into this axes (of a figure of the caller's) instead of a new figure.

    Returns
    -------
    matplotlib.figure.Figure
        Log-scale settling times against ``|z_1(0)|/kb_1``; starts stopped by a barrier
        violation are drawn as crosses at the time of the violation; the distinct
        ``T_max`` (and paper-form) values are drawn as horizontal lines. With `ax`, the
        figure that holds it.

    Raises
    ------
    fxtc.errors.InputError
        If `results` is empty or holds no start.
    """
    if not results or not any(r.outcomes for r in results.values()):
        raise InputError("results: nothing to plot (no fixed-time start)", argument="results")
    if ax is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(7.5, 4.8), layout="constrained")
        ax = fig.subplots()
    else:
        fig = figure_of(ax)
    markers = "osD^v<>"
    bounds: dict[float, str] = {}
    lowest = math.inf
    for j, (label, res) in enumerate(results.items()):
        lv = res.levels
        tc = res.settling_time
        st = np.array(res.status)
        ok = (st == ADMISSIBLE) & np.isfinite(tc) & (tc > 0)
        color = f"C{j}"
        ax.plot(lv[ok], tc[ok], markers[j % len(markers)], color=color, mfc="none", label=label)
        vt = np.array(
            [math.nan if o.violation_time is None else o.violation_time for o in res.outcomes]
        )
        bad = (st == VIOLATED) & np.isfinite(vt)
        if bad.any():
            ax.plot(lv[bad], vt[bad], "x", color=color, label=f"{label}: barrier hit (time)")
        for arr in (tc[ok], vt[bad]):
            if arr.size:
                lowest = min(lowest, float(np.min(arr)))
        if res.bound is not None:
            bounds.setdefault(float(res.bound["t_max"]), "T_max (bound of the analysis)")
            bounds.setdefault(float(res.bound["t_max_paper"]), "T_max, paper's printed (73)")
    for k, (value, name) in enumerate(sorted(bounds.items(), reverse=True)):
        ax.axhline(value, color="k", ls="--" if k == 0 else ":", lw=1.0)
        ax.annotate(
            f"{name} = {value:.4g} s",
            (0.02, value),
            xycoords=("axes fraction", "data"),
            xytext=(0, 3 if k == 0 else -11),
            textcoords="offset points",
            fontsize=8,
        )
    ax.set_yscale("log")
    top = max([*bounds, 1.0]) * 3.0
    bottom = min(lowest / 3.0, 1e-2) if math.isfinite(lowest) else 1e-2
    ax.set_ylim(bottom, top)
    ax.set_xlim(0.0, 1.0)
    ax.set_xlabel("initial error |z1(0)| / kb1")
    any_res = next(iter(results.values()), None)
    thr = "" if any_res is None else f" (|z1| < {any_res.threshold:g})"
    ax.set_ylabel(f"settling time{thr} [s]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    if title:
        ax.set_title(title)
    return fig
