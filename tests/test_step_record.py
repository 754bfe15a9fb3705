"""``fxtc.StepRecord``: a step recorded in place, without allocation, and the pure
``Controller.update``."""

from __future__ import annotations

import gc
import tracemalloc

import fxtc
import numpy as np
import pytest
from controller_cases import TERM_NAMES, snapshot, vector, vector_inputs
from fxtc import presets
from fxtc._fxtc import StepRecord
from fxtc.errors import BarrierViolation, InputError

TERMS = list(TERM_NAMES)


@pytest.mark.parametrize(
    "name", ["example_a_paper", "example_a_compensated", "electromechanical_paper"]
)
def test_record_equals_the_controller_views(name: str) -> None:
    inputs = vector_inputs(name)[:200]
    a = fxtc.Controller.from_config(vector(name)["config"])
    b = fxtc.Controller.from_config(vector(name)["config"])
    rec = StepRecord(b)
    assert not rec.filled and rec.u == 0.0 and not rec.z.any()
    for args in inputs:
        u = a.step(*args)
        assert b.step(*args, out=rec) == u
        assert rec.filled and rec.u == u
        terms = a.terms
        for key in TERMS:
            attr = "theta_hat_used" if key == "theta_hat" else key
            assert np.array_equal(getattr(rec, attr), terms[key]), key
        assert np.array_equal(rec.theta_hat, a.theta_hat)
        assert np.array_equal(rec.filter_state, a.filter_state)
        assert rec.filter_state.shape == (a.order - 1,)
    assert a.get_state().tobytes() == b.get_state().tobytes()


def test_record_arrays_are_owned_views_filled_in_place() -> None:
    c = presets.example_a()
    rec = StepRecord(c)
    z, theta = rec.z, rec.theta_hat
    assert rec.z is z and rec.theta_hat is theta
    assert np.shares_memory(z, rec.array) and rec.array.shape == (20, 2)
    c.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3, out=rec)
    first = z.copy()
    c.step([0.21, -0.29], 0.0, 0.5, 0.0, 1e-3, out=rec)
    assert z is rec.z and not np.array_equal(z, first)
    assert np.array_equal(z, c.z)
    assert rec.terms["z"] is not None and np.shares_memory(rec.terms["z"], rec.array)
    assert "StepRecord(order=2, filled=True" in repr(rec)


def test_a_failed_step_leaves_record_and_controller_untouched() -> None:
    c = presets.example_a()
    rec = StepRecord(c)
    c.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3, out=rec)
    before_rec = (rec.u, rec.array.copy())
    before = snapshot(c)
    with pytest.raises(BarrierViolation):
        c.step([0.9, 0.0], 0.0, 0.5, 0.0, 1e-3, out=rec)
    with pytest.raises(InputError):
        c.step([0.2, np.nan], 0.0, 0.5, 0.0, 1e-3, out=rec)
    assert rec.u == before_rec[0] and np.array_equal(rec.array, before_rec[1])
    assert snapshot(c) == before


def test_a_record_of_another_order_is_refused() -> None:
    rec = StepRecord(presets.electromechanical())
    c = presets.example_a()
    before = snapshot(c)
    with pytest.raises(InputError, match="order 3") as e:
        c.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3, out=rec)
    assert e.value.argument == "out"
    assert snapshot(c) == before and not rec.filled
    with pytest.raises(TypeError):
        c.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3, out={})  # type: ignore[arg-type]


def test_recording_allocates_nothing() -> None:
    c = presets.example_a()
    rec = StepRecord(c)
    inputs = vector_inputs("example_a_paper")[:500]
    step, reset = c.step, c.reset

    def run(passes: int) -> None:
        for _ in range(passes):
            reset()
            for x, xd, xd_dot, xd_ddot, dt in inputs:
                step(x, xd, xd_dot, xd_ddot, dt, out=rec)

    run(2)  # warm up every cache
    gc.collect()
    tracemalloc.start()
    try:
        before = tracemalloc.take_snapshot()
        start, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        run(200)  # 10^5 recorded steps
        _, peak = tracemalloc.get_traced_memory()
        after = tracemalloc.take_snapshot()
    finally:
        tracemalloc.stop()
    ignore = [tracemalloc.Filter(False, tracemalloc.__file__)]
    before, after = before.filter_traces(ignore), after.filter_traces(ignore)
    grown = sum(s.size_diff for s in after.compare_to(before, "filename") if s.size_diff > 0)
    # Nothing survives 10^5 calls (a per-call allocation would leave at least 10^5 bytes; a
    # few hundred are the timer tuples and loop counters of this test), and nothing is
    # allocated even transiently (a per-call allocation would raise the peak).
    assert grown <= 256, grown
    assert peak - start <= 1024, peak - start
    assert rec.filled


def test_update_is_pure_and_matches_step() -> None:
    inputs = vector_inputs("example_a_paper")[:100]
    c = presets.example_a()
    shadow = presets.example_a()
    state = c.get_state()
    for args in inputs:
        before = snapshot(c)
        u, state = c.update(state, *args)
        assert snapshot(c) == before  # not touched
        assert u == shadow.step(*args)
        assert state.tobytes() == shadow.get_state().tobytes()


def test_update_errors_leave_the_controller_untouched() -> None:
    c = presets.example_a()
    c.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
    before = snapshot(c)
    with pytest.raises(BarrierViolation):
        c.update(c.get_state(), [0.9, 0.0], 0.0, 0.5, 0.0, 1e-3)
    with pytest.raises(InputError, match=r"^state: expected shape \(4,\)"):
        c.update([1.0, 0.0], [0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
    with pytest.raises(InputError, match=r"^x: expected shape \(2,\)"):
        c.update(c.get_state(), [0.2], 0.0, 0.5, 0.0, 1e-3)
    with pytest.raises(TypeError):
        c.update(c.get_state(), [0.2, -0.3], "0", 0.5, 0.0, 1e-3)
    assert snapshot(c) == before


def test_terms_is_a_property() -> None:
    c = presets.example_a()
    assert isinstance(type(c).terms, property) or not callable(c.terms)
    c.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
    assert set(c.terms) == {*TERMS, "u"}
    assert c.terms["u"] == c.varrho[-1]
