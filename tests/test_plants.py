"""Plant models: constants, right-hand sides, coordinate changes."""

from __future__ import annotations

import math

import pytest
from fxtc import faults, plants
from fxtc.errors import ConfigError


def _sig(value: float, digits: int = 4) -> float:
    return float(f"{value:.{digits}g}")


def test_dawson_carroll_schneider_constants() -> None:
    p = plants.Electromechanical()
    assert _sig(p.Dm) == 0.06420
    assert _sig(p.Bm) == 0.01806
    assert _sig(p.Nm) == 2.282
    assert p.Nm == pytest.approx(2.2816, abs=5e-5)
    assert _sig(1.0 / p.Dm) == 15.58
    assert 1.0 / p.L == pytest.approx(40.0)
    assert p.current_bound_ctrl == pytest.approx(311.527, rel=1e-6)


def test_constants_follow_the_physical_parameters() -> None:
    base = plants.Electromechanical()
    heavier = plants.Electromechanical(M0=2 * 0.434)
    kt = 0.9
    assert heavier.Dm - base.Dm == pytest.approx(
        0.434 * 0.305**2 / kt + 2 * 0.434 * 0.023**2 / (5 * kt)
    )
    assert heavier.Nm - base.Nm == pytest.approx(0.434 * 0.305 * 9.8 / kt)
    assert plants.Electromechanical(B0=1.8).Bm == pytest.approx(2.0)
    with pytest.raises(AttributeError):
        base.J = 1.0  # type: ignore[misc]
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ConfigError, match="Kt"):
            plants.Electromechanical(Kt=bad)
    with pytest.raises(TypeError):
        plants.Electromechanical(Jm=1.0)  # type: ignore[call-arg]


def test_electromechanical_rhs_by_hand() -> None:
    p = plants.Electromechanical()
    t, x, v = 0.3, (0.4, -0.7, 1.5), 2.0
    dm, bm, nm = p.Dm, p.Bm, p.Nm
    expected = (
        -0.7 + 0.5 * math.sin(0.16) + 0.01 * math.cos(0.1 * 0.4 * 0.3),
        (1.5 - bm * -0.7 - nm * math.sin(0.4)) / dm + 0.02 * math.cos(-0.7 * 0.3),
        (2.0 - 0.9 * -0.7 - 5.0 * 1.5) / 25e-3 + 0.03 * math.sin(1.5 * 0.3),
    )
    assert p.rhs(t, x, v) == pytest.approx(expected, rel=1e-14)
    assert p(t, x, v) == p.rhs(t, x, v)
    quiet = plants.Electromechanical(disturbances=False)
    assert quiet.rhs(t, x, v)[0] == pytest.approx(-0.7, rel=1e-15)


def test_electromechanical_coordinates() -> None:
    p = plants.Electromechanical()
    assert p.measure((0.1, 0.2, 1.2)) == pytest.approx((0.1, 0.2, 1.2 / p.Dm))
    assert p.actuate(1000.0) == pytest.approx(25e-3 * p.Dm * 1000.0)
    # In controller coordinates the last equation has unit input gain: xt3_dot = u + ...
    x = (0.1, 0.2, 1.2)
    d_u = 10.0
    f0 = p.rhs(0.0, x, p.actuate(0.0))[2] / p.Dm
    f1 = p.rhs(0.0, x, p.actuate(d_u))[2] / p.Dm
    assert f1 - f0 == pytest.approx(d_u, rel=1e-12)
    assert p.state_bounds == (1.2, 5.0, 20.0)
    assert p.state_units == ("rad", "rad/s", "A") and p.input_unit == "V"


def test_voltage_fault_enters_the_current_equation() -> None:
    fault = faults.AdditiveFault(faults.Abrupt(1.0))
    p = plants.Electromechanical(fault, disturbances=False)
    healthy = plants.Electromechanical(disturbances=False)
    x, v = (0.3, 0.5, 1.0), 4.0
    assert p.rhs(0.5, x, v) == healthy.rhs(0.5, x, v)
    chi = 5.0 * (0.3 * 0.5 + 0.3 * math.sin(4.0)) + 5.0
    diff = p.rhs(1.5, x, v)[2] - healthy.rhs(1.5, x, v)[2]
    assert diff == pytest.approx(chi / 25e-3, rel=1e-12)


def test_example_a_rhs_and_fault() -> None:
    p = plants.ExampleA()
    assert p.rhs(0.0, (0.2, -0.3), 1.0) == pytest.approx(
        (-0.3 + 0.1 * 0.04, 0.1 * 0.2 * -0.3 - 0.2 * 0.2 + 1.0), rel=1e-15
    )
    f = plants.ExampleA(faults.AdditiveFault(faults.Incipient(2.0, 8.0)))
    x, u, t = (0.2, -0.3), 1.0, 2.25
    kappa = 1.0 - math.exp(-8.0 * 0.25)
    chi = 5.0 * (0.2 * -0.3 + 0.3 * math.sin(1.0)) + 5.0
    assert f.rhs(t, x, u)[1] - p.rhs(t, x, u)[1] == pytest.approx(kappa * chi, rel=1e-12)
    assert f.rhs(t, x, u)[0] == p.rhs(t, x, u)[0]
    assert p.measure([0.1, 0.2]) == (0.1, 0.2) and p.actuate(3.0) == 3.0
    assert p.state_bounds == (0.6, 1.0) and p.x0 == (0.2, -0.3)
    with pytest.raises(TypeError):
        plants.ExampleA(fault=object())  # type: ignore[arg-type]


def test_plant_interface_helpers() -> None:
    def f(t: float, x: list[float], u: float) -> list[float]:
        return [u]

    assert plants.plant_rhs(f) is f
    p = plants.ExampleA()
    assert plants.plant_rhs(p) == p.rhs
    assert plants.plant_measure(f) is None and plants.plant_actuate(f) is None
    assert plants.plant_measure(p) == p.measure
    assert isinstance(p, plants.Plant)
    with pytest.raises(TypeError):
        plants.plant_rhs(42)
