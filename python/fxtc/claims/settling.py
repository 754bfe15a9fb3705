"""The fixed-time test: settling time against ``V(0)`` over several decades, with slopes.

Fixed time is uniformity of the settling time in the initial state. :func:`settling_sweep`
runs each controller from starts of growing size, on its own surfaces (``z_1(0) = rho
kb_1``, ``z_i(0) = 0`` for ``i >= 2``, built by :func:`fxtc.analysis.fixed_time_starts`, so
every start is admissible), through :func:`fxtc.simulate_many`, and records ``t_c(band)``,
the first time after which ``|z_1| < band`` holds to the end. ``V(0)`` is each controller's
own Lyapunov function of the error surfaces at ``t = 0``, which here reduces to its first
term: ``(1/2) ln(kb_1^2 / (kb_1^2 - z_1(0)^2))`` for a controller with barriers (the law,
BLF), ``z_1(0)^2 / 2`` for one without (DSC, integral: their ``kb`` is only reported). The
barrier term grows without bound as ``z_1(0)`` nears ``kb_1``, so several decades of
``V(0)`` fit inside the preset barriers, which are not scaled.

:func:`slopes` fits ``t_c`` against ``log10 V(0)`` over the lower and the upper half of the
decades: an exponential law (``|z_1| ~ e^{-k t}``) gives the same slope ``ln(10)/(2k)`` s per
decade in both, a law whose settling time levels off gives an upper slope near zero.
:func:`classify` turns the two slopes into a class (:data:`CLASSES`). Levelling off over a
bounded range is consistent with fixed time, not a proof of it.
"""

from __future__ import annotations

import copy
import functools
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc import _checks
from fxtc._docs import shared_parameters
from fxtc.analysis.fixed_time import fixed_time_starts
from fxtc.claims.band import settling_times
from fxtc.claims.controllers import example_a_controllers
from fxtc.ensemble import simulate_many
from fxtc.plants import ExampleA
from fxtc.simulation import Sine

__all__ = ["CLASSES", "DEFAULT_V0", "classify", "settling_sweep", "slopes"]

#: Barrier values ``V(0)`` of the sweep: 17 geometric steps over four decades.
DEFAULT_V0: tuple[float, ...] = tuple(float(v) for v in np.geomspace(1e-4, 1.0, 17))

#: Classes of :func:`classify`, from the slopes ``s_lo``, ``s_hi`` [s per decade of V(0)].
CLASSES = {
    "exponential": "grows like log V(0): 0.5 <= s_hi/s_lo <= 2",
    "levels off": "s_hi <= s_lo/4: consistent with fixed time over the range, no proof of it",
    "grows faster than log V(0)": "s_hi > 2 s_lo: neither exponential nor fixed time",
    "does not settle from every start": "a run stopped or never entered the band",
    "inconclusive": "fewer than 3 settled runs in a half, s_lo <= 0, or 1/4 < s_hi/s_lo < 1/2",
}


def slopes(
    v0: npt.ArrayLike, t_c: Sequence[float | None]
) -> tuple[float | None, float | None, int, int]:
    """Fit ``t_c`` against ``log10 V(0)`` over the lower and the upper half of the decades.

    Parameters
    ----------
    v0 : array_like
        ``(N,)`` values ``V(0) > 0``.
    t_c : sequence of float or None
        Their settling times (``None``: not settled, left out of the fits).

    Returns
    -------
    tuple
        ``(s_lo, s_hi, n_lo, n_hi)``: least-squares slopes [s per decade of ``V(0)``] of the
        halves split at the middle decade (a point on it counts in both), ``None`` for a
        half with fewer than 3 settled runs, and the settled runs in each half.
    """
    lv = np.log10(np.asarray(v0, dtype=np.float64))
    tc = np.array([np.nan if v is None else float(v) for v in t_c])
    mid = 0.5 * (lv.min() + lv.max())
    ok = np.isfinite(tc)
    out: list[float | None] = []
    counts: list[int] = []
    for sel in (ok & (lv <= mid + 1e-9), ok & (lv >= mid - 1e-9)):
        counts.append(int(sel.sum()))
        out.append(float(np.polyfit(lv[sel], tc[sel], 1)[0]) if sel.sum() >= 3 else None)
    return out[0], out[1], counts[0], counts[1]


def classify(s_lo: float | None, s_hi: float | None, n_unsettled: int = 0) -> str:
    """Class of a controller from its two slopes (:data:`CLASSES`).

    Parameters
    ----------
    s_lo, s_hi : float or None
        Slopes of :func:`slopes` over the lower and the upper half.
    n_unsettled : int, optional
        Runs that stopped or never entered the band (any: "does not settle from every
        start", whatever the slopes).

    Returns
    -------
    str
        A key of :data:`CLASSES`.
    """
    if n_unsettled:
        return "does not settle from every start"
    if s_lo is None or s_hi is None or not s_lo > 0.0:
        return "inconclusive"
    ratio = s_hi / s_lo
    if ratio <= 0.25:
        return "levels off"
    if 0.5 <= ratio <= 2.0:
        return "exponential"
    return "grows faster than log V(0)" if ratio > 2.0 else "inconclusive"


def _v0(z1: npt.NDArray[np.float64], kb1: float, barrier: bool) -> npt.NDArray[np.float64]:
    if barrier:
        out: npt.NDArray[np.float64] = 0.5 * np.log(kb1 * kb1 / (kb1 * kb1 - z1 * z1))
        return out
    return 0.5 * z1 * z1


@shared_parameters
def settling_sweep(
    controllers: Mapping[str, Any] | None = None,
    plant: Any = None,
    *,
    v0: Sequence[float] = DEFAULT_V0,
    band: float = 1e-3,
    t_end: float = 3.0,
    dt: float = 1e-4,
    reference: Callable[[float], Any] | None = None,
) -> dict[str, Any]:
    """Settling time against ``V(0)`` for each controller, its two slopes and its class.

    The starts are ``z_1(0) = kb_1 sqrt(1 - e^{-2 V})`` for each barrier value ``V`` of
    `v0` (the same ``z_1(0)`` for every controller with the same ``kb_1``), on each
    controller's own surfaces; each controller's ``V(0)`` is then computed from ``z_1(0)``
    (module docstring). Default: Example A in regulation (``xd = 0``, so that no tracking
    floor hides the band).

    Parameters
    ----------
    controllers : mapping of str to controller, optional
        Label -> a :class:`fxtc.Controller` or a baseline (default
        :func:`fxtc.claims.controllers.example_a_controllers`). A configuration ``kind`` of
        ``"dsc"`` or ``"integral"`` marks a controller without barriers.
    plant : object, optional
        The plant, whose coordinates are the controller's (default
        :class:`fxtc.plants.ExampleA` without fault).
    v0 : sequence of float, optional
        Barrier values ``V > 0`` (default :data:`DEFAULT_V0`, 1e-4 to 1).
    band : float, optional
        The settling band on ``|z_1|`` (default 1e-3).
    {horizon}
    reference : callable, optional
        ``t -> (xd, xd_dot, xd_ddot)`` (default ``Sine(0, 1)``: ``xd = 0``).

    Returns
    -------
    dict
        ``band``, ``t_end``, ``dt``, ``reference``, ``classes`` (:data:`CLASSES`) and
        ``controllers``: per label ``barrier``, ``x0`` (the starts), ``z1_0``, ``v0``,
        ``t_c`` (``None``: not settled), ``stopped``, ``slope_lower``, ``slope_upper`` [s per
        decade of ``V(0)``], ``n_lower``, ``n_upper``, ``decades`` (of its ``V(0)``) and
        ``classification``.

    Raises
    ------
    fxtc.errors.ConfigError
        A ``V`` that is not finite and ``> 0``, or a bad `band`, `t_end` or `dt`.
    """
    band = _checks.positive(band, "band")
    levels = [_checks.positive(v, f"v0[{i}]") for i, v in enumerate(v0)]
    ref = reference if reference is not None else Sine(0.0, 1.0)
    ctrls = dict(controllers) if controllers is not None else example_a_controllers()
    pl = plant if plant is not None else ExampleA()
    rho = [math.sqrt(-math.expm1(-2.0 * v)) for v in levels]
    out: dict[str, Any] = {
        "band": band,
        "t_end": t_end,
        "dt": dt,
        "reference": repr(ref),
        "classes": dict(CLASSES),
        "controllers": {},
    }
    for label, ctrl in ctrls.items():
        cfg = ctrl.to_config()
        starts = fixed_time_starts(functools.partial(copy.copy, ctrl), rho, (1.0,), (0.0,), ref, dt)
        X0 = np.array([s["x0"] for s in starts])
        res = simulate_many(
            pl, ctrl, X0, t_end, dt, ref, T0=math.inf, record_every=1, progress=False
        )
        assert res.z is not None and res.t is not None
        stopped = ~np.asarray(res.ok, dtype=bool)
        t_c = [
            None if stopped[i] else settling_times(res.t, res.z[i, :, 0], [band])[0]
            for i in range(len(starts))
        ]
        z1 = np.array([s["z1_0"] for s in starts])
        barrier = cfg.get("kind") not in ("dsc", "integral")
        v = _v0(z1, float(cfg["kb"][0]), barrier)
        s_lo, s_hi, n_lo, n_hi = slopes(v, t_c)
        unsettled = sum(1 for x in t_c if x is None)
        out["controllers"][label] = {
            "barrier": barrier,
            "x0": X0.tolist(),
            "z1_0": z1.tolist(),
            "v0": v.tolist(),
            "t_c": t_c,
            "stopped": stopped.tolist(),
            "slope_lower": s_lo,
            "slope_upper": s_hi,
            "n_lower": n_lo,
            "n_upper": n_hi,
            "decades": float(np.log10(v.max() / v.min())),
            "classification": classify(s_lo, s_hi, unsettled),
        }
    return out


def markdown(sweep: Mapping[str, Any]) -> list[str]:
    """Return the Markdown section of ``fixed_time_claims.md`` for a sweep.

    Parameters
    ----------
    sweep : mapping
        Output of :func:`settling_sweep`.

    Returns
    -------
    list of str
        Lines: the method, then one table row per controller.
    """
    lines = [
        "## Settling time against V(0) (the fixed-time test)",
        "",
        f"t_c({sweep['band']:g}) from starts on each controller's own surfaces (z2(0) = 0), "
        f"{sweep['t_end']:g} s at dt = {sweep['dt']:g}, reference {sweep['reference']}. "
        "V(0) = 1/2 ln(kb1^2/(kb1^2 - z1(0)^2)) with barriers, z1(0)^2/2 without. Slopes "
        "in s per decade of V(0), over the lower and the upper half of the decades; an "
        "exponential rate k gives ln(10)/(2k) in both. Levelling off is consistent with "
        "fixed time over the range, no proof of it.",
        "",
        "| controller | decades of V(0) | t_c range [s] | slope, lower half | slope, upper half "
        "| not settled | classification |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, d in sweep["controllers"].items():
        tcs = [v for v in d["t_c"] if v is not None]
        rng = f"{min(tcs):.3g} to {max(tcs):.3g}" if tcs else "-"
        lo, hi = (("-" if s is None else f"{s:.3g}") for s in (d["slope_lower"], d["slope_upper"]))
        n_bad = sum(1 for v in d["t_c"] if v is None)
        lines.append(
            f"| {name} | {d['decades']:.2g} | {rng} | {lo} | {hi} | {n_bad} of {len(d['t_c'])} "
            f"| {d['classification']} |"
        )
    return lines
