"""Every conformance vector file through the Python API of the compiled controller.

A value ``a`` matches the expected ``e`` when ``|a - e| <= abs + rel |e|`` (see
``docs/law.md`` §15.3). The other ways of passing ``x`` (list, tuple, strided view, other
dtypes) must give results that are bit-identical to the float64-array run.
"""

from __future__ import annotations

from typing import Any

import fxtc
import numpy as np
import pytest
from controller_cases import VECTOR_NAMES, trajectory, vector


def _check(name: str, got: Any, expected: Any, tol: dict[str, float], where: str) -> None:
    got = np.atleast_1d(np.asarray(got, dtype=np.float64))
    expected = np.atleast_1d(np.asarray(expected, dtype=np.float64))
    assert got.shape == expected.shape, f"{where}: {name} shape {got.shape} != {expected.shape}"
    bound = tol["abs"] + tol["rel"] * np.abs(expected)
    bad = np.abs(got - expected) > bound
    assert not bad.any(), f"{where}: {name} = {got} expected {expected}"


@pytest.mark.parametrize("name", VECTOR_NAMES)
def test_vector_file(name: str) -> None:
    vec = vector(name)
    assert len(vec["steps"]) >= 100
    tol = vec["tolerance"]
    ctrl = fxtc.Controller.from_config(vec["config"])
    assert ctrl.to_config() == vec["config"]
    for k, s in enumerate(vec["steps"]):
        x = np.array(s["x"], dtype=np.float64)
        u = ctrl.step(x, s["xd"], s["xd_dot"], s["xd_ddot"], s["dt"])
        where = f"{name} step {k} (t = {s['t']})"
        _check("u", u, s["u"], tol, where)
        _check("z", ctrl.z, s["z"], tol, where)
        _check("varrho", ctrl.varrho, s["varrho"], tol, where)
        _check("theta_hat", ctrl.theta_hat, s["theta_hat"], tol, where)
        _check("s", ctrl.filter_state, s["s"], tol, where)


@pytest.mark.parametrize("name", VECTOR_NAMES)
def test_vector_file_batch(name: str) -> None:
    vec = vector(name)
    tol = vec["tolerance"]
    steps = vec["steps"]
    col = {k: np.array([s[k] for s in steps], dtype=np.float64) for k in steps[0] if k != "t"}
    out = fxtc.Controller.from_config(vec["config"]).step_batch(
        col["x"], col["xd"], col["xd_dot"], col["xd_ddot"], col["dt"]
    )
    for key, exp_key in (("u", "u"), ("z", "z"), ("varrho", "varrho"), ("theta_hat", "theta_hat")):
        _check(key, out[key], col[exp_key], tol, f"{name} batch")
    expected_s = np.array([s["s"] for s in steps], dtype=np.float64).reshape(len(steps), -1)
    _check("s", out["s"], expected_s, tol, f"{name} batch")


def _x_form(form: str, x: list[float]) -> Any:
    if form == "list":
        return list(x)
    if form == "tuple":
        return tuple(x)
    if form == "strided":
        wide = np.zeros(3 * len(x))
        wide[::3] = x
        view = wide[::3]
        assert not view.flags.c_contiguous
        return view
    if form == "fortran-column":
        return np.asfortranarray(np.array([x, x]).T)[:, 1]
    raise AssertionError(form)


@pytest.mark.parametrize("form", ["list", "tuple", "strided", "fortran-column"])
@pytest.mark.parametrize("name", VECTOR_NAMES)
def test_vector_file_x_forms_are_bit_identical(name: str, form: str) -> None:
    vec = vector(name)
    arrays = [(np.array(s["x"]), s["xd"], s["xd_dot"], s["xd_ddot"], s["dt"]) for s in vec["steps"]]
    others = [(_x_form(form, s["x"]), *a[1:]) for s, a in zip(vec["steps"], arrays, strict=True)]
    expected = trajectory(fxtc.Controller.from_config(vec["config"]), arrays)
    assert trajectory(fxtc.Controller.from_config(vec["config"]), others) == expected


@pytest.mark.parametrize("dtype", [np.float32, np.float16])
@pytest.mark.parametrize("name", VECTOR_NAMES)
def test_vector_file_low_precision_arrays_convert_exactly(name: str, dtype: Any) -> None:
    # float32/float16 values are exactly representable in float64: the converted run must
    # equal a float64 run on the rounded values, bit for bit.
    vec = vector(name)
    low = [np.array(s["x"], dtype=dtype) for s in vec["steps"]][:100]
    rest = [(s["xd"], s["xd_dot"], s["xd_ddot"], s["dt"]) for s in vec["steps"]][:100]
    a = trajectory(
        fxtc.Controller.from_config(vec["config"]),
        [(x, *r) for x, r in zip(low, rest, strict=True)],
    )
    b = trajectory(
        fxtc.Controller.from_config(vec["config"]),
        [(x.astype(np.float64), *r) for x, r in zip(low, rest, strict=True)],
    )
    assert a == b


@pytest.mark.parametrize("dtype", [np.int64, np.int32, np.int8, np.uint16])
def test_integer_arrays_convert_exactly(dtype: Any) -> None:
    # Integer states are exact in float64; use a configuration whose barriers admit them.
    vec = vector("electromechanical_paper")
    cfg = vec["config"]
    ints = [np.array([0, k % 3, 2 * (k % 2)], dtype=dtype) for k in range(50)]
    rest = (0.0, 1.0, 0.0, 1e-4)
    a = trajectory(fxtc.Controller.from_config(cfg), [(x, *rest) for x in ints])
    b = trajectory(fxtc.Controller.from_config(cfg), [(x.astype(np.float64), *rest) for x in ints])
    assert a == b
