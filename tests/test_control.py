"""python-control interop: the systems of fxtc.control reproduce fxtc.simulate."""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import pytest

ct = pytest.importorskip("control")

import fxtc  # noqa: E402
from fxtc import faults, plants, presets  # noqa: E402
from fxtc.control import (  # noqa: E402
    closed_loop,
    controller_system,
    initial_state,
    plant_system,
)
from fxtc.errors import BarrierViolation, ConfigError  # noqa: E402

TOL = 1e-9


def _inputs(reference: Any, T: np.ndarray) -> np.ndarray:
    return np.array([reference(t) for t in T]).T


def _case(name: str) -> dict[str, Any]:
    """A faulty case per example plant, with the fault inside a short horizon."""
    if name == "example_a":
        return {
            "plant": plants.ExampleA(faults.AdditiveFault(faults.Abrupt(0.3))),
            "controller": presets.example_a("compensated"),
            "x0": [0.2, -0.3],
            "dt": 1e-3,
            "t_end": 0.6,
            "reference": fxtc.Sine(0.5, 1.0),
            "substeps": 1,
        }
    return {
        "plant": plants.Electromechanical(faults.AdditiveFault(faults.Abrupt(0.02))),
        "controller": presets.electromechanical(),
        "x0": list(plants.Electromechanical.x0),
        "dt": 1e-4,
        "t_end": 0.05,
        "reference": fxtc.Sine(1.0, 1.0),
        "substeps": 2,
    }


@pytest.mark.parametrize("name", ["example_a", "electromechanical"])
def test_closed_loop_reproduces_simulate(name: str) -> None:
    case = _case(name)
    ctrl = case["controller"]
    dt, t_end = case["dt"], case["t_end"]
    sys = closed_loop(case["plant"], ctrl, dt, substeps=case["substeps"])
    K = round(t_end / dt) + 1
    T = np.arange(K) * dt
    resp = ct.input_output_response(
        sys, T, _inputs(case["reference"], T), X0=initial_state(case["x0"], ctrl)
    )
    ref = fxtc.simulate(
        case["plant"],
        copy.copy(ctrl),
        case["x0"],
        t_end,
        dt,
        case["reference"],
        substeps=case["substeps"],
        progress=False,
    )
    assert ref.completed
    nx = ref.x.shape[1]
    y = resp.outputs
    assert y.shape == (nx + 1, K)
    np.testing.assert_allclose(y[:nx].T, ref.x, rtol=0, atol=TOL)
    np.testing.assert_allclose(y[nx], ref.u, rtol=0, atol=TOL)
    # The fault acts inside the horizon: the faulty run differs from the healthy one.
    healthy = type(case["plant"])()
    ref0 = fxtc.simulate(
        healthy, copy.copy(ctrl), case["x0"], t_end, dt, case["reference"],
        substeps=case["substeps"], progress=False,
    )  # fmt: skip
    assert np.max(np.abs(ref0.u - ref.u)) > 1e-3
    # The controller state carried by the system is the controller's own.
    final = resp.states[nx:, -1]
    after = copy.copy(ctrl)
    fxtc.simulate(
        case["plant"], after, case["x0"], t_end - dt, dt, case["reference"],
        substeps=case["substeps"], progress=False,
    )  # fmt: skip
    np.testing.assert_allclose(final, after.get_state(), rtol=0, atol=TOL)


def test_the_controller_is_never_stepped() -> None:
    ctrl = presets.example_a()
    before = ctrl.get_state().copy()
    sys = closed_loop(plants.ExampleA(), ctrl, 1e-3)
    T = np.arange(50) * 1e-3
    ct.input_output_response(
        sys, T, _inputs(fxtc.Sine(0.5, 1.0), T), X0=initial_state([0.2, -0.3], ctrl)
    )
    assert not ctrl.initialized
    np.testing.assert_array_equal(ctrl.get_state(), before)


def test_update_and_output_are_pure() -> None:
    ctrl = presets.example_a()
    sys = closed_loop(plants.ExampleA(), ctrl, 1e-3)
    X0 = initial_state([0.2, -0.3], ctrl)
    U0 = np.array(fxtc.Sine(0.5, 1.0)(0.0))
    first = sys._rhs(0.0, X0, U0).copy()
    y_first = sys._out(0.0, X0, U0).copy()
    # Any other evaluation in between (placeholders included) changes nothing.
    sys._rhs(0.0, np.zeros_like(X0), np.zeros(3))
    sys._out(0.0, X0 + 0.01, U0)
    np.testing.assert_array_equal(sys._rhs(0.0, X0, U0), first)
    np.testing.assert_array_equal(sys._out(0.0, X0, U0), y_first)


def test_a_barrier_breach_gives_nan_not_an_exception() -> None:
    ctrl = presets.example_a()
    sys = closed_loop(plants.ExampleA(), ctrl, 1e-3)
    X0 = initial_state([5.0, 0.0], ctrl)  # |z1| = 4.5 > kb1 = 0.6
    y = sys._out(0.0, X0, np.array([0.5, 0.0, 0.0]))
    assert y[:2].tolist() == [5.0, 0.0] and math.isnan(y[2])
    assert np.isnan(sys._rhs(0.0, X0, np.array([0.5, 0.0, 0.0]))).all()
    T = np.arange(20) * 1e-3
    resp = ct.input_output_response(sys, T, _inputs(fxtc.Sine(0.5, 1.0), T), X0=X0)
    assert np.isnan(resp.outputs[2]).all()
    strict = closed_loop(plants.ExampleA(), ctrl, 1e-3, on_error="raise")
    with pytest.raises(BarrierViolation):
        strict._out(0.0, X0, np.array([0.5, 0.0, 0.0]))


def test_nan_rows_start_where_simulate_stops() -> None:
    ctrl = presets.example_a()
    x0 = [0.38, -0.93]  # admissible at t = 0, breaches a barrier a few samples later
    ref = fxtc.Sine(0.5, 1.0)
    res = fxtc.simulate(plants.ExampleA(), copy.copy(ctrl), x0, 2.0, 1e-3, ref, progress=False)
    assert res.violation is not None
    k = res.violation.k
    assert k > 2
    T = np.arange(2001) * 1e-3
    resp = ct.input_output_response(
        closed_loop(plants.ExampleA(), ctrl, 1e-3), T, _inputs(ref, T), X0=initial_state(x0, ctrl)
    )
    u = resp.outputs[2]
    assert np.isfinite(u[:k]).all() and np.isnan(u[k:]).all()
    np.testing.assert_allclose(u[:k], res.u, rtol=0, atol=TOL)


@pytest.mark.parametrize("name", ["example_a", "electromechanical"])
def test_interconnection_of_the_parts(name: str) -> None:
    case = _case(name)
    ctrl, dt = case["controller"], case["dt"]
    psys = plant_system(case["plant"], dt, substeps=case["substeps"])
    csys = controller_system(ctrl, dt)
    nx = psys.nstates
    loop = ct.interconnect(
        [psys, csys],
        inplist=["fxtc_controller.xd", "fxtc_controller.xd_dot", "fxtc_controller.xd_ddot"],
        inputs=["xd", "xd_dot", "xd_ddot"],
        outlist=[*(f"fxtc_plant.x{i + 1}" for i in range(nx)), "fxtc_controller.u"],
        outputs=[*(f"x{i + 1}" for i in range(nx)), "u"],
    )
    K = round(case["t_end"] / dt) + 1
    T = np.arange(K) * dt
    resp = ct.input_output_response(
        loop, T, _inputs(case["reference"], T), X0=initial_state(case["x0"], ctrl)
    )
    ref = fxtc.simulate(
        case["plant"], copy.copy(ctrl), case["x0"], case["t_end"], dt, case["reference"],
        substeps=case["substeps"], progress=False,
    )  # fmt: skip
    np.testing.assert_allclose(resp.outputs[:nx].T, ref.x, rtol=0, atol=TOL)
    np.testing.assert_allclose(resp.outputs[nx], ref.u, rtol=0, atol=TOL)


def test_timebase_rule() -> None:
    ctrl = presets.example_a()
    with pytest.raises(ValueError, match="timebase"):
        ct.interconnect(
            [plant_system(plants.ExampleA()), controller_system(ctrl, 1e-3)],
            inplist=["fxtc_controller.xd", "fxtc_controller.xd_dot", "fxtc_controller.xd_ddot"],
            outlist=["fxtc_plant.x1"],
        )


def test_continuous_plant_system_matches_rhs() -> None:
    plant = plants.Electromechanical()
    psys = plant_system(plant)
    assert ct.isctime(psys) and psys.ninputs == 1 and psys.noutputs == 6
    x = np.array([0.1, 0.2, 0.3])
    np.testing.assert_array_equal(
        psys._rhs(0.5, x, np.array([2.0])), plant.rhs(0.5, x.tolist(), plant.actuate(2.0))
    )
    y = psys._out(0.0, x, np.array([0.0]))
    np.testing.assert_array_equal(y[3:], plant.measure(x.tolist()))


class _NoUpdate:
    """A controller proxy without ``update`` (the scratch-copy path)."""

    def __init__(self, ctrl: Any) -> None:
        self._c = ctrl

    def __getattr__(self, name: str) -> Any:
        if name == "update":
            raise AttributeError(name)
        return getattr(self._c, name)

    def __copy__(self) -> _NoUpdate:
        return _NoUpdate(copy.copy(self._c))


class _WithUpdate(_NoUpdate):
    """A controller proxy with a pure ``update`` of the documented signature."""

    calls = 0

    def update(
        self, state: Any, x: Any, xd: float, xd_dot: float, xd_ddot: float, dt: float
    ) -> Any:
        type(self).calls += 1
        c = copy.copy(self._c)
        c.set_state(state)
        u = c.step(x, xd, xd_dot, xd_ddot, dt)
        return u, c.get_state()


@pytest.mark.parametrize("wrapper", [_NoUpdate, _WithUpdate])
def test_both_paths_of_the_law_agree(wrapper: type[_NoUpdate]) -> None:
    ctrl = presets.example_a()
    sys = closed_loop(plants.ExampleA(), wrapper(ctrl), 1e-3)
    T = np.arange(200) * 1e-3
    ref = fxtc.Sine(0.5, 1.0)
    resp = ct.input_output_response(sys, T, _inputs(ref, T), X0=initial_state([0.2, -0.3], ctrl))
    res = fxtc.simulate(
        plants.ExampleA(), copy.copy(ctrl), [0.2, -0.3], 0.199, 1e-3, ref, progress=False
    )
    np.testing.assert_allclose(resp.outputs[2], res.u, rtol=0, atol=TOL)
    if wrapper is _WithUpdate:
        # One law evaluation per sample (+1 setup call): the output and the update share it.
        assert _WithUpdate.calls <= len(T) + 2


def test_bad_arguments() -> None:
    ctrl = presets.example_a()
    with pytest.raises(ConfigError, match="dt"):
        closed_loop(plants.ExampleA(), ctrl, 0.0)
    with pytest.raises(ConfigError, match="substeps"):
        closed_loop(plants.ExampleA(), ctrl, 1e-3, substeps=0)
    with pytest.raises(ConfigError, match="on_error"):
        closed_loop(plants.ExampleA(), ctrl, 1e-3, on_error="ignore")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="nstates"):
        closed_loop(lambda t, x, u: x, ctrl, 1e-3)
    with pytest.raises(TypeError, match="get_state"):
        closed_loop(plants.ExampleA(), object(), 1e-3)
    assert closed_loop(lambda t, x, u: [x[1], u], ctrl, 1e-3, nstates=2).nstates == 6


def test_fxtc_does_not_import_control() -> None:
    import subprocess
    import sys

    code = "import sys, fxtc; print('fxtc.control' in sys.modules, 'control' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
