"""Engine-backed runs of the extras of the study: the Monte Carlo and the fixed-time sweep.

Each function is a unit of work of :func:`fxtc.study.run.reproduce` (picklable arguments,
run in a worker process or in this one):

* :func:`monte_carlo` - full-length Example A runs from the Monte Carlo starts, through
  :func:`fxtc.montecarlo.study.monte_carlo_starts`;
* :func:`law_sweep` - the fixed-time sweep of the law through :func:`fxtc.simulate_many`,
  full length, plus a recorded run over the first :data:`fxtc.study.cases.NBAR_T_END`
  seconds to estimate ``Nbar`` (``varrho_1`` is recovered from the recorded filter state
  ``s_2 = x_2 - z_2``, exactly, by inverting the filter update of ``docs/law.md`` §8);
* :func:`baseline_sweep` - the fixed-time sweep of a baseline through
  :func:`fxtc.simulate_many` (the compiled baseline lanes), full length;
* :func:`baseline_case` - one case of the baseline comparison on the compiled baseline
  lanes, with the metrics row of :func:`fxtc.study.run.run_case`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc import plants, presets
from fxtc.analysis import StartOutcome
from fxtc.case import Case, metrics_row
from fxtc.ensemble import simulate_many
from fxtc.montecarlo.study import monte_carlo_starts, outcomes_from_table
from fxtc.result import THRESHOLDS, convergence_time, max_abs_in_window
from fxtc.simulation import Sine
from fxtc.study import cases as plan

__all__ = ["baseline_case", "baseline_sweep", "horizon_of", "law_sweep", "monte_carlo"]

#: The reference of Example A.
_REFERENCE = Sine(0.5, 1.0)


def horizon_of(t_end: float, dt: float) -> float:
    """Return ``t_end`` rounded to a whole number of samples (at least one).

    Parameters
    ----------
    t_end : float
        Requested horizon [s].
    dt : float
        Sampling period [s].

    Returns
    -------
    float
        ``max(1, round(t_end / dt)) * dt``.
    """
    return max(1, round(t_end / dt)) * dt


def monte_carlo(
    mode: str, starts: Sequence[Sequence[float]], t_end: float, threads: int | None
) -> Any:
    """Run the Monte Carlo of one mode (full-length runs through the engine).

    Parameters
    ----------
    mode : {"paper", "compensated"}
        Mode of the law.
    starts : sequence of sequence of float
        ``(M, 2)`` initial states.
    t_end : float
        Length of every run [s].
    threads : int or None
        Engine threads.

    Returns
    -------
    fxtc.analysis.MonteCarloResult
        One entry per start, in order.
    """
    info = {"box": [list(b) for b in plan.MC_BOX], "seed": 0, "state_bounds": [0.6, 1.0]}
    return monte_carlo_starts(
        np.asarray(starts, dtype=np.float64),
        mode=mode,
        t_end=horizon_of(t_end, plan.MC_DT),
        dt=plan.MC_DT,
        threshold=plan.EXTRAS_THRESHOLD,
        threads=threads,
        info=info,
        peaks=True,
    )


def _nbar(x: npt.NDArray[np.float64], z: npt.NDArray[np.float64], tau: float, dt: float) -> Any:
    """``sup |d varrho_1/dt|`` per run by finite differences, from recorded ``x`` and ``z``."""
    s = x[:, :, 1] - z[:, :, 1]  # s_2, the filter state used at each sample
    e = math.exp(-dt / tau)
    # s_{k+1} = varrho_k + (s_k - varrho_k) e  =>  varrho_k = (s_{k+1} - e s_k) / (1 - e)
    varrho = (s[:, 1:] - e * s[:, :-1]) / (1.0 - e)
    with np.errstate(invalid="ignore"):
        slope = np.abs(np.diff(varrho, axis=1)) / dt
    out = []
    for row in slope:
        ok = row[np.isfinite(row)]
        out.append(None if ok.size == 0 else (float(ok.max()),))
    return out


def law_sweep(
    mode: str, starts: Sequence[Sequence[float]], t_end: float, threads: int | None
) -> list[StartOutcome]:
    """Run the fixed-time sweep of the law (full-length runs through the engine).

    Parameters
    ----------
    mode : {"paper", "compensated"}
        Mode of the law.
    starts : sequence of sequence of float
        ``(M, 2)`` initial states (:func:`fxtc.analysis.fixed_time_starts`).
    t_end : float
        Length of every run [s], rounded to whole samples of ``plan.FT_DT``.
    threads : int or None
        Worker threads of :func:`fxtc.simulate_many` (``None``: one per core).

    Returns
    -------
    list of fxtc.analysis.StartOutcome
        One per start; ``nbar`` is estimated over the first ``min(t_end, NBAR_T_END)`` s.
    """
    cfg = presets.example_a_config(mode)
    x0 = np.asarray(starts, dtype=np.float64)
    dt = plan.FT_DT
    outcomes = _sweep(cfg, x0, t_end, threads)
    early = simulate_many(
        plants.ExampleA(), cfg, x0, horizon_of(min(t_end, plan.NBAR_T_END), dt), dt,
        _REFERENCE, threads=threads, progress=False, record_every=1,
    )  # fmt: skip
    assert early.x is not None and early.z is not None
    nbars = _nbar(early.x, early.z, float(cfg["tau"][0]), dt)
    return [dataclasses.replace(o, nbar=nb) for o, nb in zip(outcomes, nbars, strict=True)]


def baseline_sweep(
    kind: str, gains: Mapping[str, Sequence[float]], starts: Sequence[Sequence[float]],
    t_end: float, threads: int | None = None,
) -> list[StartOutcome]:  # fmt: skip
    """Run the fixed-time sweep of a baseline (full-length runs through the engine).

    Parameters
    ----------
    kind : {"dsc", "blf"}
        The baseline.
    gains : Mapping
        Its gains (``k``, ``tau``, and ``c``, ``kb`` for ``"blf"``).
    starts : sequence of sequence of float
        ``(M, 2)`` initial states.
    t_end : float
        Length of every run [s].
    threads : int or None, optional
        Engine threads.

    Returns
    -------
    list of fxtc.analysis.StartOutcome
        One per start (``nbar`` is ``None``: the estimate is the law's).
    """
    cfg = {"kind": kind, **{k: list(v) for k, v in gains.items()}}
    return _sweep(cfg, np.asarray(starts, dtype=np.float64), t_end, threads)


def _sweep(
    cfg: Mapping[str, Any], x0: npt.NDArray[np.float64], t_end: float, threads: int | None
) -> list[StartOutcome]:
    """Full-length Example A runs of `cfg` from `x0` at the sweep's ``dt``, as outcomes."""
    dt = plan.FT_DT
    table = simulate_many(
        plants.ExampleA(), cfg, x0, horizon_of(t_end, dt), dt, _REFERENCE,
        threads=threads, progress=False,
    )  # fmt: skip
    return outcomes_from_table(table.metrics, plan.EXTRAS_THRESHOLD, _REFERENCE(0.0)[0], dt)


def baseline_case(case: Case) -> dict[str, Any] | None:
    """Run one baseline case on the compiled baseline lanes; return ``run_case``'s result.

    The run is :func:`fxtc.simulate`'s to the last bit (``tests/test_ensemble_baselines.py``),
    and the metrics are computed from its recorded samples as
    :meth:`fxtc.SimulationResult.metrics` computes them.

    Parameters
    ----------
    case : fxtc.case.Case
        A case of the baseline comparison (no figures or data files are written).

    Returns
    -------
    dict or None
        ``{"row", "seconds", "plot_seconds", "violation"}`` as
        :func:`fxtc.study.run.run_case` returns them, or ``None`` if the run stopped early
        (the caller runs it through :func:`fxtc.simulate` then, for the stopped run's
        figures).
    """
    plant, ctrl, reference = case.build("compiled")
    start = time.perf_counter()
    res = simulate_many(
        plant, ctrl, np.asarray([case.x0], dtype=np.float64), case.t_end, case.dt, reference,
        record_every=1, threads=1, progress=False, substeps=case.substeps,
    )  # fmt: skip
    seconds = time.perf_counter() - start
    if not bool(res.ok[0]) or res.t is None or res.x is None or res.u is None or res.z is None:
        return None
    t, x, v, z = res.t, res.x[0], res.u[0], res.z[0]
    end = math.inf if case.T0 is None else float(case.T0)
    kb = np.asarray(ctrl.to_config()["kb"], dtype=np.float64)
    peak = np.max(np.abs(x), axis=0)
    state_margin = [float(b - p) for b, p in zip(plant.state_bounds, peak, strict=True)]
    metrics: dict[str, Any] = {
        "t_c": {str(thr): convergence_time(t, z[:, 0], thr, end) for thr in THRESHOLDS},
        "max_abs_z1": max_abs_in_window(t, z[:, 0]),
        "max_abs_z1_1s_to_fault": max_abs_in_window(t, z[:, 0], 1.0, end),
        "max_abs_z1_after_fault": (
            None if case.T0 is None else max_abs_in_window(t, z[:, 0], end, math.inf)
        ),
        "u_min": float(np.min(v)),
        "u_max": float(np.max(v)),
        "state_margin": state_margin,
        "barrier_margin": [float(m) for m in np.min(kb - np.abs(z), axis=0)],
        "violation": any(m <= 0.0 for m in state_margin),
        "finite": bool(np.isfinite(x).all() and np.isfinite(v).all() and np.isfinite(z).all()),
    }
    return {
        "row": metrics_row(case, metrics),
        "seconds": seconds,
        "plot_seconds": 0.0,
        "violation": None,
    }
