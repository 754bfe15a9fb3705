"""The band-width diagnostic of finite-time behaviour: settling time against the band.

From one start, ``t_c(b)`` is the first sample time after which ``|z_1| < b`` holds to the
end of the run. Over geometric bands ``b_0 > b_1 > ...`` the *time per e-fold*

    (t_c(b_{k+1}) - t_c(b_k)) / ln(b_k / b_{k+1})

is constant for an exponential law (``|z_1| ~ e^{-t/T}`` gives ``T``), grows as the error
approaches a floor, and *falls* toward zero for a finite- or fixed-time law
(``|z_1|^{1-alpha}`` decreases linearly in time, so each e-fold takes less time than the one
before) until the error meets its floor (ripple of the reference tracking, sampling). Unlike
a sweep of the initial error, this separates the two behaviours from a single start, at a
sampling period small enough (``dt = 1e-4``) for the sampling floor to be far below the
bands.

It tests finite-time behaviour, not fixed time (uniformity of the settling time in
``V(0)``), and is no evidence of fixed time. It can give false positives: an error that
heads for a zero crossing with a finite slope passes the bands at a time per e-fold
proportional to the band, whatever the controller (a linear one included). One start and no
monotonicity check cannot rule that out (`docs/analysis.md`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc import presets
from fxtc._docs import shared_parameters
from fxtc._fxtc import Controller
from fxtc.claims.controllers import LAW_MODES, example_a_controllers
from fxtc.ensemble import simulate_many
from fxtc.plants import ExampleA
from fxtc.simulation import Sine

__all__ = [
    "DEFAULT_BANDS",
    "DEFAULT_STARTS",
    "band_diagnostic",
    "diagnostic_controllers",
    "fall_check",
    "first_crossing",
    "settling_times",
    "time_per_efold",
]

FloatArray = npt.NDArray[np.float64]

#: A band pair counts as above the floor when its lower band exceeds FLOOR_FACTOR times the
#: floor (``max |z_1|`` over the last second of the run).
FLOOR_FACTOR = 1.2

#: Bands of the diagnostic: 18 geometric steps from 0.1 to 1e-4.
DEFAULT_BANDS: tuple[float, ...] = tuple(float(b) for b in np.geomspace(0.1, 1e-4, 19))


def settling_times(
    t: npt.ArrayLike, z1: npt.ArrayLike, bands: Sequence[float]
) -> list[float | None]:
    """First time after which ``|z_1| < b`` holds until the end, for every band.

    Parameters
    ----------
    t : array_like
        ``(K,)`` sample times.
    z1 : array_like
        ``(K,)`` error ``z_1`` (a NaN, a stopped run, counts as outside every band).
    bands : sequence of float
        Band half-widths ``b > 0``.

    Returns
    -------
    list of float or None
        ``t_c(b)`` per band (``None``: ``|z_1| >= b`` at the last sample).
    """
    ta = np.asarray(t, dtype=np.float64)
    a = np.abs(np.asarray(z1, dtype=np.float64))
    a = np.where(np.isnan(a), np.inf, a)
    out: list[float | None] = []
    for b in bands:
        outside = np.flatnonzero(~(a < b))
        if outside.size == 0:
            out.append(float(ta[0]))
        elif outside[-1] + 1 >= ta.size:
            out.append(None)
        else:
            out.append(float(ta[outside[-1] + 1]))
    return out


def time_per_efold(bands: Sequence[float], t_c: Sequence[float | None]) -> list[float | None]:
    """Time per e-fold between consecutive bands.

    Parameters
    ----------
    bands : sequence of float
        Decreasing bands.
    t_c : sequence of float or None
        Their settling times.

    Returns
    -------
    list of float or None
        ``len(bands) - 1`` values ``(t_c[k+1] - t_c[k]) / ln(b_k / b_{k+1})`` (``None``
        where a settling time is missing).
    """
    out: list[float | None] = []
    for k in range(len(bands) - 1):
        a, b = t_c[k], t_c[k + 1]
        if a is None or b is None:
            out.append(None)
        else:
            out.append((b - a) / math.log(bands[k] / bands[k + 1]))
    return out


#: The common starts of the diagnostic: the paper's ``x(0)``, then five that every barrier
#: controller accepts in tracking and in regulation (the paper's is refused by BLF when
#: ``xd = 0``: its ``|z_2(0)|`` reaches ``kb_2``).
DEFAULT_STARTS: tuple[tuple[float, float], ...] = (
    (0.2, -0.3),
    (0.2, -0.6),
    (0.25, -0.7),
    (0.15, -0.4),
    (0.1, -0.5),
    (-0.1, 0.5),
)

#: A run *falls* when its last time per e-fold above the floor is at most FALL_RATIO times
#: its first.
FALL_RATIO = 0.5

#: The control of :func:`band_diagnostic`: the law with ``alpha`` this close to 1, whose
#: power terms are then nearly linear, so a genuine finite-time fall must flatten.
ALPHA_CONTROL = 0.999

#: Verdicts of one run (:func:`fall_check`).
RUN_VERDICTS = (
    "falls before the first zero crossing",
    "falls, not monotonically",
    "the fall reaches a zero crossing",
    "no fall",
    "too few bands above the floor",
    "refused or stopped",
)


def first_crossing(t: npt.ArrayLike, z1: npt.ArrayLike) -> float | None:
    """Time of the first sample whose ``z_1`` has the opposite sign of ``z_1(0)``.

    Parameters
    ----------
    t : array_like
        ``(K,)`` sample times.
    z1 : array_like
        ``(K,)`` error ``z_1``.

    Returns
    -------
    float or None
        The time, ``None`` if ``z_1`` keeps its sign (or ``z_1(0) = 0``).
    """
    ta = np.asarray(t, dtype=np.float64)
    za = np.asarray(z1, dtype=np.float64)
    s0 = np.sign(za[0]) if za.size else 0.0
    hit = np.flatnonzero(np.sign(za) == -s0) if s0 != 0.0 else np.array([], dtype=np.intp)
    return float(ta[hit[0]]) if hit.size else None


def fall_check(
    bands: Sequence[float],
    t_c: Sequence[float | None],
    above: Sequence[float | None],
    crossing: float | None,
    dt: float,
) -> dict[str, Any]:
    """Whether the time per e-fold falls monotonically, and before the first zero crossing.

    Parameters
    ----------
    bands : sequence of float
        Decreasing bands.
    t_c : sequence of float or None
        Their settling times (:func:`settling_times`).
    above : sequence of float or None
        The time per e-fold of each band pair above the floor (``None`` elsewhere).
    crossing : float or None
        :func:`first_crossing` of the run.
    dt : float
        Sampling period [s]: a rise of up to ``2 dt / ln(b_k/b_{k+1})`` between two pairs
        is the resolution of ``t_c``, not a rise.

    Returns
    -------
    dict
        ``fall`` (last over first value above the floor, ``None`` with fewer than 3 pairs),
        ``monotone`` (no rise beyond the resolution), ``before_crossing`` (the lowest band
        used is entered before ``crossing``), ``verdict`` (one of :data:`RUN_VERDICTS`).
    """
    idx = [k for k, v in enumerate(above) if v is not None]
    vals = [float(above[k]) for k in idx]  # type: ignore[arg-type]
    if len(vals) < 3:
        verdict = RUN_VERDICTS[4]
        return {"fall": None, "monotone": None, "before_crossing": None, "verdict": verdict}
    monotone = all(
        vals[j + 1] <= vals[j] + 2.0 * dt / math.log(bands[idx[j + 1]] / bands[idx[j + 1] + 1])
        for j in range(len(vals) - 1)
    )
    last_tc = t_c[idx[-1] + 1]
    before = crossing is None or (last_tc is not None and last_tc < crossing)
    fall = min(vals) / vals[0] if vals[0] > 0.0 else None
    if fall is None or fall > FALL_RATIO:
        verdict = RUN_VERDICTS[3]
    elif not before:
        verdict = RUN_VERDICTS[2]
    elif not monotone:
        verdict = RUN_VERDICTS[1]
    else:
        verdict = RUN_VERDICTS[0]
    return {"fall": fall, "monotone": monotone, "before_crossing": before, "verdict": verdict}


def _family_verdict(runs: Sequence[Mapping[str, Any]]) -> str:
    used = [r["verdict"] for r in runs if r["verdict"] != RUN_VERDICTS[5]]
    good = sum(1 for v in used if v == RUN_VERDICTS[0])
    if used and good == len(used):
        return f"finite-time-like: a monotone fall before the first zero crossing, {good} starts"
    if used and all(v == RUN_VERDICTS[3] for v in used):
        return f"no fall from any of {len(used)} starts (exponential-like)"
    if used and all(v == RUN_VERDICTS[4] for v in used):
        return "cannot tell: too few bands above the floor from every start"
    if not good:
        return (
            f"not finite-time-like: no start of {len(used)} falls monotonically before a crossing"
        )
    return f"mixed: {good} of {len(used)} starts fall monotonically before a zero crossing"


def diagnostic_controllers(alpha: float = ALPHA_CONTROL) -> dict[str, Any]:
    """Return the controllers of :func:`band_diagnostic`, with the ``alpha -> 1`` control.

    Parameters
    ----------
    alpha : float, optional
        ``alpha`` of the control (default :data:`ALPHA_CONTROL`).

    Returns
    -------
    dict
        :func:`fxtc.claims.controllers.example_a_controllers` and ``"paper, alpha = A"``,
        ``"compensated, alpha = A"``: the presets with that ``alpha``.
    """
    out = example_a_controllers()
    for mode in LAW_MODES:
        cfg = presets.example_a_config(mode)
        cfg["alpha"] = alpha
        out[f"{mode}, alpha = {alpha:g}"] = Controller.from_config(cfg)
    return out


@shared_parameters
def band_diagnostic(
    families: Sequence[str] | None = None,
    *,
    starts: Sequence[Sequence[float]] = DEFAULT_STARTS,
    bands: Sequence[float] = DEFAULT_BANDS,
    t_end: float = 3.0,
    dt: float = 1e-4,
    alpha: float = ALPHA_CONTROL,
) -> dict[str, Any]:
    """Run the diagnostic on Example A (no fault), in tracking and in regulation.

    Every controller of :func:`diagnostic_controllers` (or those named in `families`) runs
    from every start through :func:`fxtc.simulate_many`, with ``xd = 0.5 sin t``
    (``"tracking"``) and with ``xd = 0`` (``"regulation"``). Each run gets
    :func:`fall_check`; a controller is called finite-time-like only if every start it
    accepts falls monotonically before its first zero crossing.

    Parameters
    ----------
    families : sequence of str, optional
        Labels of :func:`diagnostic_controllers` (default all).
    starts : sequence of sequence of float
        The common starts ``x(0)``.
    bands : sequence of float
        Decreasing bands.
    {horizon}
    alpha : float, optional
        ``alpha`` of the control (default :data:`ALPHA_CONTROL`).

    Returns
    -------
    dict
        ``bands``, ``starts``, ``dt``, ``t_end``, ``floor_factor``, ``alpha_control`` and
        ``cases``: ``tracking`` and ``regulation``, each per controller ``verdict`` and
        ``runs``: per start ``t_c``, ``time_per_efold``, ``floor`` (``max |z_1|`` over the
        last second), ``time_per_efold_above_floor`` (``None`` for the pairs whose lower band
        is not above :data:`FLOOR_FACTOR` times the floor), ``first_crossing``, ``status``
        and the keys of :func:`fall_check`.
    """
    ctrls = diagnostic_controllers(alpha)
    names = list(ctrls) if families is None else list(families)
    X0 = np.array(starts, dtype=np.float64)
    cases: dict[str, dict[str, Any]] = {}
    for case, ref in (("tracking", Sine(0.5, 1.0)), ("regulation", Sine(0.0, 1.0))):
        cases[case] = {}
        for name in names:
            res = simulate_many(
                ExampleA(), ctrls[name], X0, t_end, dt, ref,
                T0=math.inf, record_every=1, progress=False,
            )  # fmt: skip
            assert res.z is not None and res.t is not None
            runs = [_run(res.t, res.z[i, :, 0], bool(res.ok[i]), bands, dt) for i in range(len(X0))]
            cases[case][name] = {"verdict": _family_verdict(runs), "runs": runs}
    return {
        "bands": [float(b) for b in bands],
        "starts": X0.tolist(),
        "dt": dt,
        "t_end": t_end,
        "floor_factor": FLOOR_FACTOR,
        "alpha_control": alpha,
        "cases": cases,
    }


def _run(
    t: FloatArray, z1: FloatArray, ok: bool, bands: Sequence[float], dt: float
) -> dict[str, Any]:
    """Return the diagnostic of one run (:func:`band_diagnostic`)."""
    tc = settling_times(t, z1, bands)
    tail = np.abs(z1[t >= t[-1] - 1.0])
    floor = float(np.nanmax(tail)) if ok and tail.size else None
    efold = time_per_efold(bands, tc)
    above = [
        v if floor is not None and bands[k + 1] > FLOOR_FACTOR * floor else None
        for k, v in enumerate(efold)
    ]
    crossing = first_crossing(t, z1) if ok else None
    check = fall_check(bands, tc, above, crossing, dt)
    if not ok:
        check["verdict"] = RUN_VERDICTS[5]
    return {
        "t_c": tc,
        "time_per_efold": efold,
        "time_per_efold_above_floor": above,
        "floor": floor,
        "first_crossing": crossing,
        "status": None if ok else "refused or stopped",
        **check,
    }


def first_last(efold: Sequence[float | None]) -> tuple[float | None, float | None]:
    """First and last defined time per e-fold.

    Parameters
    ----------
    efold : sequence of float or None
        Output of :func:`time_per_efold`.

    Returns
    -------
    tuple
        ``(first, last)`` defined values (``None`` when there is none).
    """
    vals = [v for v in efold if v is not None]
    return (vals[0], vals[-1]) if vals else (None, None)


def markdown(band: Mapping[str, Any]) -> list[str]:
    """Return the Markdown section of ``fixed_time_claims.md`` for the diagnostic.

    Parameters
    ----------
    band : mapping
        Output of :func:`band_diagnostic`.

    Returns
    -------
    list of str
        Lines: the method, then one table row per case and controller.
    """
    lines = [
        "## Band diagnostic (Example A, no fault)",
        "",
        f"{len(band['starts'])} starts {band['starts']}, {band['t_end']:g} s at dt = "
        f"{band['dt']:g}, tracking (xd = 0.5 sin t) and regulation (xd = 0). t_c(b) = first "
        "time after which abs(z1) < b holds to the end; time per e-fold = (t_c(b_{k+1}) - "
        "t_c(b_k)) / ln(b_k / b_{k+1}), over the band pairs whose lower band is above "
        f"{band['floor_factor']:g} times the floor (max abs z1 over the last second). A run "
        f"falls when the least of these is at most {FALL_RATIO:g} times the first; the fall "
        "counts when it is monotone and every band of it is entered before the first zero "
        f"crossing of z1. The alpha -> 1 control is the law with alpha = "
        f"{band['alpha_control']:g}.",
        "",
        "| case | controller | verdict | runs per verdict | first start: time per e-fold, "
        "first to least [s] | its first zero crossing [s] |",
        "|---|---|---|---|---|---|",
    ]
    for case, fams in band["cases"].items():
        for name, d in fams.items():
            counts: dict[str, int] = {}
            for r in d["runs"]:
                counts[r["verdict"]] = counts.get(r["verdict"], 0) + 1
            per = "; ".join(f"{v}: {n}" for v, n in counts.items())
            first, _ = first_last(d["runs"][0]["time_per_efold_above_floor"])
            vals = [v for v in d["runs"][0]["time_per_efold_above_floor"] if v is not None]
            span = f"{first:.3g} to {min(vals):.3g}" if first is not None else "-"
            cross = d["runs"][0]["first_crossing"]
            cross_s = "-" if cross is None else f"{cross:.3g}"
            lines.append(f"| {case} | {name} | {d['verdict']} | {per} | {span} | {cross_s} |")
    return lines
