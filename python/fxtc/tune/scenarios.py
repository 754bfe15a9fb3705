"""Scenarios of a gain search, and the closed-loop metrics of many configurations on them.

A scenario is one closed loop a configuration must handle: a start ``x0``, a fault (kind,
onset ``T0`` and size) and a sine reference. :func:`evaluate` runs every configuration on
every scenario through :func:`fxtc.simulate_many`, one call per group of scenarios sharing a
fault kind and a reference, with the gains, starts, onsets and sizes as per-run values.

Metrics of one run (the ``METRICS`` keys), from ``t_from`` on where a window is involved:

=====================  =================================================================
``error_after_fault``  ``max |z_1|`` after the onset (``max_abs_z1_after_fault``)
``error_before_fault`` ``max |z_1|`` from 1 s to the onset
``settling_time``      first time after which ``|z_1| <= 0.05`` (``t_c_0.05``)
``peak_u``             ``max |u|``
``tv_u``               total variation of ``u`` per second over ``t >= t_from``
``rms_u``              RMS of ``u`` over ``t >= t_from``
``margin``             the smaller of the state and barrier margins (``> 0``: held;
                       the barrier margin alone for a plant without state bounds)
``failed``             1 for a run stopped by an error, else 0
=====================  =================================================================

A failed run has ``inf`` errors and ``-inf`` margin, so it never looks good.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc import faults
from fxtc.ensemble import simulate_many
from fxtc.errors import ConfigError
from fxtc.plants import Electromechanical, ExampleA
from fxtc.references import Sine

__all__ = ["FAULT_KINDS", "METRICS", "Scenario", "evaluate", "sample_scenarios"]

FloatArray = npt.NDArray[np.float64]

#: Fault kinds of a scenario: the size is the gain of the paper's ``chi`` (additive), the
#: lost share ``rho`` (loss) or the bias ``b`` (bias); ``none`` is a healthy actuator.
FAULT_KINDS = ("none", "additive", "loss", "bias")
#: The metrics :func:`evaluate` returns, per configuration and scenario.
METRICS = (
    "error_after_fault",
    "error_before_fault",
    "settling_time",
    "peak_u",
    "tv_u",
    "rms_u",
    "margin",
    "failed",
)


@dataclass(frozen=True)
class Scenario:
    """One closed loop of a search.

    Parameters
    ----------
    x0 : tuple of float
        The start.
    fault : {"none", "additive", "loss", "bias"}, optional
        The fault kind (default the paper's additive fault).
    T0 : float, optional
        The abrupt fault's onset [s], also the end of the settling window.
    size : float, optional
        The fault's size (see :data:`FAULT_KINDS`); default 5, the paper's ``chi`` gain.
    amplitude, omega : float, optional
        The reference ``amplitude sin(omega t)``.
    """

    x0: tuple[float, ...]
    fault: str = "additive"
    T0: float = 10.0
    size: float = 5.0
    amplitude: float = 0.5
    omega: float = 1.0

    def __post_init__(self) -> None:
        if self.fault not in FAULT_KINDS:
            raise ConfigError(f"scenario.fault: expected one of {FAULT_KINDS}, got {self.fault!r}")
        for name in ("T0", "size", "amplitude", "omega"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
                raise ConfigError(f"scenario.{name}: expected a finite number, got {v!r}"[:190])
        if not all(isinstance(v, (int, float)) and np.isfinite(v) for v in self.x0):
            raise ConfigError(f"scenario.x0: expected finite numbers, got {self.x0!r}"[:190])


def sample_scenarios(
    n: int,
    x0: Sequence[float],
    *,
    seed: int = 0,
    T0: tuple[float, float] = (5.0, 12.0),
    amplitude: tuple[float, float] = (0.3, 0.5),
    omega: tuple[float, float] = (0.5, 1.5),
    start_scale: tuple[float, float] = (0.5, 1.0),
    kinds: Sequence[str] = ("additive", "loss", "bias", "none"),
) -> list[Scenario]:
    """Draw ``n`` scenarios around a nominal start.

    Parameters
    ----------
    n : int
        Number of scenarios.
    x0 : sequence of float
        The nominal start; each scenario scales every entry by a factor in `start_scale`.
    seed : int, optional
        Seed of :func:`numpy.random.default_rng`; a training and a held-out set use
        different seeds.
    T0, amplitude, omega, start_scale : tuple of float, optional
        Uniform ranges of the onset, the reference and the start's scale.
    kinds : sequence of str, optional
        Fault kinds, cycled over the scenarios. Sizes: additive ``chi`` gain in [2.5, 7.5],
        lost share in [0.2, 0.6], bias in [-2, 2].

    Returns
    -------
    list of Scenario
        The scenarios.
    """
    rng = np.random.default_rng(seed)
    size_range = {"additive": (2.5, 7.5), "loss": (0.2, 0.6), "bias": (-2.0, 2.0), "none": (0, 0)}
    out = []
    for i in range(int(n)):
        kind = kinds[i % len(kinds)]
        scale = rng.uniform(*start_scale, size=len(x0))
        out.append(
            Scenario(
                x0=tuple(float(v) for v in np.asarray(x0, dtype=np.float64) * scale),
                fault=kind,
                T0=float(rng.uniform(*T0)),
                size=float(rng.uniform(*size_range[kind])),
                amplitude=float(rng.uniform(*amplitude)),
                omega=float(rng.uniform(*omega)),
            )
        )
    return out


def _fault(kind: str, T0: FloatArray, size: FloatArray) -> Any:
    step = faults.Abrupt(T0)
    if kind == "additive":
        return faults.AdditiveFault(step, faults.PaperChi(gain=size))
    if kind == "loss":
        return faults.LossOfEffectiveness(step, rho=size)
    if kind == "bias":
        return faults.Bias(step, b=size)
    return None


def _with_fault(plant: Any, fault: Any) -> Any:
    """Put `fault` on the plant's input (a built-in plant keeps its compiled loop)."""
    if type(plant) in (ExampleA, Electromechanical):
        out = copy.copy(plant)
        out.fault = fault
        return out
    return plant if fault is None else faults.with_fault(plant, fault)


def _run_metrics(res: Any, t_from: float) -> dict[str, FloatArray]:
    m = res.metrics
    ok = np.asarray(res.ok, dtype=bool)
    span = max(res.t_end - t_from, res.dt)
    tv = m["tv_u"].to_numpy(dtype=np.float64) / span
    rms = m["rms_u"].to_numpy(dtype=np.float64)
    peak = np.maximum(np.abs(m["u_min"].to_numpy()), np.abs(m["u_max"].to_numpy()))
    # a plant without state bounds has no state margin (NaN): the barrier margin then decides
    margin = np.fmin(
        m["state_margin_min"].to_numpy(dtype=np.float64),
        m["barrier_margin_min"].to_numpy(dtype=np.float64),
    )
    out = {
        "error_after_fault": m["max_abs_z1_after_fault"].to_numpy(dtype=np.float64),
        "error_before_fault": m["max_abs_z1_1s_to_fault"].to_numpy(dtype=np.float64),
        "settling_time": m["t_c_0.05"].to_numpy(dtype=np.float64),
        "peak_u": peak.astype(np.float64),
        "tv_u": tv,
        "rms_u": rms,
        "margin": margin.astype(np.float64),
        "failed": (~ok).astype(np.float64),
    }
    bad = ~ok
    for name in ("error_after_fault", "error_before_fault", "settling_time", "peak_u", "tv_u"):
        out[name] = np.where(bad | ~np.isfinite(out[name]), np.inf, out[name])
    out["rms_u"] = np.where(bad, np.inf, out["rms_u"])
    out["margin"] = np.where(bad | ~np.isfinite(out["margin"]), -np.inf, out["margin"])
    return out


def evaluate(
    plant: Any,
    template: Mapping[str, Any],
    overrides: Mapping[str, FloatArray],
    scenarios: Sequence[Scenario],
    *,
    t_end: float,
    dt: float,
    t_from: float = 1.0,
    threads: int | None = None,
) -> dict[str, FloatArray]:
    """Run ``P`` configurations on ``S`` scenarios.

    Parameters
    ----------
    plant : object
        The plant without a fault (a built-in plant or a user plant); each scenario puts its
        fault on the input.
    template : mapping
        The configuration the overrides modify (the law or a baseline).
    overrides : mapping of str to numpy.ndarray
        Per configuration: ``(P,)`` for a scalar field, ``(P, len)`` for a list field, as
        for :func:`fxtc.simulate_many`.
    scenarios : sequence of Scenario
        The ``S`` scenarios.
    t_end, dt : float
        Horizon and sampling period [s].
    t_from : float, optional
        Start of the windows of ``tv_u`` and ``rms_u`` [s].
    threads : int, optional
        Threads of :func:`fxtc.simulate_many`.

    Returns
    -------
    dict of str to numpy.ndarray
        Per metric of :data:`METRICS` a ``(P, S)`` array.
    """
    P = int(next(iter(overrides.values())).shape[0]) if overrides else 1
    S = len(scenarios)
    out = {name: np.full((P, S), np.nan) for name in METRICS}
    groups: dict[tuple[str, float, float], list[int]] = {}
    for j, sc in enumerate(scenarios):
        groups.setdefault((sc.fault, sc.amplitude, sc.omega), []).append(j)
    for (kind, amp, om), idx in groups.items():
        cols = np.asarray(idx)
        reps = len(idx)
        X0 = np.tile(np.asarray([scenarios[j].x0 for j in idx], dtype=np.float64), (P, 1))
        T0 = np.tile(np.asarray([scenarios[j].T0 for j in idx], dtype=np.float64), P)
        size = np.tile(np.asarray([scenarios[j].size for j in idx], dtype=np.float64), P)
        ovr = {
            k: np.repeat(np.asarray(v, dtype=np.float64), reps, axis=0)
            for k, v in overrides.items()
        }
        res = simulate_many(
            _with_fault(plant, _fault(kind, T0, size)),
            dict(template),
            X0,
            t_end,
            dt,
            Sine(amp, om),
            T0=T0,
            overrides=ovr or None,
            threads=threads,
            progress=False,
            effort_from=t_from,
        )
        for name, values in _run_metrics(res, t_from).items():
            out[name][:, cols] = values.reshape(P, reps)
    return out
