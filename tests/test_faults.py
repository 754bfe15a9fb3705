"""Fault profiles and actuator-fault models."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from fxtc import faults, plants
from fxtc.errors import ConfigError


def test_incipient_profile_at_and_around_onset() -> None:
    k = faults.Incipient(10.0, 8.0)
    assert k(0.0) == 0.0
    assert k(math.nextafter(10.0, 0.0)) == 0.0
    assert k(10.0) == 0.0  # 1 - exp(0)
    assert k(10.125) == pytest.approx(1.0 - math.exp(-1.0), rel=1e-15)
    assert k(10.0 + 1e-9) == pytest.approx(8e-9, rel=1e-6)
    assert k(30.0) == pytest.approx(1.0, abs=1e-15)
    ts = [10.0 + 0.01 * i for i in range(200)]
    vals = [k(t) for t in ts]
    assert all(b > a for a, b in itertools.pairwise(vals))  # strictly increasing
    assert all(0.0 <= v < 1.0 for v in vals)


def test_abrupt_profile_is_an_exact_step() -> None:
    k = faults.Abrupt(4.0)
    assert k(math.nextafter(4.0, 0.0)) == 0.0
    assert k(4.0) == 1.0
    assert k(1e6) == 1.0 and k(-1.0) == 0.0
    assert isinstance(k, faults.Profile)


@pytest.mark.parametrize("bad", [math.nan, math.inf, "1"])
def test_profiles_reject_bad_parameters(bad: object) -> None:
    with pytest.raises(ConfigError, match="T0"):
        faults.Abrupt(bad)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="nu"):
        faults.Incipient(1.0, bad)  # type: ignore[arg-type]


def test_incipient_rejects_non_positive_rate() -> None:
    for nu in (0.0, -8.0):
        with pytest.raises(ConfigError, match="nu"):
            faults.Incipient(1.0, nu)


def test_paper_chi() -> None:
    chi = faults.PaperChi()
    assert chi((0.2, -0.3), 0.0) == pytest.approx(5.0 * (-0.06) + 5.0)
    assert chi((0.0, 0.0), math.pi / 2) == pytest.approx(5.0 * 0.3 + 5.0)
    assert faults.PaperChi(gain=1.0, weight=0.0, offset=0.0)((2.0, 3.0), 1.0) == 6.0


def test_additive_fault() -> None:
    f = faults.AdditiveFault(faults.Abrupt(1.0))
    x = (0.2, -0.3)
    assert f.apply(0.5, x, 2.0) == 2.0
    assert f.apply(1.0, x, 2.0) == pytest.approx(2.0 + faults.PaperChi()(x, 2.0))
    assert f.onset == 1.0
    assert isinstance(f, faults.Fault)
    g = faults.AdditiveFault(faults.Incipient(0.0, 1.0), chi=lambda x, u: 10.0)
    assert g.apply(math.log(2.0), x, 0.0) == pytest.approx(5.0)
    with pytest.raises(TypeError):
        faults.AdditiveFault(3.0)  # type: ignore[arg-type]


def test_loss_of_effectiveness_bias_stuck() -> None:
    x = (0.0, 0.0)
    loe = faults.LossOfEffectiveness(faults.Abrupt(2.0), rho=0.25)
    assert loe.apply(1.0, x, 4.0) == 4.0 and loe.apply(2.0, x, 4.0) == 3.0
    with pytest.raises(ConfigError, match="rho"):
        faults.LossOfEffectiveness(faults.Abrupt(2.0), rho=1.5)
    bias = faults.Bias(faults.Incipient(0.0, 2.0), b=-1.0)
    assert bias.apply(0.5, x, 4.0) == pytest.approx(4.0 - (1.0 - math.exp(-1.0)))
    stuck = faults.Stuck(3.0, value=0.7)
    assert stuck.apply(2.999, x, 4.0) == 4.0 and stuck.apply(3.0, x, 4.0) == 0.7
    assert stuck.onset == 3.0 and bias.onset == 0.0 and loe.onset == 2.0


def test_composite_fault_applies_in_order() -> None:
    loe = faults.LossOfEffectiveness(faults.Abrupt(0.0), rho=0.5)
    bias = faults.Bias(faults.Abrupt(1.0), b=2.0)
    x = (0.0, 0.0)
    assert faults.CompositeFault(loe, bias).apply(1.0, x, 4.0) == 4.0  # 4*0.5 + 2
    assert faults.CompositeFault(bias, loe).apply(1.0, x, 4.0) == 3.0  # (4+2)*0.5
    assert faults.CompositeFault(bias, loe).onset == 0.0
    assert faults.CompositeFault().apply(1.0, x, 4.0) == 4.0
    assert faults.CompositeFault().onset is None
    with pytest.raises(TypeError):
        faults.CompositeFault(lambda t: 0.0)  # type: ignore[arg-type]


def test_with_fault_wraps_any_plant() -> None:
    def integrator(t: float, x: list[float], u: float) -> list[float]:
        return [u]

    faulty = faults.with_fault(integrator, faults.Bias(faults.Abrupt(1.0), 3.0))
    assert faulty.rhs(0.0, [0.0], 1.0) == [1.0]
    assert faulty(2.0, [0.0], 1.0) == [4.0]
    assert faulty.fault.onset == 1.0
    with pytest.raises(AttributeError):
        _ = faulty.measure  # a plain function has no measure -> identity in simulate

    em = faults.with_fault(plants.Electromechanical(), faults.Stuck(0.0, 1.0))
    assert em.measure((0.0, 0.0, 1.0))[2] == pytest.approx(1.0 / em.plant.Dm)
    assert em.state_bounds == (1.2, 5.0, 20.0)
    assert em.rhs(0.0, (0.0, 0.0, 0.0), 100.0) == plants.Electromechanical().rhs(
        0.0, (0.0, 0.0, 0.0), 1.0
    )
    with pytest.raises(TypeError):
        faults.with_fault(integrator, object())  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        faults.with_fault(5, faults.Stuck(0.0, 1.0))


def test_fault_equivalence_plant_argument_vs_wrapper() -> None:
    fault = faults.AdditiveFault(faults.Incipient(0.5, 8.0))
    direct = plants.ExampleA(fault)
    wrapped = faults.with_fault(plants.ExampleA(), fault)
    for t in (0.0, 0.5, 0.75, 3.0):
        assert direct.rhs(t, (0.2, -0.3), 1.5) == wrapped.rhs(t, (0.2, -0.3), 1.5)


def test_saturation_is_a_fault_model_with_per_run_parameters() -> None:
    from fxtc import claims

    assert claims.Saturation is faults.Saturation
    sat = faults.Saturation([1.0, 2.0, math.inf], T0=[0.0, 1.0, 0.0])
    assert isinstance(sat, faults.Fault)
    U = np.array([5.0, -5.0, 7.0])
    np.testing.assert_array_equal(sat.apply_many(0.5, np.zeros((3, 2)), U), [1.0, -5.0, 7.0])
    np.testing.assert_array_equal(sat.apply_many(1.0, np.zeros((3, 2)), U), [1.0, -2.0, 7.0])
    for t in (0.5, 1.0):
        rows = [sat.select(i).apply(t, (0.0, 0.0), u) for i, u in enumerate(U.tolist())]
        np.testing.assert_array_equal(sat.apply_many(t, np.zeros((3, 2)), U), rows)
    np.testing.assert_array_equal(sat.onset, [0.0, 1.0, 0.0])  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="per-run"):
        sat.apply(0.0, (0.0, 0.0), 1.0)
    with pytest.raises(ConfigError, match=r"^limit = nan: must be finite"):
        faults.Saturation(math.nan)
    with pytest.raises(ConfigError, match=r"^T0\[1\] = inf: must be finite"):
        faults.Saturation(1.0, T0=[0.0, math.inf])
    with pytest.raises(ConfigError, match=r"^limit = '1': must be a real number"):
        faults.Saturation("1")  # type: ignore[arg-type]


def test_saturated_runs_of_simulate_many_equal_simulate() -> None:
    from fxtc import Sine, presets, simulate, simulate_many

    limits = np.array([3.0, 8.0, math.inf])
    plant = plants.ExampleA(
        faults.CompositeFault(faults.AdditiveFault(faults.Abrupt(0.1)), faults.Saturation(limits))
    )
    cfg = presets.example_a_config()
    x0 = np.tile([0.2, -0.3], (3, 1))
    many = simulate_many(plant, cfg, x0, 0.3, 1e-3, Sine(0.5, 1.0), record_every=1)
    for i in range(3):
        one = simulate(
            plant.select(i), presets.example_a(), x0[i], 0.3, 1e-3, Sine(0.5, 1.0), progress=False
        )
        np.testing.assert_array_equal(many.x[i][: len(one)], one.x)  # type: ignore[index]
        assert isinstance(many.metrics.loc[i, "violation"], str) == (one.violation is not None)
    assert np.nanmax(np.abs(many.u[1])) > 8.0  # the command is not clipped, the applied input is
    assert isinstance(many.metrics.loc[0, "violation"], str)  # a tight limit loses the barrier
