"""Shared data for the tests of the compiled controller (configurations, vectors, helpers)."""

from __future__ import annotations

import copy
import json
from functools import cache
from pathlib import Path
from typing import Any

import fxtc._fxtc as ext
import numpy as np

VECTOR_DIR = Path(__file__).parent / "data" / "vectors"
VECTOR_NAMES = (
    "example_a_paper",
    "example_a_compensated",
    "electromechanical_paper",
    "example_a_compensated_implicit",
)

#: The stage terms of a step, in the order of the binding's output.
TERM_NAMES: tuple[str, ...] = ext.TERM_NAMES


@cache
def _vector(name: str) -> dict[str, Any]:
    return json.loads((VECTOR_DIR / f"{name}.json").read_text(encoding="utf-8"))


def vector(name: str) -> dict[str, Any]:
    """A conformance vector file (a fresh deep copy, safe to modify)."""
    return copy.deepcopy(_vector(name))


def example_a(mode: str = "paper") -> dict[str, Any]:
    """The Example A configuration (n = 2, 11 nodes per network), from the vector files."""
    cfg = vector("example_a_paper")["config"]
    cfg["mode"] = mode
    return cfg


def electromechanical() -> dict[str, Any]:
    """The electromechanical configuration (n = 3), from its vector file."""
    return vector("electromechanical_paper")["config"]


def input_dim(i: int) -> int:
    """NN input dimension of stage ``i`` (0-based): 3 for the first stage, ``i + 3`` after."""
    return 3 if i == 0 else i + 3


def generated_config(order: int, nodes: int = 5, mode: str = "paper") -> dict[str, Any]:
    """A valid configuration of any order with mild gains and wide barriers."""
    n = order
    return {
        "order": n,
        "mode": mode,
        "alpha": 0.7,
        "beta": 1.5,
        "b": 1.0,
        "kb": [10.0 * 4.0**i for i in range(n)],
        "c1": [1.0] * n,
        "c2": [0.5] * n,
        "c3": [0.1] * n,
        "a": [1.0] * n,
        "gamma": [2.0] * n,
        "r": [0.01] * n,
        "tau": [0.05] * (n - 1),
        "theta0": [0.1 * i for i in range(n)],
        "rbf": [
            {
                "centers": [
                    [-2.0 + 4.0 * j / max(nodes - 1, 1)] * input_dim(i) for j in range(nodes)
                ],
                "width": 1.5,
            }
            for i in range(n)
        ],
    }


def generated_inputs(order: int, steps: int, seed: int = 0) -> list[tuple[Any, ...]]:
    """A smooth input sequence ``(x, xd, xd_dot, xd_ddot, dt)`` for a generated config."""
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0.0, 1.0, size=order)
    out = []
    for k in range(steps):
        t = k * 1e-3
        x = 0.05 * np.sin(t + phase)
        out.append((x, 0.05 * np.sin(t), 0.05 * np.cos(t), -0.05 * np.sin(t), 1e-3))
    return out


def vector_inputs(name: str) -> list[tuple[Any, ...]]:
    """The inputs of a vector file as ``(x ndarray, xd, xd_dot, xd_ddot, dt)`` tuples."""
    return [
        (np.array(s["x"], dtype=np.float64), s["xd"], s["xd_dot"], s["xd_ddot"], s["dt"])
        for s in vector(name)["steps"]
    ]


def snapshot(ctrl: Any) -> dict[str, Any]:
    """Everything observable about a controller, for before/after comparisons."""
    terms = ctrl.terms
    return {
        "state": ctrl.get_state().tobytes(),
        "z": ctrl.z.tobytes(),
        "varrho": ctrl.varrho.tobytes(),
        "theta_hat": ctrl.theta_hat.tobytes(),
        "filter_state": ctrl.filter_state.tobytes(),
        "initialized": ctrl.initialized,
        "terms": {k: np.asarray(v).tobytes() for k, v in terms.items()},
    }


def trajectory(ctrl: Any, inputs: list[tuple[Any, ...]]) -> list[bytes]:
    """Run ``inputs`` and return, per step, the exact bytes of u, z, varrho, theta_hat, s."""
    out = []
    for x, xd, xd_dot, xd_ddot, dt in inputs:
        u = ctrl.step(x, xd, xd_dot, xd_ddot, dt)
        out.append(
            np.float64(u).tobytes()
            + ctrl.z.tobytes()
            + ctrl.varrho.tobytes()
            + ctrl.theta_hat.tobytes()
            + ctrl.filter_state.tobytes()
        )
    return out
