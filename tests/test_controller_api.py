"""Behaviour of the compiled ``fxtc.Controller`` API (``docs/law.md`` §15.3), one feature per
test."""

from __future__ import annotations

import collections
import math
import tomllib
import warnings
from pathlib import Path
from typing import Any

import fxtc
import fxtc._fxtc as ext
import numpy as np
import pytest
from controller_cases import (
    TERM_NAMES,
    electromechanical,
    example_a,
    generated_config,
    generated_inputs,
    input_dim,
    snapshot,
    trajectory,
    vector_inputs,
)
from fxtc.errors import BarrierViolation, ConfigError, FxtcWarning, InputError
from fxtc.reference import ReferenceController

X0 = (0.2, -0.3)
FIRST_U_PAPER = -23.29451550453554  # Example A, paper mode, x(0) = [0.2, -0.3], t = 0


def ctrl(mode: str = "paper") -> Any:
    return fxtc.Controller.from_config(example_a(mode))


# --- module ------------------------------------------------------------------------------


def test_module_is_the_compiled_extension() -> None:
    assert fxtc.Controller is ext.Controller
    assert Path(ext.__file__).suffix in (".so", ".pyd")
    assert ext.Controller.__module__ == "fxtc._fxtc"


def test_module_attributes() -> None:
    assert ext.MAX_ORDER == 8
    assert ext.MAX_NODES == 64
    # The version has one source, the workspace Cargo.toml; pyproject declares it dynamic.
    root = Path(__file__).parents[1]
    cargo = tomllib.loads((root / "Cargo.toml").read_text(encoding="utf-8"))
    pyproject = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))
    assert "version" in pyproject["project"]["dynamic"]
    assert "version" not in pyproject["project"]
    assert ext.__version__ == cargo["workspace"]["package"]["version"] == fxtc.__version__
    assert ext._noop([0.0], 0.0, 0.0, 0.0, 1e-3) == 0.0


# --- construction ------------------------------------------------------------------------


def test_from_config_and_constructor_agree() -> None:
    a = fxtc.Controller.from_config(example_a())
    b = fxtc.Controller(example_a())
    assert isinstance(a, fxtc.Controller) and isinstance(b, fxtc.Controller)
    assert a.step(X0, 0.0, 0.5, 0.0, 1e-3) == b.step(X0, 0.0, 0.5, 0.0, 1e-3)


def test_first_step_matches_the_documented_value() -> None:
    u = ctrl().step(X0, 0.0, 0.5, 0.0, 1e-3)
    assert abs(u - FIRST_U_PAPER) < 1e-9


def test_controller_is_final() -> None:
    with pytest.raises(TypeError):
        type("Sub", (fxtc.Controller,), {})


def test_mode_defaults_to_paper() -> None:
    cfg = example_a()
    del cfg["mode"]
    c = fxtc.Controller.from_config(cfg)
    assert c.mode == "paper"
    assert c.to_config()["mode"] == "paper"


def test_config_accepts_tuples_and_arrays() -> None:
    cfg = example_a()
    ref = fxtc.Controller.from_config(cfg)
    cfg["kb"] = tuple(cfg["kb"])
    cfg["c1"] = np.array(cfg["c1"])
    cfg["order"] = np.int64(2)
    cfg["rbf"] = [
        {"centers": np.array(net["centers"]), "width": np.float64(net["width"])}
        for net in cfg["rbf"]
    ]
    c = fxtc.Controller.from_config(cfg)
    assert c.to_config() == ref.to_config()
    out = c.to_config()
    assert isinstance(out["kb"], list) and isinstance(out["rbf"][0]["centers"][0], list)


def test_config_is_copied() -> None:
    cfg = example_a()
    c = fxtc.Controller.from_config(cfg)
    cfg["kb"][0] = 123.0
    cfg["rbf"][0]["width"] = 9.0
    assert c.to_config()["kb"][0] == 0.6
    assert c.to_config()["rbf"][0]["width"] == 2.0


@pytest.mark.parametrize("cfg_fn", [example_a, electromechanical], ids=["example_a", "em"])
def test_to_config_round_trip(cfg_fn: Any) -> None:
    cfg = cfg_fn()
    c = fxtc.Controller.from_config(cfg)
    out = c.to_config()
    assert out == cfg
    assert list(out) == list(cfg)  # the canonical order, as the vector files write it
    assert fxtc.Controller.from_config(out).to_config() == out
    assert type(out["order"]) is int
    assert all(type(v) is float for v in out["kb"])


def test_alpha_below_remark_4_warns() -> None:
    cfg = example_a()
    cfg["alpha"] = 0.5
    with pytest.warns(FxtcWarning, match=r"alpha = 0\.5"):
        c = fxtc.Controller.from_config(cfg)
    assert issubclass(FxtcWarning, UserWarning)
    assert c.to_config()["alpha"] == 0.5
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fxtc.Controller.from_config(example_a())  # alpha = 0.6: no warning


@pytest.mark.parametrize("order", range(1, 9))
def test_every_order_builds_steps_and_matches_the_reference(order: int) -> None:
    cfg = generated_config(order)
    c = fxtc.Controller.from_config(cfg)
    r = ReferenceController.from_config(cfg)
    assert c.order == order and c.nodes == (5,) * order
    assert c.z.shape == (order,) and c.filter_state.shape == (order - 1,)
    assert c.get_state().shape == (2 * order,)
    assert c.to_config() == cfg
    for x, xd, xd_dot, xd_ddot, dt in generated_inputs(order, 150):
        u = c.step(x, xd, xd_dot, xd_ddot, dt)
        ur = r.step(x, xd, xd_dot, xd_ddot, dt)
        assert math.isclose(u, ur, rel_tol=1e-10, abs_tol=1e-12)
    np.testing.assert_allclose(c.z, r.z, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(c.varrho, r.varrho, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(c.theta_hat, r.theta_hat, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(c.filter_state, r.filter_state, rtol=1e-10, atol=1e-12)


def test_node_capacity() -> None:
    cfg = generated_config(2, nodes=ext.MAX_NODES)
    assert fxtc.Controller.from_config(cfg).nodes == (64, 64)
    cfg = generated_config(2)
    cfg["rbf"][1]["centers"] = [[0.0] * input_dim(1)] * (ext.MAX_NODES + 1)
    with pytest.raises(ConfigError, match=r"rbf\[1\]\.centers = 65: .*capacity 64") as e:
        fxtc.Controller.from_config(cfg)
    assert (e.value.field, e.value.index, e.value.value) == ("rbf[1].centers", 1, 65)


@pytest.mark.parametrize("order", [0, -1, 9, 100])
def test_order_capacity(order: int) -> None:
    with pytest.raises(ConfigError, match=rf"^order = {order}: ") as e:
        fxtc.Controller.from_config(dict(generated_config(2), order=order))
    assert e.value.field == "order"


# --- properties --------------------------------------------------------------------------


def test_properties_before_any_step() -> None:
    cfg = generated_config(3)
    c = fxtc.Controller.from_config(cfg)
    assert c.order == 3 and c.mode == "paper" and not c.initialized
    for arr, expected in [
        (c.z, np.zeros(3)),
        (c.varrho, np.zeros(3)),
        (c.theta_hat, np.array(cfg["theta0"])),
        (c.filter_state, np.zeros(2)),
    ]:
        assert arr.dtype == np.float64
        np.testing.assert_array_equal(arr, expected)
    t = c.terms
    assert list(t) == [*TERM_NAMES, "u"] and t["u"] == 0.0
    assert all(np.array_equal(t[k], np.zeros(3)) for k in TERM_NAMES)
    np.testing.assert_array_equal(c.get_state(), [0.0, 0.0, 0.1, 0.2, 0.0, 0.0])


def test_properties_after_a_step() -> None:
    c = ctrl()
    dt = 1e-3
    u = c.step(X0, 0.0, 0.5, 0.0, dt)
    assert c.initialized
    assert c.z[0] == 0.2  # z_1 = x_1 - xd exactly
    assert c.varrho[-1] == u
    t = c.terms
    assert t["u"] == u
    np.testing.assert_array_equal(t["z"], c.z)
    np.testing.assert_array_equal(t["varrho"], c.varrho)
    # The estimate used by the step is theta0; the state holds the Euler update.
    np.testing.assert_array_equal(t["theta_hat"], [0.0, 0.0])
    np.testing.assert_array_equal(c.theta_hat, t["theta_hat"] + dt * t["theta_hat_dot"])
    # varrho is the sum of its terms, in the order the core adds them.
    parts = (
        t["fixed_time_alpha"]
        + t["fixed_time_beta"]
        + t["coupling"]
        + t["nn"]
        + t["robust"]
        + t["compensation"]
    )
    np.testing.assert_array_equal(parts, t["varrho"])
    np.testing.assert_allclose(t["d"], np.array([0.6, 1.0]) ** 2 - t["z"] ** 2, rtol=1e-14)
    np.testing.assert_allclose(t["xi"], t["z"] / t["d"], rtol=1e-14)
    np.testing.assert_array_equal(t["barrier_margin"], np.array([0.6, 1.0]) - np.abs(t["z"]))
    # First call: s_2(0) = varrho_1(0), so w_2 = 0 and s_2_dot = 0.
    assert t["s"][1] == t["varrho"][0] and t["w"][1] == 0.0 and t["s_dot"][1] == 0.0
    assert t["ydot"][0] == 0.5
    np.testing.assert_array_equal(t["compensation"], [0.0, 0.0])  # paper mode
    assert 0.0 < t["p"][0] <= 11.0
    # The filter moves toward varrho_1 exactly: s_2 <- varrho_1 + (s_2 - varrho_1) e^(-dt/tau).
    assert c.filter_state[0] == t["varrho"][0]


def test_returned_arrays_are_copies() -> None:
    c = ctrl()
    c.step(X0, 0.0, 0.5, 0.0, 1e-3)
    before = snapshot(c)
    for arr in (c.z, c.varrho, c.theta_hat, c.filter_state, c.get_state()):
        arr[:] = 99.0
    c.terms["z"][:] = 99.0
    assert snapshot(c) == before


def test_modes_differ_by_the_compensation_term() -> None:
    p, q = ctrl("paper"), ctrl("compensated")
    assert (p.mode, q.mode) == ("paper", "compensated")
    up = p.step(X0, 0.0, 0.5, 0.0, 1e-3)
    uq = q.step(X0, 0.0, 0.5, 0.0, 1e-3)
    assert up != uq
    tq = q.terms
    # Step 1 of 2: ydot_1 - xi_1/2; step 2 (last): ydot_2 = s_2_dot = 0 at the first call.
    assert tq["compensation"][0] == tq["ydot"][0] - 0.5 * tq["xi"][0]
    assert tq["compensation"][1] == 0.0
    assert tq["varrho"][0] == p.terms["varrho"][0] + tq["compensation"][0]


def test_reset_restores_the_initial_state() -> None:
    c = ctrl()
    initial = snapshot(c)
    first = trajectory(c, vector_inputs("example_a_paper")[:50])
    assert snapshot(c) != initial
    c.reset()
    assert snapshot(c) == initial
    assert trajectory(c, vector_inputs("example_a_paper")[:50]) == first


def test_repr() -> None:
    c = ctrl("compensated")
    assert repr(c) == "Controller(order=2, mode='compensated', nodes=(11, 11), initialized=False)"
    c.step(X0, 0.0, 0.5, 0.0, 1e-3)
    assert repr(c).endswith("initialized=True)")
    one = fxtc.Controller.from_config(generated_config(1))
    assert "nodes=(5,)" in repr(one)


# --- step arguments ----------------------------------------------------------------------


class _Seq(collections.abc.Sequence):  # type: ignore[type-arg]
    """A sequence that is neither a list nor a tuple."""

    def __init__(self, data: list[float]) -> None:
        self._data = data

    def __getitem__(self, i: Any) -> Any:
        return self._data[i]

    def __len__(self) -> int:
        return len(self._data)


X_FORMS = {
    "ndarray": lambda x: np.array(x, dtype=np.float64),
    "list": list,
    "tuple": tuple,
    "strided": lambda x: np.repeat(np.array(x, dtype=np.float64), 3)[::3],
    "reversed-view": lambda x: np.array(x[::-1], dtype=np.float64)[::-1],
    "big-endian": lambda x: np.array(x, dtype=">f8"),
    "sequence": lambda x: _Seq(list(x)),
    "userlist": lambda x: collections.UserList(x),
    "numpy-scalars": lambda x: [np.float64(v) for v in x],
    "column-of-2d": lambda x: np.array([x, x], dtype=np.float64).T[:, 0],
}


@pytest.mark.parametrize("form", X_FORMS)
def test_x_forms_give_identical_results(form: str) -> None:
    inputs = vector_inputs("example_a_paper")[:30]
    expected = trajectory(ctrl(), inputs)
    converted = [(X_FORMS[form](list(x)), *rest) for x, *rest in inputs]
    assert not isinstance(converted[0][0], np.ndarray) or converted[0][0].shape == (2,)
    assert trajectory(ctrl(), converted) == expected


def _unaligned(values: list[float]) -> np.ndarray:
    raw = np.zeros(8 * len(values) + 1, dtype=np.uint8)
    arr = raw[1:].view(np.float64)
    arr[:] = values
    assert not arr.flags.aligned
    return arr


def test_unaligned_arrays_are_read_through_a_copy() -> None:
    inputs = vector_inputs("example_a_paper")[:30]
    expected = trajectory(ctrl(), inputs)
    assert trajectory(ctrl(), [(_unaligned(list(x)), *r) for x, *r in inputs]) == expected
    c = ctrl()
    c.set_state(_unaligned([1.0, 0.5, 0.25, -0.5]))
    np.testing.assert_array_equal(c.get_state(), [1.0, 0.5, 0.25, -0.5])
    xs = np.array([i[0] for i in inputs])
    raw = np.zeros(xs.nbytes + 1, dtype=np.uint8)
    batch_x = raw[1:].view(np.float64).reshape(xs.shape)
    batch_x[:] = xs
    out = ctrl().step_batch(batch_x, [i[1] for i in inputs], [i[2] for i in inputs], 0.0, 1e-3)
    ref = ctrl()
    np.testing.assert_array_equal(out["u"], [ref.step(*i) for i in inputs])


def test_x_float32_and_int_arrays_are_converted_exactly() -> None:
    x32 = np.array([0.2, -0.3], dtype=np.float32)
    a, b = ctrl(), ctrl()
    assert a.step(x32, 0.0, 0.5, 0.0, 1e-3) == b.step(x32.astype(np.float64), 0.0, 0.5, 0.0, 1e-3)
    for dtype in (np.int64, np.int32, np.uint8):
        xi = np.array([0, 0], dtype=dtype)
        a, b = ctrl(), ctrl()
        assert a.step(xi, 0.0, 0.5, 0.0, 1e-3) == b.step([0.0, 0.0], 0.0, 0.5, 0.0, 1e-3)
    a, b = ctrl(), ctrl()
    assert a.step([0, 0], 0, 1, 0, 1) == b.step([0.0, 0.0], 0.0, 1.0, 0.0, 1.0)


@pytest.mark.parametrize(
    "scalar",
    [np.float64(0.5), np.float32(0.5), np.int64(1), np.uint8(1), 1, 0.5],
    ids=["f64", "f32", "np-int", "np-uint", "int", "float"],
)
def test_scalar_argument_forms(scalar: Any) -> None:
    a, b = ctrl(), ctrl()
    assert a.step(X0, 0.0, scalar, 0.0, 1e-3) == b.step(X0, 0.0, float(scalar), 0.0, 1e-3)


def test_keyword_arguments() -> None:
    a, b = ctrl(), ctrl()
    u = a.step(x=X0, xd=0.0, xd_dot=0.5, xd_ddot=0.0, dt=1e-3)
    assert u == b.step(X0, 0.0, 0.5, 0.0, 1e-3)
    with pytest.raises(TypeError):
        a.step(X0, 0.0, 0.5, 0.0, 1e-3, 1.0)  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        a.step(X0, 0.0, 0.5, 0.0, dtt=1e-3)  # type: ignore[call-arg]


# --- state vector ------------------------------------------------------------------------


def test_get_state_layout_and_set_state_round_trip() -> None:
    c = ctrl()
    c.step(X0, 0.0, 0.5, 0.0, 1e-3)
    state = c.get_state()
    np.testing.assert_array_equal(state, [1.0, *c.theta_hat, *c.filter_state])
    rest = vector_inputs("example_a_paper")[1:40]
    expected = trajectory(c, rest)
    other = ctrl()
    other.set_state(list(state))
    assert other.initialized
    np.testing.assert_array_equal(other.z, [0.0, 0.0])  # set_state forgets the last output
    assert trajectory(other, rest) == expected


@pytest.mark.parametrize(
    ("state", "match"),
    [
        ([1.0, 0.0, 0.0], r"state: expected shape \(4,\), got \(3,\)"),
        ([1.0, 0.0, 0.0, 0.0, 0.0], r"got \(5,\)"),
        ([1.0, math.nan, 0.0, 0.0], r"state\[1\] = nan"),
        ([1.0, 0.0, 0.0, math.inf], r"state\[3\] = inf"),
        ([0.5, 0.0, 0.0, 0.0], r"state\[0\] = 0\.5"),
        (np.zeros((2, 2)), r"got \(2, 2\)"),
    ],
)
def test_set_state_is_validated(state: Any, match: str) -> None:
    c = ctrl()
    c.step(X0, 0.0, 0.5, 0.0, 1e-3)
    before = snapshot(c)
    with pytest.raises(InputError, match=match) as e:
        c.set_state(state)
    assert e.value.argument == "state"
    assert snapshot(c) == before


def test_set_state_type_error() -> None:
    with pytest.raises(TypeError, match="state"):
        ctrl().set_state("1000")


# --- batch -------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["example_a_paper", "electromechanical_paper"])
def test_step_batch_equals_a_step_loop(name: str) -> None:
    inputs = vector_inputs(name)
    cfg = example_a() if name.startswith("example") else electromechanical()
    serial = fxtc.Controller.from_config(cfg)
    rows = []
    for x, xd, xd_dot, xd_ddot, dt in inputs:
        u = serial.step(x, xd, xd_dot, xd_ddot, dt)
        rows.append((u, serial.z, serial.varrho, serial.theta_hat, serial.filter_state))
    batch = fxtc.Controller.from_config(cfg)
    out = batch.step_batch(
        np.array([i[0] for i in inputs]),
        np.array([i[1] for i in inputs]),
        [i[2] for i in inputs],
        np.array([i[3] for i in inputs]),
        inputs[0][4],  # dt scalar (constant in the vector files)
    )
    n = serial.order
    k = len(inputs)
    assert out["u"].shape == (k,) and out["z"].shape == (k, n) and out["s"].shape == (k, n - 1)
    np.testing.assert_array_equal(out["u"], [r[0] for r in rows])
    for key, j in (("z", 1), ("varrho", 2), ("theta_hat", 3), ("s", 4)):
        np.testing.assert_array_equal(out[key], np.array([r[j] for r in rows]))
    assert snapshot(batch) == snapshot(serial)


def test_step_batch_error_keeps_the_state_of_the_previous_row() -> None:
    inputs = vector_inputs("example_a_paper")[:20]
    x = np.array([i[0] for i in inputs])
    x[12, 0] = 5.0  # |z_1| >= kb_1 at row 12
    ref = ctrl()
    trajectory(ref, inputs[:12])
    c = ctrl()
    xd = np.array([i[1] for i in inputs])
    xd_dot = np.array([i[2] for i in inputs])
    with pytest.raises(BarrierViolation) as e:
        c.step_batch(x, xd, xd_dot, 0.0, np.full(20, 1e-3))
    assert e.value.row == 12 and e.value.index == 1
    assert e.value.partial["u"].shape == (12,)
    np.testing.assert_array_equal(e.value.partial["theta_hat"][-1], ref.theta_hat)
    assert snapshot(c) == snapshot(ref)


def test_step_batch_nan_dt_row() -> None:
    c = ctrl()
    dt = np.full(3, 1e-3)
    dt[1] = math.nan
    with pytest.raises(InputError, match="dt") as e:
        c.step_batch(np.array([X0] * 3), np.zeros(3), np.full(3, 0.5), np.zeros(3), dt)
    assert e.value.row == 1 and e.value.argument == "dt"
    assert c.initialized  # row 0 was applied


@pytest.mark.parametrize(
    ("args", "exc", "match"),
    [
        ((np.zeros((3, 3)), 0.0, 0.0, 0.0, 1e-3), InputError, r"x: expected shape \(K, 2\)"),
        ((np.zeros(2), 0.0, 0.0, 0.0, 1e-3), InputError, r"got \(2,\)"),
        ((np.zeros((3, 2)), np.zeros(2), 0.0, 0.0, 1e-3), InputError, r"xd: expected shape"),
        ((np.zeros((3, 2)), 0.0, 0.0, 0.0, np.zeros((3, 1))), InputError, r"dt: expected shape"),
        (("abc", 0.0, 0.0, 0.0, 1e-3), TypeError, "x"),
        ((np.zeros((3, 2)), "abc", 0.0, 0.0, 1e-3), TypeError, "xd"),
    ],
)
def test_step_batch_shapes(args: tuple[Any, ...], exc: type[Exception], match: str) -> None:
    c = ctrl()
    before = snapshot(c)
    with pytest.raises(exc, match=match):
        c.step_batch(*args)
    assert snapshot(c) == before


def test_step_batch_empty() -> None:
    out = ctrl().step_batch(np.zeros((0, 2)), np.zeros(0), np.zeros(0), np.zeros(0), 1e-3)
    assert out["u"].shape == (0,) and out["z"].shape == (0, 2) and out["s"].shape == (0, 1)


# --- fixed-time bound --------------------------------------------------------------------


def test_fixed_time_bound_example_a() -> None:
    b = ctrl().fixed_time_bound([30.0])
    # lambda_1 = lambda_2 = r = 0.01, p = 0.8, K = 5: T_max = 1000 + 5 / 0.005 = 2000 s.
    assert abs(b["t_max"] - 2000.0) < 1e-6
    assert b["lambda1"] == b["lambda2"] == 0.01
    assert b["k"] == 5 and abs(b["p"] - 0.8) < 1e-15
    assert b["mu"].shape == (1,) and b["mu"][0] > 0
    assert b["theta"] == 0.5 and b["vbar"] == 1.0
    assert b["varsigma"] == 30.0**2 * 0.01  # recipe: max_j Nbar_j^2 tau_j
    assert b["t_max_paper"] > 0
    other = ctrl().fixed_time_bound([30.0], theta=0.25, varsigma=50.0, vbar=2.0)
    assert other["varsigma"] == 50.0 and other["t_max"] > b["t_max"]


def test_fixed_time_bound_errors() -> None:
    c = ctrl()
    with pytest.raises(InputError, match="theta") as e:
        c.fixed_time_bound([30.0], theta=1.5)
    assert e.value.argument == "theta"
    with pytest.raises(InputError, match=r"nbar: expected shape \(1,\), got \(2,\)"):
        c.fixed_time_bound([30.0, 1.0])
    cfg = example_a()
    cfg["r"] = [0.01, 0.0]
    with pytest.raises(ConfigError, match="r_2 = 0") as ce:
        fxtc.Controller.from_config(cfg).fixed_time_bound([30.0])
    assert (ce.value.field, ce.value.index) == ("r", 1)
    with pytest.raises(ConfigError, match="mu_2") as ce:
        c.fixed_time_bound([1e3], varsigma=1.0)
    assert (ce.value.field, ce.value.index, ce.value.value) == ("tau", 0, 0.01)


def test_fixed_time_bound_order_one() -> None:
    c = fxtc.Controller.from_config(generated_config(1))
    b = c.fixed_time_bound([])
    assert b["k"] == 2 and b["mu"].shape == (0,) and math.isfinite(b["t_max"])


def test_fixed_time_bound_residual_set_example_a() -> None:
    # docs/law.md section 7: at eps = Theta = 0, Delta = sum a_i^2/2 + varsigma/2 + the
    # conversion term (2n-1) lambda_1 (1-p) p^(p/(1-p)) = 1 + 4.5 + 0.0024576 and V_inf = 74.2;
    # with eps = 0.1 and Theta = 1: Delta = 5.60, V_inf = 74.8; (72) is vacuous.
    c = ctrl()
    floor = c.fixed_time_bound([30.0])
    assert floor["delta"] == pytest.approx(1.0 + 4.5 + 3 * 0.01 * 0.2 * 0.8**4, rel=1e-12)
    assert floor["v_inf"] == pytest.approx(74.18, abs=0.01)
    assert floor["z1_bound"] == pytest.approx(0.6, rel=1e-12)  # kb_1: says nothing
    b = c.fixed_time_bound([30.0], eps=0.1, theta_ideal=1.0)
    assert b["delta"] == pytest.approx(5.60, abs=0.005)
    assert b["v_inf"] == pytest.approx(74.83, abs=0.01)
    assert b["eps"].tolist() == [0.1, 0.1] and b["theta_ideal"].tolist() == [1.0, 1.0]
    per_stage = c.fixed_time_bound([30.0], eps=[0.1, 0.1], theta_ideal=np.array([1.0, 1.0]))
    assert per_stage["delta"] == b["delta"]
    assert b["t_max"] == floor["t_max"]  # eps and Theta do not enter T_max


def test_fixed_time_bound_matches_the_python_residual() -> None:
    from fxtc.claims import fixed_time_residual

    for mode in ("paper", "compensated"):
        c = ctrl(mode)
        for nbar, eps, th in ((5.0, 0.0, 0.0), (30.0, 0.1, 1.0), (300.0, [0.2, 0.05], [2.0, 0.5])):
            rust = c.fixed_time_bound([nbar], eps=eps, theta_ideal=th)
            py = fixed_time_residual(c, [nbar], eps=eps, theta_ideal=th)
            for key in ("t_max", "delta", "v_inf", "z1_bound"):
                assert rust[key] == pytest.approx(py[key], rel=1e-12), (mode, nbar, key)


def test_fixed_time_bound_a_small_residual_is_informative() -> None:
    # With no filter (n = 1) and a strong leakage the residual set is small: (72) < kb_1.
    cfg = generated_config(1)
    cfg["r"] = [5.0]
    b = fxtc.Controller.from_config(cfg).fixed_time_bound([])
    assert 0.0 < b["z1_bound"] < cfg["kb"][0]
    v = b["v_inf"]
    assert b["z1_bound"] == pytest.approx(cfg["kb"][0] * math.sqrt(1 - math.exp(-2 * v)))


@pytest.mark.parametrize("name", ["theta", "varsigma", "vbar"])
@pytest.mark.parametrize("value", [True, "0.5", np.array(0.5), 1j])
def test_fixed_time_bound_constants_follow_the_real_number_rules(name: str, value: Any) -> None:
    from decimal import Decimal

    c = ctrl()
    for bad in (value, Decimal("0.5")):
        with pytest.raises(TypeError, match=f"{name}: expected a real number"):
            c.fixed_time_bound([30.0], **{name: bad})
    # What the rules accept: floats, ints, NumPy real scalars.
    ok = {"theta": 0.25, "varsigma": 9, "vbar": np.float32(2.0)}[name]
    assert math.isfinite(c.fixed_time_bound([30.0], **{name: ok})["t_max"])


def test_fixed_time_bound_eps_and_theta_ideal_errors() -> None:
    c = ctrl()
    with pytest.raises(InputError, match=r"eps: expected shape \(2,\), got \(1,\)"):
        c.fixed_time_bound([30.0], eps=[0.1])
    with pytest.raises(InputError, match=r"theta_ideal\[1\] = nan: must be finite and >= 0"):
        c.fixed_time_bound([30.0], theta_ideal=[1.0, math.nan])
    with pytest.raises(InputError, match=r"eps\[0\] = -1.0") as e:
        c.fixed_time_bound([30.0], eps=-1.0)
    assert e.value.argument == "eps"
    with pytest.raises(TypeError, match="eps"):
        c.fixed_time_bound([30.0], eps="0.1")
    with pytest.raises(InputError, match="eps"):
        c.fixed_time_bound([30.0], eps=np.broadcast_to(1.0, (2**40,)))


# --- a dt too large for the leakage --------------------------------------------------------


def test_a_dt_that_would_make_an_estimate_negative_is_refused() -> None:
    c = ctrl()
    for _ in range(20):
        c.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
    before = c.get_state()
    assert before[1] > 0.0
    # r = [0.01, 0.01]: 2 r dt <= 1 needs dt <= 50.
    for dt in (50.000001, 1e3, 1e300):
        with pytest.raises(InputError, match=r"dt = .*: too large for the leakage r_1") as e:
            c.step([0.2, -0.3], 0.0, 0.5, 0.0, dt)
        assert e.value.argument == "dt"
        assert len(str(e.value)) < 200
        np.testing.assert_array_equal(c.get_state(), before)
    # Whatever step is accepted leaves a state that set_state accepts.
    probe = c.__copy__()
    try:
        probe.step([0.2, -0.3], 0.0, 0.5, 0.0, 50.0)
    except (ArithmeticError, ValueError):
        pass
    else:
        state = probe.get_state()
        assert (state[1:3] >= 0.0).all()
        fxtc.Controller.from_config(example_a()).set_state(state)
