"""Monte Carlo over initial states: admissibility, barrier hits and settling times.

:func:`monte_carlo_settling` draws ``x(0)`` uniformly from a box, runs each start
(:func:`fxtc.analysis.runs.simulate_start`) and collects the outcomes in a
:class:`MonteCarloResult`; ``max |x_i|`` and whether a state bound of the plant was
reached are recorded too.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc import _checks
from fxtc._docs import shared_parameters
from fxtc.analysis.runs import (
    EARLY_WINDOW,
    STATUSES,
    Factory,
    FloatArray,
    Reference,
    StartOutcome,
    as_array,
    as_rows,
    check_jobs,
    run_parallel,
    sample_box,
)
from fxtc.errors import ConfigError

__all__ = ["MonteCarloResult", "monte_carlo_settling"]


@dataclass(eq=False)
class MonteCarloResult:
    """Outcome of :func:`monte_carlo_settling`; row ``k`` belongs to start ``x0[k]``.

    Parameters
    ----------
    x0 : numpy.ndarray
        ``(N, n_x)`` initial physical states.
    z1_0 : numpy.ndarray
        ``(N,)`` initial tracking errors.
    status : numpy.ndarray
        ``(N,)`` strings ``"inadmissible"``, ``"violated"``, ``"admissible"``.
    error_kind : list of (str or None)
        Class name of the stopping error of each start.
    violation_index : numpy.ndarray
        ``(N,)`` 1-based barrier index of a barrier violation, 0 otherwise.
    violation_time : numpy.ndarray
        ``(N,)`` time of the stopping error [s], ``NaN`` if none.
    settling_time : numpy.ndarray
        ``(N,)`` settling time of admissible runs [s], ``NaN`` otherwise or if never.
    max_abs_x : numpy.ndarray
        ``(N, n_x)`` ``max |x_i|`` over the recorded samples, ``NaN`` if none.
    state_exceeded : numpy.ndarray
        ``(N,)`` bool: a state bound was reached.
    nbar : numpy.ndarray
        ``(N, n-1)`` finite-difference ``sup |varrho_{j-1}_dot|``, ``NaN`` if unknown.
    threshold : float
        Band of the settling time.
    t_end : float
        Length of each run [s].
    dt : float
        Sampling period [s].
    info : dict
        Metadata (``box``, ``seed``, ``state_bounds``, labels).
    """

    x0: FloatArray
    z1_0: FloatArray
    status: npt.NDArray[np.str_]
    error_kind: list[str | None]
    violation_index: npt.NDArray[np.int64]
    violation_time: FloatArray
    settling_time: FloatArray
    max_abs_x: FloatArray
    state_exceeded: npt.NDArray[np.bool_]
    nbar: FloatArray
    threshold: float
    t_end: float
    dt: float
    info: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_outcomes(
        cls,
        outcomes: Sequence[StartOutcome],
        threshold: float,
        t_end: float,
        dt: float,
        info: Mapping[str, Any] | None = None,
    ) -> MonteCarloResult:
        """Collect per-start outcomes into arrays.

        Parameters
        ----------
        outcomes : sequence of StartOutcome
            One per start (at least one).
        threshold, t_end, dt : float
            Settling band, duration of the runs [s] and sampling period [s].
        info : Mapping, optional
            Metadata to store.

        Returns
        -------
        MonteCarloResult
            The collected result.
        """
        if not outcomes:
            raise ConfigError("no outcomes to collect", field="n_samples")
        nx = len(outcomes[0].x0)
        nn = max((len(o.nbar) for o in outcomes if o.nbar is not None), default=0)
        return cls(
            x0=np.array([o.x0 for o in outcomes], dtype=np.float64),
            z1_0=np.array([o.z1_0 for o in outcomes], dtype=np.float64),
            status=np.array([o.status for o in outcomes], dtype=np.str_),
            error_kind=[o.error_kind for o in outcomes],
            violation_index=np.array([o.violation_index or 0 for o in outcomes], dtype=np.int64),
            violation_time=as_array([o.violation_time for o in outcomes]),
            settling_time=as_array([o.settling_time for o in outcomes]),
            max_abs_x=as_rows([o.max_abs_x for o in outcomes], nx),
            state_exceeded=np.array([o.state_exceeded for o in outcomes], dtype=np.bool_),
            nbar=as_rows([o.nbar for o in outcomes], nn),
            threshold=float(threshold),
            t_end=float(t_end),
            dt=float(dt),
            info=dict(info or {}),
        )

    def __len__(self) -> int:
        return int(self.status.shape[0])

    def mask(self, status: str) -> npt.NDArray[np.bool_]:
        """Return the boolean mask of the starts with the given status.

        Parameters
        ----------
        status : {"inadmissible", "violated", "admissible"}
            The class.

        Returns
        -------
        numpy.ndarray
            ``(N,)`` bool.

        Raises
        ------
        fxtc.errors.ConfigError
            For an unknown status.
        """
        if status not in STATUSES:
            raise ConfigError(f"status = {status!r}: expected one of {STATUSES}", field="status")
        return np.asarray(self.status == status)

    def summary(self) -> dict[str, Any]:
        """Return the fractions and the settling-time statistics.

        Returns
        -------
        dict
            ``n_samples``; ``n_`` and ``fraction_`` of ``inadmissible``, ``violated``,
            ``admissible`` (of all samples); ``n_violated_within_10ms``;
            ``violation_index_counts`` (barrier index -> count over violated runs); over the
            admissible runs: ``n_settled``, ``settling_time_max``, ``settling_time_median``,
            ``settling_time_p95`` (``None`` if no run settled), ``fraction_state_exceeded``
            and ``fraction_state_exceeded_by_state`` (``None`` if none is admissible),
            ``max_abs_x`` (per state), ``nbar`` (per filter, max over admissible runs); and
            ``threshold``, ``t_end``, ``dt`` and the metadata of :attr:`info`.
        """
        n = len(self)
        inad, viol, ok = (self.mask(s) for s in STATUSES)
        n_ok = int(ok.sum())
        tc = self.settling_time[ok]
        tc = tc[np.isfinite(tc)]
        vtime = self.violation_time[viol]
        counts: dict[str, int] = {}
        for idx in self.violation_index[viol]:
            key = str(int(idx)) if idx else "other"
            counts[key] = counts.get(key, 0) + 1

        def stat(fn: Callable[[FloatArray], Any]) -> float | None:
            return float(fn(tc)) if tc.size else None

        exceeded_by_state: list[float] | None = None
        if n_ok:
            bounds = self.info.get("state_bounds")
            if bounds is not None:
                peaks = self.max_abs_x[ok]
                exceeded_by_state = [
                    float(np.mean(~(peaks[:, i] < b))) for i, b in enumerate(bounds)
                ]
        return {
            "n_samples": n,
            "n_inadmissible": int(inad.sum()),
            "n_violated": int(viol.sum()),
            "n_admissible": n_ok,
            "fraction_inadmissible": float(inad.mean()),
            "fraction_violated": float(viol.mean()),
            "fraction_admissible": float(ok.mean()),
            "n_violated_within_10ms": int(np.sum(vtime <= EARLY_WINDOW + 1e-12)),
            "violation_index_counts": counts,
            "n_settled": int(tc.size),
            "settling_time_max": stat(np.max),
            "settling_time_median": stat(np.median),
            "settling_time_p95": stat(lambda a: np.percentile(a, 95.0)),
            "fraction_state_exceeded": float(self.state_exceeded[ok].mean()) if n_ok else None,
            "fraction_state_exceeded_by_state": exceeded_by_state,
            "max_abs_x": ([float(v) for v in np.max(self.max_abs_x[ok], axis=0)] if n_ok else None),
            "nbar": (
                [float(v) for v in np.max(self.nbar[ok], axis=0)]
                if n_ok and self.nbar.shape[1]
                else None
            ),
            "threshold": self.threshold,
            "t_end": self.t_end,
            "dt": self.dt,
            **{k: v for k, v in self.info.items() if k not in ("state_bounds",)},
            "state_bounds": self.info.get("state_bounds"),
        }


@shared_parameters
def monte_carlo_settling(
    controller_factory: Factory,
    plant_factory: Factory,
    n_samples: int,
    box: Sequence[tuple[float, float]],
    t_end: float,
    dt: float,
    threshold: float = 0.05,
    seed: int = 0,
    reference: Reference | None = None,
    jobs: int | None = None,
) -> MonteCarloResult:
    """Monte Carlo over initial states: admissibility, barrier hits and settling times.

    Parameters
    ----------
    {controller_factory, plant_factory}
    n_samples : int
        Number of initial states.
    box : sequence of (float, float)
        ``(low, high)`` per physical state; Example A: ``[(-0.6, 0.6), (-1, 1)]``.
    t_end : float
        Length of each run [s] (an integer multiple of ``dt``).
    {dt, threshold}
    seed : int, optional
        Seed of the sampler (default 0).
    {reference/default, jobs}

    Returns
    -------
    MonteCarloResult
        Per-start arrays and :meth:`~MonteCarloResult.summary`.

    Raises
    ------
    fxtc.errors.ConfigError
        Invalid ``n_samples``, ``box``, ``t_end``, ``dt``, ``threshold`` or ``jobs``.
    """
    threshold = _checks.positive(threshold, "threshold")
    t_end = _checks.positive(t_end, "t_end")
    dt = _checks.positive(dt, "dt")
    starts = sample_box(n_samples, box, seed)
    outcomes = run_parallel(
        controller_factory,
        plant_factory,
        starts.tolist(),
        t_end,
        dt,
        threshold,
        reference,
        check_jobs(jobs),
    )
    bounds = getattr(plant_factory(), "state_bounds", None)
    info = {
        "box": [list(map(float, b)) for b in box],
        "seed": int(seed),
        "state_bounds": None if bounds is None else [float(b) for b in bounds],
    }
    return MonteCarloResult.from_outcomes(outcomes, threshold, t_end, dt, info)
