"""Equal-count gain search for every controller family, and the Pareto fronts.

Every family gets the same number of configurations: ``budget`` scrambled-Sobol points
(:class:`scipy.stats.qmc.Sobol`, seed 0) in the log of its gains, each gain searched over
``[default / SPAN, default * SPAN]`` around its hand-tuned value (:data:`SEARCH`), on the
same closed loop (Example A from ``x(0) = [0.2, -0.3]``, ``xd = 0.5 sin t``, the paper's
abrupt fault at ``T0 = 10 s``, 20 s at ``dt = 1e-3``) and under the same constraints: the run
is not stopped, every state margin and barrier margin is ``> 0`` and ``peak |u| <= u_limit``
(:data:`U_LIMIT`). The filter time constant is ``tau = 0.01`` for every family.

This is not a budget-fair comparison: the law's search covers ``c1``, ``c2`` and ``c3``
only, not ``a``, ``gamma`` or its other gains, and every family is tuned and evaluated on
the same single scenario (`docs/results.md`, "Not tested").

Two Pareto fronts per family, over the feasible configurations:

* ``front``: error after the fault against the control total variation (both minimised);
* ``front_margin``: error after the fault (minimised) against the minimum state margin
  (maximised).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc import faults, plants
from fxtc._docs import shared_parameters
from fxtc.claims.controllers import run_family
from fxtc.simulation import Sine

__all__ = ["SEARCH", "SPAN", "U_LIMIT", "pareto_mask", "tune_all", "tune_family"]

FloatArray = npt.NDArray[np.float64]

#: The stated input limit of the search: ``peak |u| <= U_LIMIT`` (about 1.3 times the peak
#: of the paper's gains, 23.3).
U_LIMIT = 30.0
#: Each gain is searched over ``[default / SPAN, default * SPAN]`` (log-uniform).
SPAN = 5.0

#: Searched fields and their centres, per family (the other fields keep their preset value).
SEARCH: dict[str, dict[str, list[float]]] = {
    "paper": {"c1": [2.0, 40.0], "c2": [3.0, 5.0], "c3": [0.03, 0.2]},
    "compensated": {"c1": [2.0, 40.0], "c2": [3.0, 5.0], "c3": [0.03, 0.2]},
    "dsc": {"k": [7.0, 40.0]},
    "blf": {"k": [5.0, 40.0], "c": [0.03, 0.2]},
    "integral": {"k": [7.0, 40.0], "ki": [5.0, 200.0]},
}


def pareto_mask(cost: npt.ArrayLike) -> npt.NDArray[np.bool_]:
    """Non-dominated rows of a cost matrix (every column minimised).

    Parameters
    ----------
    cost : array_like
        ``(N, d)`` costs.

    Returns
    -------
    numpy.ndarray
        ``(N,)`` bool, ``True`` for the rows no other row dominates (ties: the first kept).
    """
    c = np.asarray(cost, dtype=np.float64)
    n = c.shape[0]
    keep = np.ones(n, dtype=bool)
    for i in range(n):
        if not keep[i]:
            continue
        dominated = np.all(c <= c[i], axis=1) & np.any(c < c[i], axis=1)
        same = np.all(c == c[i], axis=1)
        same[: i + 1] = False
        if dominated.any():
            keep[i] = False
        keep &= ~same
    return keep


def sample_gains(family: str, budget: int, seed: int = 0) -> dict[str, FloatArray]:
    """Quasi-random gains of one family.

    Parameters
    ----------
    family : str
        A key of :data:`SEARCH`.
    budget : int
        Number of configurations.
    seed : int, optional
        Seed of the scrambled Sobol sequence.

    Returns
    -------
    dict
        Per searched field an array ``(budget, len)``.
    """
    from scipy.stats import qmc  # type: ignore[import-untyped]

    space = SEARCH[family]
    dims = sum(len(v) for v in space.values())
    sob = qmc.Sobol(dims, scramble=True, seed=seed)
    m = int(np.ceil(np.log2(max(budget, 2))))
    pts = sob.random_base2(m)[:budget]
    out: dict[str, FloatArray] = {}
    j = 0
    for name, centre in space.items():
        c = np.asarray(centre, dtype=np.float64)
        u = pts[:, j : j + c.size]
        out[name] = c[None, :] * SPAN ** (2.0 * u - 1.0)
        j += c.size
    return out


def _gains_row(gains: dict[str, FloatArray], i: int) -> dict[str, list[float]]:
    return {k: [float(x) for x in v[i]] for k, v in gains.items()}


@shared_parameters
def tune_family(
    family: str,
    budget: int,
    *,
    u_limit: float = U_LIMIT,
    t_end: float = 20.0,
    T0: float = 10.0,
    dt: float = 1e-3,
    x0: Sequence[float] = (0.2, -0.3),
    reference: Callable[[float], Any] | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """Search one family's gains and return its fronts.

    Parameters
    ----------
    family : str
        A key of :data:`SEARCH`: the family whose gains are searched.
    budget : int
        Number of configurations drawn by :func:`sample_gains` and simulated.
    u_limit : float, optional
        Input limit of the constraints.
    t_end, T0, dt : float, optional
        Horizon, fault onset and sampling period [s].
    x0 : sequence of float, optional
        Start.
    {reference/default}
    seed : int, optional
        Seed of the Sobol sequence.

    Returns
    -------
    dict
        ``budget``, ``feasible`` (count), ``wall_time`` [s], ``search`` (fields and range),
        ``front`` and ``front_margin`` (lists of ``{"error", "total_variation", "margin",
        "peak_u", "rms_u", "gains"}`` sorted by error), ``best`` (the lowest error) and
        ``all`` (every configuration's error, total variation, margin, peak, feasibility).
    """
    ref = reference or Sine(0.5, 1.0)
    plant = plants.ExampleA(faults.AdditiveFault(faults.Abrupt(T0)))
    gains = sample_gains(family, budget, seed)
    start = time.perf_counter()
    table = run_family(family, plant, list(x0), t_end, dt, ref, gains=gains, T0=T0)
    wall = time.perf_counter() - start
    ok = table.feasible(u_limit)
    err = table["error_after_fault"]
    tv = table["total_variation"]
    margin = np.minimum(table["state_margin"], table["barrier_margin"])
    idx = np.flatnonzero(ok)

    def entry(i: int) -> dict[str, Any]:
        return {
            "error": float(err[i]),
            "total_variation": float(tv[i]),
            "margin": float(table["state_margin"][i]),
            "barrier_margin": float(table["barrier_margin"][i]),
            "peak_u": float(table["peak_u"][i]),
            "rms_u": float(table["rms_u"][i]),
            "error_before_fault": float(table["error_before_fault"][i]),
            "gains": _gains_row(gains, int(i)),
        }

    front: list[dict[str, Any]] = []
    front_m: list[dict[str, Any]] = []
    if idx.size:
        f1 = idx[pareto_mask(np.column_stack([err[idx], tv[idx]]))]
        f2 = idx[pareto_mask(np.column_stack([err[idx], -table["state_margin"][idx]]))]
        front = sorted((entry(int(i)) for i in f1), key=lambda e: e["error"])
        front_m = sorted((entry(int(i)) for i in f2), key=lambda e: e["error"])
    best = min(front, key=lambda e: e["error"]) if front else None
    return {
        "budget": int(budget),
        "feasible": int(idx.size),
        "wall_time": wall,
        "u_limit": u_limit,
        "search": {k: {"centre": v, "span": SPAN} for k, v in SEARCH[family].items()},
        "front": front,
        "front_margin": front_m,
        "best": best,
        "all": {
            "error": [None if not np.isfinite(v) else float(v) for v in err],
            "total_variation": [float(v) for v in tv],
            "margin": [None if not np.isfinite(v) else float(v) for v in margin],
            "peak_u": [float(v) for v in table["peak_u"]],
            "feasible": [bool(v) for v in ok],
        },
    }


def tune_all(
    budget: int,
    families: Sequence[str] = ("paper", "compensated", "dsc", "blf", "integral"),
    **kwargs: Any,
) -> dict[str, Any]:
    """Run :func:`tune_family` for every family with the same budget.

    Parameters
    ----------
    budget : int
        Configurations per family.
    families : sequence of str, optional
        Families to tune.
    **kwargs
        Passed to :func:`tune_family`.

    Returns
    -------
    dict
        ``{"controllers": {name: result}, "u_limit", "budget", "setup"}``.
    """
    out = {name: tune_family(name, budget, **kwargs) for name in families}
    return {
        "controllers": out,
        "budget": int(budget),
        "u_limit": kwargs.get("u_limit", U_LIMIT),
        "setup": (
            "Example A, x(0) = [0.2, -0.3], xd = 0.5 sin t, abrupt paper fault at T0 = 10 s, "
            "20 s at dt = 1e-3; scrambled Sobol (seed 0) in log-gain space, each gain in "
            f"[centre/{SPAN:g}, centre*{SPAN:g}]"
        ),
    }
