"""Property tests: arbitrary numbers (NaN, infinities, huge, tiny) never crash the compiled
controller. Every call gives a finite float or an ``FxtcError`` subclass, and a failing call
leaves the controller exactly as it was."""

from __future__ import annotations

import math
import warnings
from typing import Any

import fxtc
import numpy as np
import pytest
from controller_cases import electromechanical, example_a, snapshot, vector_inputs
from fxtc.errors import ConfigError, FxtcError, FxtcWarning
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

SETTINGS = settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])

any_float = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, -1e-300, 1e300, -1e300, 5e-324, 0.6, -0.6, 1.0]),
    st.floats(min_value=-2.0, max_value=2.0),
)

CONFIGS = {
    "a-paper": (example_a("paper"), "example_a_paper"),
    "a-compensated": (example_a("compensated"), "example_a_compensated"),
    "em": (electromechanical(), "electromechanical_paper"),
}


def running(name: str, warm: int) -> Any:
    cfg, vec = CONFIGS[name]
    c = fxtc.Controller.from_config(cfg)
    for args in vector_inputs(vec)[:warm]:
        c.step(*args)
    return c


def assert_step_is_clean(c: Any, args: tuple[Any, ...]) -> bool:
    before = snapshot(c)
    try:
        u = c.step(*args)
    except FxtcError:
        assert snapshot(c) == before
        return False
    assert isinstance(u, float) and math.isfinite(u)
    assert np.isfinite(c.get_state()).all()
    assert np.isfinite(c.z).all() and np.isfinite(c.varrho).all()
    assert all(np.isfinite(v).all() for v in c.terms.values())
    return True


@pytest.mark.parametrize("name", CONFIGS)
@SETTINGS
@given(data=st.data(), warm=st.integers(0, 30))
def test_arbitrary_step_inputs(name: str, data: st.DataObject, warm: int) -> None:
    c = running(name, warm)
    n = c.order
    x = data.draw(st.lists(any_float, min_size=n, max_size=n), label="x")
    xd, xd_dot, xd_ddot, dt = (
        data.draw(any_float, label=k) for k in ("xd", "xd_dot", "xd_ddot", "dt")
    )
    form = data.draw(st.sampled_from(["list", "tuple", "ndarray"]), label="form")
    xx: Any = {"list": x, "tuple": tuple(x), "ndarray": np.array(x)}[form]
    assert_step_is_clean(c, (xx, xd, xd_dot, xd_ddot, dt))


@SETTINGS
@given(
    steps=st.lists(
        st.tuples(
            st.lists(any_float, min_size=0, max_size=4),
            any_float,
            any_float,
            any_float,
            any_float,
        ),
        min_size=1,
        max_size=25,
    )
)
def test_arbitrary_step_sequences(steps: list[tuple[Any, ...]]) -> None:
    c = running("a-compensated", 5)
    for x, *rest in steps:
        if len(x) != 2:
            before = snapshot(c)
            with pytest.raises(fxtc.InputError, match=r"x: expected shape \(2,\)"):
                c.step(x, *rest)
            assert snapshot(c) == before
        else:
            assert_step_is_clean(c, (x, *rest))


@SETTINGS
@given(
    offset=st.floats(min_value=-1.5, max_value=1.5),
    xd_dot=st.floats(min_value=-5.0, max_value=5.0),
    dt=st.floats(min_value=1e-6, max_value=0.05),
)
def test_near_and_across_the_barriers(offset: float, xd_dot: float, dt: float) -> None:
    # z_1 = x_1 - xd sweeps the barrier kb_1 = 0.6; the outcome is finite or an error.
    c = running("a-paper", 10)
    assert_step_is_clean(c, ([offset, 0.0], 0.0, xd_dot, 0.0, dt))


FIELDS = ["alpha", "beta", "b", "kb", "c1", "c2", "c3", "a", "gamma", "r", "tau", "theta0"]


@SETTINGS
@given(field=st.sampled_from([*FIELDS, "width", "centers"]), value=any_float, i=st.integers(0, 1))
def test_arbitrary_config_values(field: str, value: float, i: int) -> None:
    cfg = example_a()
    if field in ("alpha", "beta", "b"):
        cfg[field] = value
    elif field == "tau":
        cfg["tau"][0] = value
    elif field == "width":
        cfg["rbf"][i]["width"] = value
    elif field == "centers":
        cfg["rbf"][i]["centers"][3][1] = value
    else:
        cfg[field][i] = value
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FxtcWarning)
        try:
            c = fxtc.Controller.from_config(cfg)
        except ConfigError as err:
            assert err.field is not None
            assert field in err.field or (field in ("width", "centers") and "rbf" in err.field)
            return
    assert math.isfinite(value)
    assert_step_is_clean(c, ([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3))
