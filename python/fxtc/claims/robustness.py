"""Robustness studies: measurement noise, sampling period, saturation, model mismatch, faults.

Every study runs the hand-tuned controllers from the usual start under a perturbation swept
over a few magnitudes and reports, per magnitude and controller:

``violation_rate``
    Share of the runs stopped by the controller (a barrier or a non-finite value) or whose
    state reached a constraint (``|x_i| >= kc_i``).
``tracking_error_after_fault``, ``error_after_fault``, ``error_before_fault``,
``total_variation``, ``peak_u``
    Medians over the runs that were not stopped (definitions in :mod:`fxtc.claims.batch`:
    the first is ``max |x_1 - xd|`` from the true state, the second the ``max |z_1|`` the
    controller computes from its noisy measurement).

Example A: the law in both modes and the three baselines, ``x(0) = [0.2, -0.3]``,
``xd = 0.5 sin t``, 8 s with the perturbation or fault at ``T0 = 4 s``. The electromechanical
system (EM): the law in both modes (the baselines have no EM gains), ``x(0) = [0.2, 0, 0]``,
``dt = 1e-4``. Measurement noise is white, Gaussian, of standard deviation ``sigma`` on every
physical state, drawn once per sample (seed 0).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc import faults, plants, presets
from fxtc._docs import documented
from fxtc.claims.controllers import run_family
from fxtc.faults import Saturation
from fxtc.simulation import Sine

__all__ = ["MismatchedCoordinates", "NoisyMeasurement", "robustness_studies"]

FloatArray = npt.NDArray[np.float64]


class _PerturbedPlant:
    """A plant seen through a perturbed measurement or actuation; the dynamics are its own."""

    def __init__(self, plant: Any) -> None:
        self.plant = plant
        self.state_bounds = getattr(plant, "state_bounds", None)
        self.fault = getattr(plant, "fault", None)

    @documented
    def rhs_many(self, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
        """Right-hand side of the true plant (no perturbation in the dynamics)."""
        out: FloatArray = self.plant.rhs_many(t, X, U)
        return out


class NoisyMeasurement(_PerturbedPlant):
    """A plant whose measurement carries white Gaussian noise (per-run ``sigma``).

    Parameters
    ----------
    plant : object
        The plant (``rhs_many``; its ``measure_many`` is applied to the noisy state).
    sigma : float or array_like
        Standard deviation on every physical state, scalar or ``(M,)``.
    seed : int, optional
        Seed of :func:`numpy.random.default_rng`.
    """

    #: The measured ``x_1`` differs from the true one: the tracking error after the fault
    #: is measured from the true states (:func:`fxtc.claims.batch.run_batch`).
    noisy_measurement = True

    def __init__(self, plant: Any, sigma: float | npt.ArrayLike, seed: int = 0) -> None:
        super().__init__(plant)
        self.sigma = np.asarray(sigma, dtype=np.float64)
        self._rng = np.random.default_rng(seed)

    def measurement_noise(self, samples: int, runs: int, nx: int) -> FloatArray:
        """Draw the offsets of `samples` successive measurements at once, for the compiled loop.

        The draws are those :meth:`measure_many` makes, one ``(runs, nx)`` array per sample,
        so ``X + offsets[:, k]`` is its noisy state of sample ``k``.

        Parameters
        ----------
        samples : int
            Samples (measurements) per run.
        runs : int
            Runs.
        nx : int
            Physical states.

        Returns
        -------
        numpy.ndarray
            ``(runs, samples, nx)`` offsets ``sigma * N(0, 1)``.
        """
        sig = self.sigma.reshape(-1, 1) if self.sigma.ndim else self.sigma
        out: FloatArray = (sig * self._rng.standard_normal((samples, runs, nx))).transpose(1, 0, 2)
        return out

    @documented
    def measure_many(self, X: FloatArray) -> FloatArray:
        """Noisy measurement in controller coordinates."""
        sig = self.sigma.reshape(-1, 1) if self.sigma.ndim else self.sigma
        noisy = X + sig * self._rng.standard_normal(X.shape)
        inner = getattr(self.plant, "measure_many", None)
        return np.asarray(inner(noisy), dtype=np.float64) if callable(inner) else noisy

    @documented
    def actuate_many(self, U: FloatArray) -> FloatArray:
        """Apply the plant's actuation map (identity if it has none)."""
        inner = getattr(self.plant, "actuate_many", None)
        return np.asarray(inner(U), dtype=np.float64) if callable(inner) else U


class MismatchedCoordinates(_PerturbedPlant):
    """The electromechanical plant with its coordinate change built from wrong ``Dm`` and ``L``.

    The controller sees ``[x1, x2, x3 / Dm']`` and the motor receives ``V = L' Dm' u`` with
    ``Dm' = dm_factor Dm`` and ``L' = l_factor L`` (per run), while the dynamics keep the
    true values.

    Parameters
    ----------
    plant : fxtc.plants.Electromechanical
        The true plant.
    dm_factor, l_factor : float or array_like
        Relative errors of the assumed ``Dm`` and ``L`` (1: exact), scalar or ``(M,)``.
    """

    def __init__(self, plant: Any, dm_factor: npt.ArrayLike, l_factor: npt.ArrayLike) -> None:
        super().__init__(plant)
        self.dm = np.asarray(dm_factor, dtype=np.float64) * plant.Dm
        self.ll = np.asarray(l_factor, dtype=np.float64) * plant.L

    def assumed_coordinates(self) -> tuple[float, float] | None:
        """Return ``(Dm', L' Dm')`` of a single run, for the compiled loop.

        Returns
        -------
        tuple of float or None
            The assumed ``Dm'`` and ``L' Dm'`` when both are scalars or one-run arrays,
            else ``None`` (the runs go through the NumPy loop of ``simulate_many``).
        """
        if self.dm.size != 1 or self.ll.size != 1:
            return None
        dm = float(self.dm.reshape(-1)[0])
        return dm, float(self.ll.reshape(-1)[0] * self.dm.reshape(-1)[0])

    @documented
    def measure_many(self, X: FloatArray) -> FloatArray:
        """Return the controller coordinates computed with the assumed ``Dm``."""
        out = np.array(X, dtype=np.float64, copy=True)
        out[:, 2] = X[:, 2] / self.dm
        return out

    @documented
    def actuate_many(self, U: FloatArray) -> FloatArray:
        """Voltage with the assumed ``L`` and ``Dm``."""
        out: FloatArray = self.ll * self.dm * U
        return out


def _aggregate(table: Any, groups: npt.NDArray[np.int64], count: int) -> dict[str, list[Any]]:
    stopped = table["stopped"].astype(bool)
    with np.errstate(invalid="ignore"):
        left = ~(table["state_margin"] > 0.0)
    bad = stopped | left
    out: dict[str, list[Any]] = {
        "violation_rate": [],
        "stopped_rate": [],
        "error_after_fault": [],
        "tracking_error_after_fault": [],
        "error_before_fault": [],
        "total_variation": [],
        "peak_u": [],
    }
    for g in range(count):
        sel = groups == g
        out["violation_rate"].append(float(np.mean(bad[sel])))
        out["stopped_rate"].append(float(np.mean(stopped[sel])))
        keep = sel & ~stopped
        for name in (
            "error_after_fault",
            "tracking_error_after_fault",
            "error_before_fault",
            "total_variation",
            "peak_u",
        ):
            vals = table[name][keep]
            vals = vals[np.isfinite(vals)]
            out[name].append(float(np.median(vals)) if vals.size else None)
    return out


def _study(
    values: Sequence[float],
    make_plant: Callable[[FloatArray], Any],
    families: Sequence[str],
    x0: Sequence[float],
    t_end: float,
    dt: float,
    T0: float,
    reference: Callable[[float], Any],
    seeds: int = 1,
    config: Callable[[str], dict[str, Any]] | None = None,
) -> dict[str, Any]:

    vals = np.repeat(np.asarray(values, dtype=np.float64), seeds)
    groups = np.repeat(np.arange(len(values)), seeds)
    res: dict[str, Any] = {}
    for fam in families:
        plant = make_plant(vals)
        X0 = np.tile(np.asarray(x0, dtype=np.float64), (vals.size, 1))
        cfg = config(fam) if config is not None else None
        table = run_family(fam, plant, X0, t_end, dt, reference, T0=T0, config=cfg)
        res[fam] = _aggregate(table, groups, len(values))
    return {"values": [float(v) for v in values], "runs_per_value": seeds, "controllers": res}


def _sampling_study(
    periods: Sequence[float],
    make_plant: Callable[[], Any],
    families: Sequence[str],
    x0: Sequence[float],
    t_end: float,
    T0: float,
    reference: Callable[[float], Any],
    config: Callable[[str], dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """One run per sampling period and family (the period cannot vary across a bank)."""
    res: dict[str, Any] = {"values": list(periods), "runs_per_value": 1, "controllers": {}}
    for fam in families:
        per: dict[str, list[Any]] = {}
        cfg = config(fam) if config is not None else None
        for h in periods:
            table = run_family(fam, make_plant(), [list(x0)], t_end, h, reference, T0=T0,
                               config=cfg)  # fmt: skip
            agg = _aggregate(table, np.zeros(1, dtype=np.int64), 1)
            for k, v in agg.items():
                per.setdefault(k, []).extend(v)
        res["controllers"][fam] = per
    res["parameter"] = "dt (sampling period) [s]"
    return res


def robustness_studies(*, quick: bool = False) -> dict[str, Any]:
    """Run every robustness study (both examples).

    Parameters
    ----------
    quick : bool, optional
        Fewer magnitudes, one noise seed and shorter horizons (for tests).

    Returns
    -------
    dict
        ``{"example_a": {...}, "electromechanical": {...}, "setup": {...}}``; each study has
        ``values``, ``runs_per_value`` and per controller the lists of the module docstring.
    """
    ref = Sine(0.5, 1.0)
    fams = ("paper", "compensated", "dsc", "blf", "integral")
    T0, t_end, dt = (4.0, 8.0, 1e-3) if not quick else (0.5, 1.0, 1e-3)
    x0 = (0.2, -0.3)
    seeds = 1 if quick else 4
    chi = faults.AdditiveFault(faults.Abrupt(T0))

    def a_plant(fault: Any = None) -> Any:
        return plants.ExampleA(fault)

    sigmas = (0.0, 1e-3, 1e-2) if quick else (0.0, 1e-4, 1e-3, 3e-3, 1e-2, 3e-2)
    ex: dict[str, Any] = {}
    ex["noise"] = _study(
        sigmas, lambda v: NoisyMeasurement(a_plant(chi), v), fams, x0, t_end, dt, T0, ref, seeds
    )
    ex["noise"]["parameter"] = "sigma (standard deviation on x1 and x2)"
    dts = (5e-4, 1e-3, 5e-3) if quick else (2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2)
    ex["sampling"] = _sampling_study(dts, lambda: a_plant(chi), fams, x0, t_end, T0, ref)
    limits = (np.inf, 15.0, 5.0) if quick else (np.inf, 30.0, 20.0, 15.0, 10.0, 7.0, 5.0)
    ex["saturation"] = _study(
        limits,
        lambda v: a_plant(faults.CompositeFault(Saturation(v), chi)),
        fams, x0, t_end, dt, T0, ref,
    )  # fmt: skip
    ex["saturation"]["parameter"] = "U (command clipped to |u| <= U, then the paper's fault)"
    biases = (0.0, 20.0) if quick else (0.0, 5.0, 10.0, 20.0, 40.0)
    ex["bias"] = _study(
        biases, lambda v: a_plant(faults.Bias(faults.Abrupt(T0), v)), fams, x0, t_end, dt, T0, ref
    )
    ex["bias"]["parameter"] = "b (u_applied = u + b from T0)"
    rhos = (0.0, 0.75) if quick else (0.0, 0.25, 0.5, 0.75, 0.9)
    ex["loss_of_effectiveness"] = _study(
        rhos,
        lambda v: a_plant(faults.LossOfEffectiveness(faults.Abrupt(T0), v)),
        fams, x0, t_end, dt, T0, ref,
    )  # fmt: skip
    ex["loss_of_effectiveness"]["parameter"] = "rho (u_applied = (1 - rho) u from T0)"
    stuck = (0.0, 5.0) if quick else (-5.0, -2.0, 0.0, 2.0, 5.0)
    ex["stuck"] = _study(
        stuck, lambda v: a_plant(faults.Stuck(T0, v)), fams, x0, t_end, dt, T0, ref
    )
    ex["stuck"]["parameter"] = "value (u_applied = value from T0)"

    em: dict[str, Any] = {}
    laws = ("paper", "compensated")
    e_t_end, e_T0, e_dt = (8.0, 4.0, 1e-4) if not quick else (0.2, 0.1, 1e-4)
    ex0 = (0.2, 0.0, 0.0)

    def em_plant() -> Any:
        return plants.Electromechanical(faults.AdditiveFault(faults.Abrupt(e_T0)))

    def em_cfg(mode: str) -> dict[str, Any]:
        return presets.electromechanical_config(mode)

    factors = (0.8, 1.0, 1.2)
    grid = [(a, b) for a in factors for b in factors]
    if quick:
        grid = [(1.0, 1.0), (0.8, 1.2)]
    em_m: dict[str, Any] = {"values": [list(g) for g in grid], "controllers": {}}
    for fam in laws:
        per: dict[str, list[Any]] = {}
        for dmf, lf in grid:  # one run per point: the compiled loop takes scalar factors
            plant = MismatchedCoordinates(em_plant(), dmf, lf)
            table = run_family(fam, plant, [list(ex0)], e_t_end, e_dt, ref, T0=e_T0,
                               config=em_cfg(fam))  # fmt: skip
            for k, v in _aggregate(table, np.zeros(1, dtype=np.int64), 1).items():
                per.setdefault(k, []).extend(v)
        em_m["controllers"][fam] = per
    em_m["parameter"] = "[Dm'/Dm, L'/L] (assumed over true)"
    em["mismatch"] = em_m
    em_sig = (0.0, 1e-3) if quick else (0.0, 1e-4, 1e-3, 1e-2)
    em["noise"] = _study(
        em_sig, lambda v: NoisyMeasurement(em_plant(), v), laws, ex0, e_t_end, e_dt, e_T0, ref,
        1, em_cfg,
    )  # fmt: skip
    em["noise"]["parameter"] = "sigma (standard deviation on q, q_dot and I, physical units)"
    em_dts = (1e-4, 2e-4) if quick else (1e-4, 2e-4, 5e-4, 1e-3)
    em["sampling"] = _sampling_study(em_dts, em_plant, laws, ex0, e_t_end, e_T0, ref, em_cfg)
    em_lim = (np.inf, 40.0) if quick else (np.inf, 100.0, 60.0, 40.0, 25.0)
    em["saturation"] = _study(
        em_lim,
        lambda v: plants.Electromechanical(
            faults.CompositeFault(Saturation(v), faults.AdditiveFault(faults.Abrupt(e_T0)))
        ),
        laws, ex0, e_t_end, e_dt, e_T0, ref, 1, em_cfg,
    )  # fmt: skip
    em["saturation"]["parameter"] = "U [V] (voltage clipped to |V| <= U, then the fault)"
    return {
        "example_a": ex,
        "electromechanical": em,
        "setup": {
            "example_a": {"x0": list(x0), "t_end": t_end, "T0": T0, "dt": dt, "noise_seeds": seeds},
            "electromechanical": {"x0": list(ex0), "t_end": e_t_end, "T0": e_T0, "dt": e_dt},
            "reference": "xd = 0.5 sin t",
        },
    }
