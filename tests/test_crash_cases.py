"""Inputs that once aborted the process or raised ``PanicException``: each runs in a child
interpreter, which must catch a clean exception and exit with code 0.

Sizes are checked before anything is allocated, so every case is refused in ``O(1)`` time and
memory (the child has a generous timeout only to keep a regression from hanging the suite).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

PRELUDE = """
import numpy as np
import fxtc
from fxtc import presets
from fxtc._fxtc import Controller, validate_config

def cfg(**changes):
    c = presets.example_a_config()
    c.update(changes)
    return c

def net(centers):
    c = presets.example_a_config()
    c["rbf"][0]["centers"] = centers
    return c

ctrl = presets.example_a()
"""

#: Expected exception class name -> (id, expression that must raise) of each case.
_CASES_BY_EXCEPTION = {
    "ConfigError": {
        "kb-range-2**40": "Controller.from_config(cfg(kb=range(2**40)))",
        "kb-range-2**62": "Controller.from_config(cfg(kb=range(2**62)))",
        "tau-range-2**62": "Controller.from_config(cfg(tau=range(2**62)))",
        "rbf-range": "Controller.from_config(cfg(rbf=range(2**40)))",
        "centers-range": "Controller.from_config(net(range(2**40)))",
        "centers-row-range": "Controller.from_config(net([range(2**40)] * 11))",
        "centers-broadcast-2e7": (
            "Controller.from_config(net(np.broadcast_to(1.0, (20_000_000, 3))))"
        ),
        "centers-broadcast-wide": "Controller.from_config(net(np.broadcast_to(1.0, (11, 2**40))))",
        "validate-kb-range": "validate_config(cfg(kb=range(2**40)))",
        "config-huge-int": "Controller.from_config(cfg(alpha=10**400))",
        "order-huge-int": "Controller.from_config(cfg(order=10**400))",
        "order-negative-huge": "Controller.from_config(cfg(order=-(10**400)))",
    },
    "InputError": {
        "bound-broadcast": "ctrl.fixed_time_bound(np.broadcast_to(1.0, (2**40,)))",
        "bound-range": "ctrl.fixed_time_bound(range(2**62))",
        "restore-last-range": (
            "Controller._restore(ctrl.to_config(), ctrl.get_state(), (1.0, range(2**40)))"
        ),
        "restore-state-range": "Controller._restore(ctrl.to_config(), range(2**40))",
        "set-state-range": "ctrl.set_state(range(2**62))",
        "step-x-range": "ctrl.step(range(2**62), 0.0, 0.0, 0.0, 1e-3)",
        "step-x-broadcast": "ctrl.step(np.broadcast_to(1, (2**40,)), 0.0, 0.0, 0.0, 1e-3)",
        "update-state-range": "ctrl.update(range(2**62), [0.1, 0.0], 0.0, 0.0, 0.0, 1e-3)",
        "batch-x-range-rows": "ctrl.step_batch([range(2**40)], 0.0, 0.0, 0.0, 1e-3)",
        "batch-column-range": "ctrl.step_batch(np.zeros((3, 2)), range(2**62), 0.0, 0.0, 1e-3)",
    },
    "MemoryError": {
        "batch-x-broadcast": (
            "ctrl.step_batch(np.broadcast_to(0.1, (2**40, 2)), 0.0, 0.0, 0.0, 1e-3)"
        ),
    },
    "TypeError": {
        "step-huge-int": "ctrl.step([0.1, 0.0], 10**400, 0.0, 0.0, 1e-3)",
    },
}
CASES = [(i, e, x) for x, cases in _CASES_BY_EXCEPTION.items() for i, e in cases.items()]


def _child(expression: str, expected: str) -> str:
    return PRELUDE + textwrap.dedent(
        f"""
        import sys
        try:
            {expression}
        except BaseException as exc:
            name = type(exc).__name__
            if name != {expected!r}:
                print("wrong exception:", name, exc, file=sys.stderr)
                sys.exit(3)
            if len(str(exc)) > 200:
                print("message too long:", len(str(exc)), file=sys.stderr)
                sys.exit(4)
            print(name, exc)
            sys.exit(0)
        print("no exception", file=sys.stderr)
        sys.exit(2)
        """
    )


@pytest.mark.parametrize(
    ("expression", "expected"), [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_crash_case_is_a_clean_exception(expression: str, expected: str) -> None:
    proc = subprocess.run(
        [sys.executable, "-c", _child(expression, expected)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, f"exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    assert "PanicException" not in proc.stdout + proc.stderr
