"""A stateful property test of the Python API: random sequences of ``step``, ``step_batch``,
pickling, ``set_state``, ``reset`` and ``from_config`` on one controller, checked after every
operation against a shadow: the state vector carried through the pure ``Controller.update`` of
a second controller that is never stepped.

Every success must give the shadow's control and state bit for bit; every failure must raise
what the shadow raises and leave the state untouched; a failing batch must keep the rows before
the failing one.
"""

from __future__ import annotations

import pickle
from typing import Any, ClassVar

import hypothesis.strategies as st
import numpy as np
from fxtc import presets
from fxtc._fxtc import Controller
from fxtc.errors import FxtcError
from hypothesis import HealthCheck, settings
from hypothesis.stateful import RuleBasedStateMachine, invariant, rule

CFG = presets.example_a_config()
ORDER = CFG["order"]

coord = st.one_of(
    st.floats(-0.3, 0.3, allow_nan=False, width=64),
    st.sampled_from([0.0, 0.59, -0.61, 0.95, 1e3, float("nan"), float("inf")]),
)
x_vec = st.lists(coord, min_size=ORDER, max_size=ORDER)
ref_value = st.one_of(
    st.floats(-0.2, 0.2, allow_nan=False, width=64), st.sampled_from([float("nan"), 1e300])
)
# Valid periods up to 50 ms and invalid ones. (A period so large that 2 r_i dt > 1 makes the
# explicit estimate update overshoot below zero, a state that set_state refuses; that is a rule
# of the core's step, outside this machine.)
dt_value = st.sampled_from([1e-4, 1e-3, 1e-2, 0.05, 0.0, -1e-3, float("nan"), float("inf")])


def _outcome(fn: Any, *args: Any) -> tuple[str, Any]:
    try:
        return "ok", fn(*args)
    except FxtcError as e:
        return type(e).__name__, str(e)


class ControllerMachine(RuleBasedStateMachine):
    """The controller under test and its shadow state."""

    #: The configuration of both controllers.
    cfg: ClassVar[dict[str, Any]] = CFG

    def __init__(self) -> None:
        super().__init__()
        self.ctrl = Controller.from_config(self.cfg)
        self.oracle = Controller.from_config(self.cfg)  # only its pure update() is used
        self.initial = self.oracle.get_state()
        self.state = self.initial.copy()
        self.stepped = False

    def _check_state(self) -> None:
        assert self.ctrl.get_state().tobytes() == self.state.tobytes()

    @rule(x=x_vec, xd=ref_value, xd_dot=ref_value, dt=dt_value)
    def step(self, x: list[float], xd: float, xd_dot: float, dt: float) -> None:
        expected = _outcome(self.oracle.update, self.state, x, xd, xd_dot, 0.0, dt)
        got = _outcome(self.ctrl.step, x, xd, xd_dot, 0.0, dt)
        if expected[0] == "ok":
            u, next_state = expected[1]
            assert got == ("ok", u) or (got[0] == "ok" and np.isnan(u) and np.isnan(got[1]))
            self.state = next_state
            self.stepped = True
            assert self.ctrl.varrho[-1] == u
        else:
            assert got == expected
        self._check_state()

    @rule(
        rows=st.lists(st.tuples(x_vec, ref_value, dt_value), min_size=0, max_size=6),
    )
    def step_batch(self, rows: list[tuple[list[float], float, float]]) -> None:
        xs = np.array([r[0] for r in rows], dtype=np.float64).reshape(len(rows), ORDER)
        xd = np.array([r[1] for r in rows], dtype=np.float64)
        dt = np.array([r[2] for r in rows], dtype=np.float64)
        us = []
        failure: tuple[str, Any] | None = None
        state = self.state
        for k in range(len(rows)):
            out = _outcome(self.oracle.update, state, xs[k], xd[k], 0.0, 0.0, dt[k])
            if out[0] != "ok":
                failure = (k, out)
                break
            u, state = out[1]
            us.append(u)
        try:
            result = self.ctrl.step_batch(xs, xd, 0.0, 0.0, dt)
        except FxtcError as e:
            assert failure is not None
            assert (e.row, (type(e).__name__, str(e))) == failure  # type: ignore[attr-defined]
            result = e.partial  # type: ignore[attr-defined]
        else:
            assert failure is None
        assert result["u"].tolist() == us
        self.state = state
        if us:
            self.stepped = True
        self._check_state()

    @rule(protocol=st.integers(0, pickle.HIGHEST_PROTOCOL))
    def pickle_roundtrip(self, protocol: int) -> None:
        before = (self.ctrl.z.tobytes(), self.ctrl.varrho.tobytes(), self.ctrl.terms["u"])
        self.ctrl = pickle.loads(pickle.dumps(self.ctrl, protocol=protocol))
        after = (self.ctrl.z.tobytes(), self.ctrl.varrho.tobytes(), self.ctrl.terms["u"])
        assert after == before
        self._check_state()

    @rule(
        flag=st.sampled_from([0.0, 1.0, 0.5]),
        theta=st.lists(st.floats(-1.0, 10.0, allow_nan=False), min_size=ORDER, max_size=ORDER),
        s=st.lists(st.floats(-5.0, 5.0, allow_nan=False), min_size=ORDER - 1, max_size=ORDER - 1),
    )
    def set_state(self, flag: float, theta: list[float], s: list[float]) -> None:
        vec = np.array([flag, *theta, *s])
        valid = flag in (0.0, 1.0) and all(t >= 0.0 for t in theta)
        got = _outcome(self.ctrl.set_state, vec)
        assert (got[0] == "ok") == valid, got
        if valid:
            self.state = vec
            assert not self.ctrl.z.any()  # the last output is forgotten
        self._check_state()

    @rule()
    def reset(self) -> None:
        self.ctrl.reset()
        self.state = self.initial.copy()
        self._check_state()

    @rule()
    def from_config(self) -> None:
        self.ctrl = Controller.from_config(self.ctrl.to_config())
        self.state = self.initial.copy()
        self._check_state()

    @invariant()
    def state_is_the_shadows(self) -> None:
        self._check_state()
        assert self.ctrl.initialized == bool(self.state[0])


ControllerMachine.TestCase.settings = settings(
    max_examples=100,
    stateful_step_count=30,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
TestControllerMachine = ControllerMachine.TestCase


class ImplicitControllerMachine(ControllerMachine):
    """The same machine with ``discretisation = "implicit"`` (``docs/law.md`` §8.1)."""

    cfg: ClassVar[dict[str, Any]] = {**CFG, "discretisation": "implicit"}


ImplicitControllerMachine.TestCase.settings = ControllerMachine.TestCase.settings
TestImplicitControllerMachine = ImplicitControllerMachine.TestCase
