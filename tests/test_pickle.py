"""Copies and pickles of the compiled controller keep configuration, state and last output,
and continue the original trajectory bit for bit."""

from __future__ import annotations

import copy
import pickle
import warnings
from typing import Any

import fxtc
import numpy as np
import pytest
from controller_cases import (
    VECTOR_NAMES,
    example_a,
    generated_config,
    generated_inputs,
    snapshot,
    trajectory,
    vector,
    vector_inputs,
)
from fxtc.errors import ConfigError, InputError

SPLIT = 150

CLONERS = {
    "copy": copy.copy,
    "deepcopy": copy.deepcopy,
    **{f"pickle-{p}": (lambda c, p=p: pickle.loads(pickle.dumps(c, protocol=p))) for p in range(6)},
}


@pytest.mark.parametrize("how", CLONERS)
@pytest.mark.parametrize("name", VECTOR_NAMES)
def test_clone_mid_trajectory_continues_bit_identically(name: str, how: str) -> None:
    inputs = vector_inputs(name)
    original = fxtc.Controller.from_config(vector(name)["config"])
    trajectory(original, inputs[:SPLIT])
    clone = CLONERS[how](original)
    assert clone is not original
    assert snapshot(clone) == snapshot(original)  # state, last z/varrho and every term
    assert clone.to_config() == original.to_config()
    assert repr(clone) == repr(original)
    rest = inputs[SPLIT:]
    assert trajectory(clone, rest) == trajectory(original, rest)


@pytest.mark.parametrize("how", CLONERS)
def test_clone_before_any_step(how: str) -> None:
    original = fxtc.Controller.from_config(example_a("compensated"))
    clone = CLONERS[how](original)
    assert not clone.initialized and clone.mode == "compensated"
    assert snapshot(clone) == snapshot(original)
    inputs = vector_inputs("example_a_compensated")[:40]
    assert trajectory(clone, inputs) == trajectory(original, inputs)


@pytest.mark.parametrize("how", ["copy", "deepcopy", "pickle-5"])
def test_clones_are_independent(how: str) -> None:
    original = fxtc.Controller.from_config(example_a())
    inputs = vector_inputs("example_a_paper")
    trajectory(original, inputs[:10])
    before = snapshot(original)
    clone = CLONERS[how](original)
    trajectory(clone, inputs[10:30])
    assert snapshot(original) == before
    clone.reset()
    assert snapshot(original) == before


@pytest.mark.parametrize("order", [1, 4, 8])
def test_pickle_every_size(order: int) -> None:
    inputs = generated_inputs(order, 80)
    original = fxtc.Controller.from_config(generated_config(order))
    trajectory(original, inputs[:40])
    clone = pickle.loads(pickle.dumps(original))
    assert clone.order == order
    assert trajectory(clone, inputs[40:]) == trajectory(original, inputs[40:])


def test_restored_last_output_is_replaced_by_the_next_step_and_cleared_by_reset() -> None:
    inputs = vector_inputs("example_a_paper")
    original = fxtc.Controller.from_config(example_a())
    trajectory(original, inputs[:5])
    clone = pickle.loads(pickle.dumps(original))
    np.testing.assert_array_equal(clone.z, original.z)
    assert np.any(clone.z != 0.0)
    clone.step(*inputs[5])
    original.step(*inputs[5])
    assert snapshot(clone) == snapshot(original)
    clone = pickle.loads(pickle.dumps(original))
    clone.reset()
    np.testing.assert_array_equal(clone.z, [0.0, 0.0])
    assert clone.terms["u"] == 0.0
    clone = pickle.loads(pickle.dumps(original))
    clone.set_state(clone.get_state())
    np.testing.assert_array_equal(clone.varrho, [0.0, 0.0])


def test_unpickling_does_not_repeat_the_alpha_warning() -> None:
    cfg = example_a()
    cfg["alpha"] = 0.55
    with pytest.warns(fxtc.FxtcWarning):
        original = fxtc.Controller.from_config(cfg)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        data = pickle.dumps(original)
        clone = pickle.loads(data)
        copy.deepcopy(original)
    assert clone.to_config()["alpha"] == 0.55


def test_reduce_format() -> None:
    c = fxtc.Controller.from_config(example_a())
    c.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
    fn, args = c.__reduce__()
    assert fn == fxtc.Controller._restore  # type: ignore[attr-defined]
    cfg, state, last = args
    assert cfg == example_a()
    assert state == list(c.get_state())
    u, values = last
    assert u == c.terms["u"] and len(values) == 2 * 18


@pytest.mark.parametrize(
    ("state", "last", "exc"),
    [
        ([1.0, 0.0, 0.0], None, InputError),
        ([2.0, 0.0, 0.0, 0.0], None, InputError),
        ([1.0, 0.0, 0.0, 0.0], (0.0, [0.0] * 5), InputError),
        ([1.0, 0.0, 0.0, 0.0], "junk", InputError),
    ],
)
def test_restore_is_validated(state: Any, last: Any, exc: type[Exception]) -> None:
    with pytest.raises(exc):
        fxtc.Controller._restore(example_a(), state, last)  # type: ignore[attr-defined]


def test_restore_validates_the_configuration() -> None:
    cfg = example_a()
    cfg["kb"][0] = -1.0
    with pytest.raises(ConfigError, match=r"kb\[0\]"):
        fxtc.Controller._restore(cfg, [0.0, 0.0, 0.0, 0.0])  # type: ignore[attr-defined]


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
@pytest.mark.parametrize("where", ["u", "term"])
def test_a_tampered_pickle_cannot_put_a_non_finite_value_into_the_last_output(
    bad: float, where: str
) -> None:
    c = fxtc.Controller.from_config(example_a())
    c.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
    _, (cfg, state, (u, values)) = c.__reduce__()
    if where == "u":
        u = bad
    else:
        values[5] = bad
    with pytest.raises(InputError, match=r"^last: expected"):
        fxtc.Controller._restore(cfg, state, (u, values))  # type: ignore[attr-defined]


@pytest.mark.parametrize("theta", [-1e-300, -0.5, -np.inf])
def test_set_state_refuses_a_negative_estimate(theta: float) -> None:
    c = fxtc.Controller.from_config(example_a())
    c.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
    before = snapshot(c)
    state = c.get_state()
    state[2] = theta
    with pytest.raises(InputError, match=r"^state\[2\] = ") as e:
        c.set_state(state)
    assert e.value.argument == "state"
    assert snapshot(c) == before
    with pytest.raises(InputError):
        fxtc.Controller._restore(example_a(), state)  # type: ignore[attr-defined]
    with pytest.raises(InputError):
        c.update(state, [0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
    state[2] = 0.0  # zero is allowed, as for theta0
    c.set_state(state)


def test_a_pickled_batch_error_keeps_row_and_partial() -> None:
    c = fxtc.Controller.from_config(example_a())
    x = np.array([[0.2, -0.3], [0.2, -0.3], [0.9, 0.0]])
    with pytest.raises(fxtc.BarrierViolation) as e:
        c.step_batch(x, 0.0, 0.5, 0.0, 1e-3)
    err = e.value
    clone = pickle.loads(pickle.dumps(err))
    assert type(clone) is type(err) and str(clone) == str(err)
    assert (clone.stage, clone.index, clone.z, clone.kb) == (err.stage, err.index, err.z, err.kb)
    assert clone.row == err.row == 2
    assert clone.partial.keys() == err.partial.keys()
    assert all(np.array_equal(clone.partial[k], err.partial[k]) for k in err.partial)
    with pytest.raises(InputError) as ie:
        c.step_batch(np.array([[0.2, -0.3], [np.nan, 0.0]]), 0.0, 0.5, 0.0, 1e-3)
    iclone = pickle.loads(pickle.dumps(ie.value))
    assert (iclone.row, iclone.argument) == (1, "x")
    assert iclone.partial["u"].shape == (1,)
