"""The initial-error sweep from the same plant states for every controller.

Every controller starts from the same grid of physical states inside the constraint box of
Example A (``|x_1| < 0.6``, ``|x_2| < 1``): ``x_1(0) = xd(0) +- rho kc_1`` for increasing
``rho`` and a few ``x_2(0)``. Each run is classified as *refused* (the first sample is
outside the law's domain), *stopped* later, *left the box* (a state reached its bound), or
*settled*, with its settling time ``t_c(threshold)`` (first time after which
``|z_1| < threshold`` holds to the end).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from fxtc import presets
from fxtc._docs import shared_parameters
from fxtc.claims.band import settling_times
from fxtc.claims.controllers import LAW_MODES, baseline_config
from fxtc.ensemble import simulate_many
from fxtc.plants import ExampleA
from fxtc.simulation import Sine

__all__ = ["DEFAULT_LEVELS", "initial_error_sweep", "sweep_starts"]

#: Levels ``rho = |x_1(0) - xd(0)| / kc_1``.
DEFAULT_LEVELS: tuple[float, ...] = (0.1, 0.3, 0.5, 0.7, 0.9, 0.99)
#: Values of ``x_2(0)`` (inside ``|x_2| < 1``).
DEFAULT_X2: tuple[float, ...] = (-0.5, 0.0, 0.5)


def sweep_starts(
    levels: Sequence[float] = DEFAULT_LEVELS,
    x2_values: Sequence[float] = DEFAULT_X2,
    kc: Sequence[float] = (0.6, 1.0),
    xd0: float = 0.0,
) -> list[tuple[float, float, float, int]]:
    """Return the common starts ``(x1, x2, rho, sign)``: every level, sign and ``x_2(0)``.

    Parameters
    ----------
    levels : sequence of float
        ``rho`` in (0, 1).
    x2_values : sequence of float
        ``x_2(0)`` values with ``|x_2(0)| < kc_2``.
    kc : sequence of float
        State bounds.
    xd0 : float
        ``xd(0)``.

    Returns
    -------
    list of tuple
        One ``(x1, x2, rho, sign)`` per start.
    """
    out = []
    for rho in levels:
        for sign in (1, -1):
            for x2 in x2_values:
                out.append((xd0 + sign * rho * kc[0], float(x2), float(rho), sign))
    return out


@shared_parameters
def initial_error_sweep(
    families: Sequence[str] = ("paper", "compensated", "dsc", "blf", "integral"),
    *,
    levels: Sequence[float] = DEFAULT_LEVELS,
    x2_values: Sequence[float] = DEFAULT_X2,
    threshold: float = 0.05,
    t_end: float = 2.0,
    dt: float = 1e-4,
    reference: Callable[[float], Any] | None = None,
) -> dict[str, Any]:
    """Run every controller from the same starts (Example A, no fault).

    Parameters
    ----------
    families : sequence of str
        Controllers (:data:`fxtc.claims.controllers.FAMILIES`).
    levels : sequence of float
        ``rho`` levels.
    x2_values : sequence of float
        ``x_2(0)`` values.
    {threshold, horizon, reference/default}

    Returns
    -------
    dict
        ``starts`` (list of ``[x1, x2, rho, sign]``), ``threshold``, ``dt``, ``t_end`` and
        ``controllers``: per family a list of ``{"status", "t_c", "max_abs_x"}`` in the
        order of the starts, and a ``summary`` (counts per status, ``t_c`` max and median
        over the settled runs, the largest ``t_c`` per level).
    """
    ref = reference or Sine(0.5, 1.0)
    starts = sweep_starts(levels, x2_values, ExampleA.state_bounds, float(ref(0.0)[0]))
    X0 = np.array([[s[0], s[1]] for s in starts])
    kc = np.asarray(ExampleA.state_bounds)
    out: dict[str, Any] = {
        "starts": [list(s) for s in starts],
        "threshold": threshold,
        "dt": dt,
        "t_end": t_end,
        "controllers": {},
    }
    for fam in families:
        cfg = presets.example_a_config(fam) if fam in LAW_MODES else baseline_config(fam)
        res = simulate_many(
            ExampleA(), cfg, X0, t_end, dt, ref, T0=float("inf"), record_every=1, progress=False
        )
        assert res.z is not None and res.x is not None
        t, z1, xs = res.t, res.z[:, :, 0], res.x
        kf = res.metrics["violation_k"].to_numpy(dtype=np.float64, na_value=np.nan)
        ks = [None if np.isnan(v) else int(v) for v in kf]
        rows = []
        for i in range(len(starts)):
            k = ks[i]
            if k is not None:
                status = "refused" if int(k) == 0 else "stopped"
                rows.append({"status": status, "t_c": None, "t_stop": int(k) * dt})
                continue
            peak = np.nanmax(np.abs(xs[i]), axis=0)
            left = bool(np.any(~(peak < kc)))
            assert t is not None
            tc = settling_times(t, z1[i], [threshold])[0]
            rows.append({"status": "left the box" if left else "settled", "t_c": tc})
        out["controllers"][fam] = {"runs": rows, "summary": _summary(rows, starts, levels)}
    return out


def _summary(
    rows: list[dict[str, Any]], starts: Sequence[Any], levels: Sequence[float]
) -> dict[str, Any]:
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    ran = [
        r["t_c"]
        for r in rows
        if r["status"] in ("settled", "left the box") and r["t_c"] is not None
    ]
    per_level: dict[str, float | None] = {}
    for rho in levels:
        vals = [
            r["t_c"]
            for r, s in zip(rows, starts, strict=True)
            if s[2] == rho and r["t_c"] is not None
        ]
        per_level[f"{rho:g}"] = max(vals) if vals else None
    return {
        "counts": counts,
        "t_c_max": max(ran) if ran else None,
        "t_c_median": float(np.median(ran)) if ran else None,
        "t_c_max_per_level": per_level,
    }
