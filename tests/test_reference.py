"""The pure-NumPy reference controller: conformance vectors, hand-computed steps, errors."""

from __future__ import annotations

import copy
import math
from typing import Any

import fxtc
import numpy as np
import pytest
from fxtc import presets
from fxtc.errors import BarrierViolation, ConfigError, InputError, NumericalError
from fxtc.reference import ReferenceController
from hypothesis import given, settings
from hypothesis import strategies as st


def _close(actual: float, expected: float, tol: dict[str, float]) -> bool:
    return abs(actual - expected) <= tol["abs"] + tol["rel"] * abs(expected)


def _snapshot(ctrl: Any) -> tuple[Any, ...]:
    return (
        ctrl.z.tobytes(),
        ctrl.varrho.tobytes(),
        ctrl.theta_hat.tobytes(),
        ctrl.filter_state.tobytes(),
    )


def test_reproduces_every_vector_file(vector: dict[str, Any]) -> None:
    ctrl = ReferenceController.from_config(vector["config"])
    tol = vector["tolerance"]
    assert len(vector["steps"]) > 0
    for k, st_ in enumerate(vector["steps"]):
        u = ctrl.step(st_["x"], st_["xd"], st_["xd_dot"], st_["xd_ddot"], st_["dt"])
        assert isinstance(u, float)
        checks: dict[str, tuple[Any, Any]] = {
            "u": ([u], [st_["u"]]),
            "z": (ctrl.z, st_["z"]),
            "varrho": (ctrl.varrho, st_["varrho"]),
            "theta_hat": (ctrl.theta_hat, st_["theta_hat"]),
            "s": (ctrl.filter_state, st_["s"]),
        }
        for name, (got, want) in checks.items():
            assert len(got) == len(want), (name, k)
            for i, (a, e) in enumerate(zip(got, want, strict=True)):
                assert _close(float(a), e, tol), f"step {k} {name}[{i}]: {a!r} vs {e!r}"


def test_vector_replay_detects_a_wrong_gain(vector: dict[str, Any]) -> None:
    # The replay test must be able to fail: a 1 % change of one gain is visible.
    cfg = copy.deepcopy(vector["config"])
    cfg["c1"][0] *= 1.01
    ctrl = ReferenceController.from_config(cfg)
    st_ = vector["steps"][0]
    u = ctrl.step(st_["x"], st_["xd"], st_["xd_dot"], st_["xd_ddot"], st_["dt"])
    assert not _close(u, st_["u"], vector["tolerance"])


def _order1_config(**over: Any) -> dict[str, Any]:
    cfg: dict[str, Any] = {
        "order": 1,
        "mode": "paper",
        "alpha": 0.6,
        "beta": 2.0,
        "b": 1.0,
        "kb": [1.0],
        "c1": [2.0],
        "c2": [3.0],
        "c3": [0.5],
        "a": [1.0],
        "gamma": [4.0],
        "r": [0.1],
        "tau": [],
        "theta0": [0.5],
        "rbf": [{"centers": [[0.5, 0.0, 0.0]], "width": 1.0}],
    }
    cfg.update(over)
    return cfg


def test_hand_computed_first_order_step() -> None:
    # n = 1, x = 0.5, xd = 0, xd_dot = 0: z = 0.5, D = 0.75, xi = 2/3, and the single RBF centre
    # sits at Z = [0.5, 0, 0], so P = 1.
    ctrl = ReferenceController.from_config(_order1_config())
    u = ctrl.step([0.5], 0.0, 0.0, 0.0, 0.01)
    z, d = 0.5, 0.75
    xi = z / d
    expected = (
        -2.0 * z**0.6 * d**0.2  # c1 sgn|z|^alpha D^((1-alpha)/2)
        - 3.0 * z**3 * d**-1.0  # c2 sgn|z|^(2 beta - 1) D^(1-beta)
        - (1.0 * 0.5 / 2.0) * xi * 1.0  # b Theta_hat/(2 a^2) xi P
        - 1.0 * 0.5 * xi  # b c3 xi
    )
    assert u == pytest.approx(expected, rel=1e-14)
    theta_dot = (4.0 / 2.0) * xi * xi * 1.0 - 2.0 * 0.1 * 0.5
    assert ctrl.theta_hat[0] == pytest.approx(0.5 + 0.01 * theta_dot, rel=1e-14)
    assert ctrl.filter_state.shape == (0,)
    # Compensated mode adds ydot_1 = xd_dot (no xi/2 at the last step).
    comp = ReferenceController.from_config(_order1_config(mode="compensated"))
    u_c = comp.step([0.5], 0.0, 0.7, 0.0, 0.01)
    paper = ReferenceController.from_config(_order1_config())
    u_p = paper.step([0.5], 0.0, 0.7, 0.0, 0.01)
    assert u_c - u_p == pytest.approx(0.7, rel=1e-12)


def test_compensated_mode_adds_known_terms_in_step_1() -> None:
    paper = ReferenceController.from_config(presets.example_a_config("paper"))
    comp = ReferenceController.from_config(presets.example_a_config("compensated"))
    args = ([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
    paper.step(*args)
    comp.step(*args)
    xi1 = 0.2 / (0.6**2 - 0.2**2)
    assert comp.varrho[0] - paper.varrho[0] == pytest.approx(0.5 - xi1 / 2.0, rel=1e-12)


def test_filter_initialisation_and_exact_update() -> None:
    ctrl = ReferenceController.from_config(presets.example_a_config())
    ctrl.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
    # s_2(0) = varrho_1(0) and the exact update keeps it there.
    assert ctrl.filter_state[0] == ctrl.varrho[0]
    s_prev = ctrl.filter_state[0]
    ctrl.step([0.21, -0.25], 0.001, 0.5, 0.0, 1e-3)
    v1 = ctrl.varrho[0]
    expected = v1 + (s_prev - v1) * math.exp(-1e-3 / 0.01)
    assert ctrl.filter_state[0] == pytest.approx(expected, rel=1e-14)
    # z_2 used s_2 before the update.
    assert ctrl.z[1] == pytest.approx(-0.25 - s_prev, rel=1e-14)


def test_initial_state_properties_and_reset() -> None:
    cfg = presets.electromechanical_config()
    cfg["theta0"] = [0.1, 0.2, 0.3]
    ctrl = ReferenceController.from_config(cfg)
    assert ctrl.order == 3 and ctrl.mode == "paper"
    np.testing.assert_array_equal(ctrl.z, np.zeros(3))
    np.testing.assert_array_equal(ctrl.varrho, np.zeros(3))
    np.testing.assert_array_equal(ctrl.theta_hat, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(ctrl.filter_state, np.zeros(2))
    u0 = ctrl.step([0.2, 0.0, 0.0], 0.0, 1.0, 0.0, 1e-4)
    ctrl.step([0.2, 0.01, 1.0], 1e-4, 1.0, 0.0, 1e-4)
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.theta_hat, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(ctrl.filter_state, np.zeros(2))
    assert ctrl.step([0.2, 0.0, 0.0], 0.0, 1.0, 0.0, 1e-4) == u0  # filters re-initialised


def test_properties_are_copies() -> None:
    ctrl = ReferenceController.from_config(presets.example_a_config())
    ctrl.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
    th = ctrl.theta_hat
    th[:] = 99.0
    assert ctrl.theta_hat[0] != 99.0


def test_to_config_round_trip() -> None:
    cfg = presets.example_a_config("compensated")
    ctrl = ReferenceController.from_config(cfg)
    assert ctrl.to_config() == cfg
    again = ReferenceController.from_config(ctrl.to_config())
    args = ([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
    assert again.step(*args) == ctrl.step(*args)
    out = ctrl.to_config()
    out["kb"][0] = 5.0
    assert ctrl.to_config()["kb"][0] == 0.6  # a copy


def test_accepts_tuple_list_and_array() -> None:
    results = set()
    inputs: list[Any] = [
        [0.2, -0.3],
        (0.2, -0.3),
        np.array([0.2, -0.3]),
        np.array([0.2, -0.3], np.float32),
    ]
    for x in inputs:
        ctrl = ReferenceController.from_config(presets.example_a_config())
        results.add(round(ctrl.step(x, 0.0, 0.5, 0.0, 1e-3), 5))
    assert len(results) == 1


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"x": [math.nan, 0.0]}, "x"),
        ({"x": [0.0, math.inf]}, "x"),
        ({"x": [0.0]}, "x"),
        ({"x": [0.0, 0.0, 0.0]}, "x"),
        ({"x": [[0.0, 0.0]]}, "x"),
        ({"x": np.zeros((2, 1))}, "x"),
        ({"xd": math.nan}, "xd"),
        ({"xd_dot": -math.inf}, "xd_dot"),
        ({"xd_ddot": math.nan}, "xd_ddot"),
        ({"dt": 0.0}, "dt"),
        ({"dt": -1e-3}, "dt"),
        ({"dt": math.nan}, "dt"),
        ({"dt": math.inf}, "dt"),
    ],
)
def test_input_errors_leave_state_unchanged(kwargs: dict[str, Any], argument: str) -> None:
    ctrl = ReferenceController.from_config(presets.example_a_config())
    ctrl.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
    before = _snapshot(ctrl)
    args: dict[str, Any] = {"x": [0.2, -0.25], "xd": 0.0, "xd_dot": 0.5, "xd_ddot": 0.0}
    args["dt"] = 1e-3
    args.update(kwargs)
    with pytest.raises(InputError) as info:
        ctrl.step(args["x"], args["xd"], args["xd_dot"], args["xd_ddot"], args["dt"])
    assert info.value.argument == argument
    assert isinstance(info.value, ValueError)
    assert _snapshot(ctrl) == before


@pytest.mark.parametrize(
    "kwargs",
    [{"x": 0.0}, {"x": "ab"}, {"x": ["a", "b"]}, {"xd": "0.1"}, {"dt": None}, {"dt": True}],
)
def test_wrong_types_are_type_errors_like_the_compiled_controller(kwargs: dict[str, Any]) -> None:
    args: dict[str, Any] = {"x": [0.2, -0.25], "xd": 0.0, "xd_dot": 0.5, "xd_ddot": 0.0}
    args["dt"] = 1e-3
    args.update(kwargs)
    for cls in (ReferenceController, fxtc.Controller):
        ctrl = cls.from_config(presets.example_a_config())
        with pytest.raises(TypeError):
            ctrl.step(args["x"], args["xd"], args["xd_dot"], args["xd_ddot"], args["dt"])
        assert ctrl.z.tolist() == [0.0, 0.0]


def test_barrier_violation_on_first_call_leaves_controller_uninitialised() -> None:
    ctrl = ReferenceController.from_config(presets.example_a_config())
    with pytest.raises(BarrierViolation) as info:
        ctrl.step([0.7, 0.0], 0.0, 0.5, 0.0, 1e-3)  # z1 = 0.7 >= 0.6
    assert (info.value.index, info.value.z, info.value.kb) == (1, pytest.approx(0.7), 0.6)
    assert isinstance(info.value, ArithmeticError)
    # Still uninitialised: the next call behaves exactly like a first call.
    fresh = ReferenceController.from_config(presets.example_a_config())
    assert ctrl.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3) == fresh.step(
        [0.2, -0.3], 0.0, 0.5, 0.0, 1e-3
    )
    assert _snapshot(ctrl) == _snapshot(fresh)
    assert ctrl.filter_state[0] == ctrl.varrho[0]


def test_barrier_violation_in_step_2_names_index_and_keeps_state() -> None:
    ctrl = ReferenceController.from_config(presets.example_a_config())
    ctrl.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
    before = _snapshot(ctrl)
    s2 = ctrl.filter_state[0]
    with pytest.raises(BarrierViolation) as info:
        ctrl.step([0.2, s2 + 1.5], 0.001, 0.5, 0.0, 1e-3)
    assert info.value.index == 2
    assert info.value.kb == 1.0
    assert abs(info.value.z) >= 1.0
    assert _snapshot(ctrl) == before


def test_barrier_boundary_is_exact() -> None:
    # Sweep z_1 across kb_1 in a first-order controller: the error appears exactly at |z| >= kb.
    kb = 1.0
    for z in [0.0, 0.5, 0.999999, 1.0 - 1e-12, 1.0, 1.0 + 1e-12, 1.5]:
        for sign in (1.0, -1.0):
            ctrl = ReferenceController.from_config(_order1_config())
            if abs(z) < kb:
                try:
                    u = ctrl.step([sign * z], 0.0, 0.0, 0.0, 1e-3)
                except NumericalError:
                    continue  # allowed right at the barrier, never a NaN
                assert math.isfinite(u)
                if z == 0.0:
                    assert u == 0.0
            else:
                with pytest.raises(BarrierViolation):
                    ctrl.step([sign * z], 0.0, 0.0, 0.0, 1e-3)


def test_odd_symmetry_of_the_law() -> None:
    # With centres symmetric about 0, u(-x) = -u(x) for xd = xd_dot = 0.
    cfg = _order1_config(rbf=[{"centers": [[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]], "width": 1.0}])
    a = ReferenceController.from_config(cfg).step([0.3], 0.0, 0.0, 0.0, 1e-3)
    b = ReferenceController.from_config(cfg).step([-0.3], 0.0, 0.0, 0.0, 1e-3)
    assert a == pytest.approx(-b, rel=1e-15) and a < 0.0


def test_invalid_config_is_rejected() -> None:
    cfg = presets.example_a_config()
    cfg["kb"][1] = -1.0
    with pytest.raises(ConfigError, match=r"kb\[1\]") as info:
        ReferenceController.from_config(cfg)
    assert (info.value.field, info.value.index, info.value.value) == ("kb", 1, -1.0)


def test_unknown_keyword_raises_type_error() -> None:
    ctrl = ReferenceController.from_config(presets.example_a_config())
    with pytest.raises(TypeError):
        ctrl.step([0.2, -0.3], 0.0, 0.5, 0.0, dt=1e-3, bogus=1)  # type: ignore[call-arg]


@settings(max_examples=200, deadline=None)
@given(
    x1=st.floats(-0.59, 0.59),
    x2=st.floats(-5.0, 5.0),
    xd=st.floats(-0.5, 0.5),
    xd_dot=st.floats(-1.0, 1.0),
    dt=st.floats(1e-6, 1e-1),
    mode=st.sampled_from(["paper", "compensated"]),
)
def test_step_is_finite_or_a_documented_error(
    x1: float, x2: float, xd: float, xd_dot: float, dt: float, mode: str
) -> None:
    ctrl = ReferenceController.from_config(presets.example_a_config(mode))
    ctrl.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
    before = _snapshot(ctrl)
    try:
        u = ctrl.step([x1, x2], xd, xd_dot, 0.0, dt)
    except (BarrierViolation, NumericalError):
        assert _snapshot(ctrl) == before
        return
    assert math.isfinite(u)
    assert all(np.isfinite(ctrl.theta_hat)) and all(ctrl.theta_hat >= 0.0)
    assert abs(ctrl.z[0]) < 0.6 and abs(ctrl.z[1]) < 1.0


@pytest.mark.parametrize("dt", [1e308, 60.0, 50.000000001])
def test_a_dt_beyond_the_leakage_bound_is_refused_as_the_core_refuses_it(dt: float) -> None:
    # 2 r_i dt > 1 would drive Theta_hat_i negative: both controllers refuse the step with
    # the same InputError naming dt, and neither changes its state.
    cfg = presets.example_a_config()
    pair = (fxtc.Controller.from_config(cfg), ReferenceController.from_config(cfg))
    errors = []
    for ctrl in pair:
        before = ctrl.get_state().tolist() if hasattr(ctrl, "get_state") else None
        with pytest.raises(InputError) as info:
            ctrl.step([0.2, -0.3], 0.0, 0.5, 0.0, dt)
        assert info.value.argument == "dt"
        if before is not None:
            assert ctrl.get_state().tolist() == before
        errors.append(str(info.value))
    assert errors[0] == errors[1] and "r_" in errors[0]
    assert not pair[1].initialized


def test_the_largest_admissible_dt_steps() -> None:
    cfg = presets.example_a_config()
    limit = 1.0 / (2.0 * max(cfg["r"]))
    ctrl = ReferenceController.from_config(cfg)
    assert math.isfinite(ctrl.step([0.2, -0.3], 0.0, 0.5, 0.0, limit))
