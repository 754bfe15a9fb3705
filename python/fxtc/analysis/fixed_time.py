"""The fixed-time check: settling time against the distance of ``x(0)`` to the barrier.

:func:`fixed_time_check` tests what "fixed time" claims: a settling time bounded
*uniformly* in the initial state. Starts are placed at increasing distance from the
reference, ``z_1(0) = +-rho kb_1`` for ``rho`` toward 1, on the surfaces ``z_i(0) = offset
kb_i`` (``i >= 2``, built by :func:`fxtc.admissible_start`, so every start passes the first
sample). The observed settling times are compared with the guaranteed bound ``T_max`` of
the analysis (:meth:`fxtc.Controller.fixed_time_bound`, fed with ``Nbar = sup
|varrho_{j-1}_dot|`` estimated from the runs by finite differences) and with the paper's
printed form ``t_max_paper`` (see ``docs/law.md`` §7).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fxtc import _checks
from fxtc._docs import shared_parameters
from fxtc.analysis.runs import (
    ADMISSIBLE,
    INADMISSIBLE,
    VIOLATED,
    Factory,
    FloatArray,
    Reference,
    StartOutcome,
    as_array,
    check_jobs,
    run_parallel,
)
from fxtc.errors import ConfigError
from fxtc.feasibility.start import admissible_start
from fxtc.plants import plant_measure

__all__ = [
    "DEFAULT_LEVELS",
    "FixedTimeResult",
    "check_identity_coordinates",
    "fixed_time_check",
    "fixed_time_starts",
]

#: Default distances ``rho = |z_1(0)|/kb_1`` of :func:`fixed_time_check`.
DEFAULT_LEVELS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99)


@shared_parameters
def fixed_time_starts(
    controller_factory: Factory,
    levels: Sequence[float] = DEFAULT_LEVELS,
    signs: Sequence[float] = (1.0, -1.0),
    offsets: Sequence[float] = (0.0,),
    reference: Reference | None = None,
    dt: float = 1e-4,
) -> list[dict[str, Any]]:
    """Build the initial states of :func:`fixed_time_check` (controller coordinates).

    Parameters
    ----------
    {controller_factory}
    levels : sequence of float
        Distances ``rho = |z_1(0)|/kb_1`` in (0, 1).
    signs : sequence of float, optional
        Signs of ``z_1(0)``.
    offsets : sequence of float, optional
        ``z_i(0)/kb_i`` for ``i >= 2`` (the same for every stage), each in (-1, 1).
    {reference/default, dt/probe}

    Returns
    -------
    list of dict
        ``{"level", "sign", "offset", "z1_0", "x0"}`` per start.

    Raises
    ------
    fxtc.errors.ConfigError
        A level outside (0, 1) or an offset outside (-1, 1).
    """
    for rho in levels:
        if not 0.0 < float(rho) < 1.0:
            raise ConfigError(f"level {rho!r}: must be in (0, 1)", field="levels", value=rho)
    for off in offsets:
        if not -1.0 < float(off) < 1.0:
            raise ConfigError(f"offset {off!r}: must be in (-1, 1)", field="offsets", value=off)
    ctrl = controller_factory()
    kb1 = float(ctrl.to_config()["kb"][0])
    starts = []
    for rho in levels:
        for sgn in signs:
            for off in offsets:
                z1 = math.copysign(float(rho) * kb1, float(sgn))
                x0 = admissible_start(ctrl, z1, reference, float(off), dt, check=False)
                starts.append(
                    {
                        "level": float(rho),
                        "sign": float(sgn),
                        "offset": float(off),
                        "z1_0": z1,
                        "x0": x0,
                    }
                )
    return starts


@dataclass(eq=False)
class FixedTimeResult:
    """Outcome of :func:`fixed_time_check`.

    Parameters
    ----------
    label : str
        Name of the controller (e.g. ``"paper"``).
    starts : list of dict
        Output of :func:`fixed_time_starts`.
    outcomes : list of StartOutcome
        One per start.
    bound : dict or None
        :meth:`fxtc.Controller.fixed_time_bound` for the estimated ``Nbar`` (arrays as
        lists), or ``None`` if the controller has no such bound (the baselines).
    kb1 : float
        The first barrier ``kb_1``.
    threshold : float
        The settling band on ``|z_1|``.
    t_end : float
        Duration of every run [s].
    dt : float
        Their sampling period [s].
    """

    label: str
    starts: list[dict[str, Any]]
    outcomes: list[StartOutcome]
    bound: dict[str, Any] | None
    kb1: float
    threshold: float
    t_end: float
    dt: float

    @classmethod
    def from_outcomes(
        cls,
        label: str,
        controller_factory: Factory,
        starts: Sequence[dict[str, Any]],
        outcomes: Sequence[StartOutcome],
        threshold: float,
        t_end: float,
        dt: float,
        theta: float = 0.5,
        vbar: float = 1.0,
        bound_factory: Factory | None = None,
    ) -> FixedTimeResult:
        """Combine starts and outcomes, estimate ``Nbar`` and evaluate ``T_max``.

        Parameters
        ----------
        label : str
            Name of the controller.
        controller_factory : callable
            Returns a fresh controller (asked for ``kb`` and ``fixed_time_bound``).
        starts : sequence of dict
            Output of :func:`fixed_time_starts`.
        outcomes : sequence of StartOutcome
            One per start, in the same order.
        threshold, t_end, dt : float
            Settling band, duration of the runs [s] and sampling period [s].
        theta : float, optional
            ``theta`` of Lemma 2 for the bound (default 0.5).
        vbar : float, optional
            ``Vbar`` of the bound (default 1).
        bound_factory : callable, optional
            Builds the controller whose ``fixed_time_bound`` is evaluated (default
            `controller_factory`); e.g. the compiled law when the runs used another
            implementation of the same configuration.

        Returns
        -------
        FixedTimeResult
            The result; ``Nbar`` is the maximum over the runs that completed (over all
            runs with at least two samples if none did).
        """
        if len(starts) != len(outcomes):
            raise ConfigError(
                f"{len(starts)} starts but {len(outcomes)} outcomes", field="outcomes"
            )
        ctrl = controller_factory()
        kb1 = float(ctrl.to_config()["kb"][0])
        nbars = [o.nbar for o in outcomes if o.status == ADMISSIBLE and o.nbar is not None]
        if not nbars:
            nbars = [o.nbar for o in outcomes if o.nbar is not None]
        bound: dict[str, Any] | None = None
        bounder = ctrl if bound_factory is None else bound_factory()
        fn = getattr(bounder, "fixed_time_bound", None)
        if callable(fn) and nbars:
            nbar = np.max(np.array(nbars, dtype=np.float64), axis=0)
            raw = fn(nbar, theta=theta, vbar=vbar)
            bound = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in raw.items()}
        return cls(
            label=label,
            starts=[dict(s) for s in starts],
            outcomes=list(outcomes),
            bound=bound,
            kb1=kb1,
            threshold=float(threshold),
            t_end=float(t_end),
            dt=float(dt),
        )

    @property
    def levels(self) -> FloatArray:
        """numpy.ndarray: ``(N,)`` ``|z_1(0)|/kb_1`` of each start."""
        return np.array([s["level"] for s in self.starts], dtype=np.float64)

    @property
    def abs_z1_0(self) -> FloatArray:
        """numpy.ndarray: ``(N,)`` ``|z_1(0)|`` of each start."""
        return np.abs(np.array([o.z1_0 for o in self.outcomes], dtype=np.float64))

    @property
    def settling_time(self) -> FloatArray:
        """numpy.ndarray: ``(N,)`` settling times, ``NaN`` if not admissible or never settled."""
        return as_array([o.settling_time for o in self.outcomes])

    @property
    def status(self) -> list[str]:
        """List of str: Status of each start."""
        return [o.status for o in self.outcomes]

    def summary(self) -> dict[str, Any]:
        """Return the verdict of the check.

        Returns
        -------
        dict
            ``label``, ``n_starts``, ``n_admissible``, ``n_violated``, ``n_inadmissible``,
            ``n_settled``; ``settling_time_max`` (sup over settled runs, ``None`` if none);
            ``settling_time_by_level`` (level -> max over that level's settled runs, or
            ``None``); ``largest_settled_level``; ``all_admissible_settled``; ``bounded``
            (every admissible run settled before ``t_end``); ``t_max``, ``t_max_paper``
            (``None`` without a bound); ``within_t_max``; ``t_max_over_observed``;
            ``nbar``; ``violation_times`` (level -> earliest barrier hit);
            ``threshold``, ``t_end``, ``dt``.
        """
        tc = self.settling_time
        lv = self.levels
        st = np.array(self.status)
        ok = st == ADMISSIBLE
        settled = ok & np.isfinite(tc)
        by_level: dict[str, float | None] = {}
        viol_times: dict[str, float] = {}
        for rho in sorted(set(lv.tolist())):
            sel = settled & (lv == rho)
            by_level[f"{rho:g}"] = float(np.max(tc[sel])) if sel.any() else None
            for o, level in zip(self.outcomes, lv, strict=True):
                if level == rho and o.status == VIOLATED and o.violation_time is not None:
                    key = f"{rho:g}"
                    viol_times[key] = min(viol_times.get(key, math.inf), o.violation_time)
        sup = float(np.max(tc[settled])) if settled.any() else None
        t_max = None if self.bound is None else float(self.bound["t_max"])
        t_max_paper = None if self.bound is None else float(self.bound["t_max_paper"])
        all_settled = bool(ok.any() and settled[ok].all())
        return {
            "label": self.label,
            "n_starts": len(self.outcomes),
            "n_admissible": int(ok.sum()),
            "n_violated": int(np.sum(st == VIOLATED)),
            "n_inadmissible": int(np.sum(st == INADMISSIBLE)),
            "n_settled": int(settled.sum()),
            "settling_time_max": sup,
            "settling_time_by_level": by_level,
            "largest_settled_level": float(np.max(lv[settled])) if settled.any() else None,
            "all_admissible_settled": all_settled,
            "bounded": bool(all_settled and sup is not None and sup < self.t_end),
            "t_max": t_max,
            "t_max_paper": t_max_paper,
            "within_t_max": None if t_max is None or sup is None else bool(sup <= t_max),
            "t_max_over_observed": (
                None if t_max is None or sup is None or sup <= 0.0 else t_max / sup
            ),
            "nbar": None if self.bound is None else self.bound.get("nbar"),
            "violation_times": viol_times,
            "threshold": self.threshold,
            "t_end": self.t_end,
            "dt": self.dt,
        }

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-serialisable description (summary, bound and every start).

        Returns
        -------
        dict
            Keys ``summary``, ``bound``, ``kb1``, ``starts`` (each start's level, sign,
            offset and outcome).
        """
        rows = []
        for s, o in zip(self.starts, self.outcomes, strict=True):
            rows.append(
                {"level": s["level"], "sign": s["sign"], "offset": s["offset"], **o.to_dict()}
            )
        return {"summary": self.summary(), "bound": self.bound, "kb1": self.kb1, "starts": rows}


@shared_parameters
def fixed_time_check(
    controller_factory: Factory,
    plant_factory: Factory,
    levels: Sequence[float] = DEFAULT_LEVELS,
    t_end: float = 2.0,
    dt: float = 1e-4,
    threshold: float = 0.05,
    reference: Reference | None = None,
    signs: Sequence[float] = (1.0, -1.0),
    offsets: Sequence[float] = (0.0,),
    theta: float = 0.5,
    vbar: float = 1.0,
    label: str | None = None,
    jobs: int | None = None,
) -> FixedTimeResult:
    """Check the fixed-time claim: a settling time bounded uniformly in ``x(0)``.

    Starts are built by :func:`fixed_time_starts` (``z_1(0) = +-rho kb_1`` for each level,
    ``z_i(0) = offset kb_i``), simulated, and their settling times compared with ``T_max``
    of :meth:`fxtc.Controller.fixed_time_bound` evaluated at the ``Nbar`` observed in the
    runs.

    Parameters
    ----------
    {controller_factory}
    plant_factory : callable
        Returns a plant whose ``measure`` is the identity (controller coordinates are
        physical coordinates), e.g. :class:`fxtc.plants.ExampleA`.
    levels : sequence of float, optional
        ``|z_1(0)|/kb_1`` in (0, 1), default :data:`DEFAULT_LEVELS` (0.1 to 0.99).
    t_end : float, optional
        Length of each run [s] (default 2).
    dt : float, optional
        Sampling period [s] (default 1e-4: starts near the barrier need it).
    {threshold, reference/default}
    signs : sequence of float, optional
        Signs of ``z_1(0)`` (default both).
    offsets : sequence of float, optional
        ``z_i(0)/kb_i`` for ``i >= 2`` (default 0 only).
    theta : float, optional
        ``theta`` of Lemma 2 (default 0.5).
    vbar : float, optional
        ``Vbar`` of the bound (default 1).
    label : str, optional
        Name stored in the result (default: the controller's ``mode``).
    {jobs}

    Returns
    -------
    FixedTimeResult
        Starts, outcomes, the bound and :meth:`~FixedTimeResult.summary`.

    Raises
    ------
    fxtc.errors.ConfigError
        Invalid levels, offsets, times or jobs, or a plant whose coordinates differ from
        the controller's.
    """
    threshold = _checks.positive(threshold, "threshold")
    t_end = _checks.positive(t_end, "t_end")
    dt = _checks.positive(dt, "dt")
    n_jobs = check_jobs(jobs)
    starts = fixed_time_starts(controller_factory, levels, signs, offsets, reference, dt)
    check_identity_coordinates(plant_factory(), [s["x0"] for s in starts])
    outcomes = run_parallel(
        controller_factory,
        plant_factory,
        [s["x0"] for s in starts],
        t_end,
        dt,
        threshold,
        reference,
        n_jobs,
    )
    name = label if label is not None else str(controller_factory().to_config().get("mode"))
    return FixedTimeResult.from_outcomes(
        name, controller_factory, starts, outcomes, threshold, t_end, dt, theta, vbar
    )


def check_identity_coordinates(plant: Any, states: Sequence[Sequence[float]]) -> None:
    """Check that a plant's ``measure`` leaves the given states unchanged.

    Parameters
    ----------
    plant : object
        The plant.
    states : sequence of sequence of float
        States in controller coordinates.

    Raises
    ------
    fxtc.errors.ConfigError
        If ``measure(x) != x`` for one of them (the fixed-time check builds its starts in
        controller coordinates and passes them to the plant unchanged).
    """
    measure = plant_measure(plant)
    if measure is None:
        return
    for x in states:
        y = measure(list(x))
        if len(y) != len(x) or any(
            not math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12) for a, b in zip(x, y, strict=False)
        ):
            raise ConfigError(
                f"plant {type(plant).__name__}: controller coordinates differ from the physical "
                "ones; the fixed-time check needs a plant whose measure() is the identity",
                field="plant",
            )
