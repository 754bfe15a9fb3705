"""Hypothesis: any split of any run set over threads and blocks gives the one-thread table.

Issue 23, point 7. The runs (starts, a per-run gain override, a per-run fault onset, some
runs that fail: a barrier at the start, a user plant's error) are drawn at random, cut into
random blocks, each block run with a random thread count of the controller bank; the
assembled table and trajectories equal those of one call on one thread, bit for bit, on
the compiled loop and on the NumPy loop.
"""

from __future__ import annotations

import itertools
import os
import warnings
from typing import Any

import numpy as np
import pandas as pd
from fxtc import ensemble, faults, plants, presets
from fxtc.ensemble import simulate_many
from fxtc.ensemble_loop import run_block
from fxtc.errors import RunFailureWarning
from fxtc.simulation import Sine, sample_count
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

REF = Sine(0.5, 1.0)
T_END = 0.05
MAX_THREADS = 4 * (os.cpu_count() or 1)


class _Picky:
    """A user plant (NumPy loop) whose callbacks fail for some runs.

    ``rhs_many`` raises for x_1 > 0.25 after t = 0.02, ``actuate_many`` for u > 2.5.
    """

    def __init__(self) -> None:
        self.inner = plants.ExampleA()

    def rhs_many(self, t: float, X: Any, U: Any) -> Any:
        if t > 0.02 and np.any(X[:, 0] > 0.25):
            raise RuntimeError("model left its range")
        return self.inner.rhs_many(t, X, U)

    def actuate_many(self, U: Any) -> Any:
        if np.any(U > 2.5):
            raise RuntimeError("actuator saturated")
        return U


@st.composite
def _case(draw: st.DrawFn) -> dict[str, Any]:
    m = draw(st.integers(1, 24))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    x0 = np.array([0.2, -0.3]) + rng.uniform(-0.15, 0.15, (m, 2))
    for i in draw(st.lists(st.integers(0, m - 1), max_size=3)):
        x0[i] = [0.7, 0.0]  # outside the barrier: stops at sample 0
    cuts = sorted(set(draw(st.lists(st.integers(1, m), max_size=5))) | {m})
    return {
        "x0": x0,
        "c1": np.tile(presets.example_a_config()["c1"], (m, 1)) * rng.uniform(0.8, 1.2, (m, 1)),
        "T0": rng.uniform(0.0, T_END, m),
        "split": [0, *cuts],
        "threads": [draw(st.integers(1, MAX_THREADS)) for _ in cuts],
        "user": draw(st.booleans()),
        "every": draw(st.sampled_from([0, 1, 7])),
    }


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=_case())
def test_any_split_over_threads_and_blocks_gives_the_one_thread_table(case: dict[str, Any]) -> None:
    cfg = presets.example_a_config()
    x0, every = case["x0"], case["every"]
    if case["user"]:
        plant: Any = _Picky()
    else:
        plant = plants.ExampleA(faults.AdditiveFault(faults.Abrupt(case["T0"])))
    overrides = {"c1": case["c1"]}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RunFailureWarning)  # the runs of _Picky fail alike
        _check(plant, cfg, x0, overrides, every, case)


def _check(
    plant: Any, cfg: dict[str, Any], x0: Any, overrides: Any, every: int, case: dict[str, Any]
) -> None:
    one = simulate_many(
        plant, cfg, x0, T_END, 1e-3, REF, overrides=overrides, record_every=every, threads=1
    )
    grid = sample_count(T_END, 1e-3, 1)
    spec, columns, _ = ensemble._prepare(
        plant, cfg, ensemble._read_x0(x0), grid, REF, T0=None, overrides=overrides,
        record_every=every, threads=None,
    )  # fmt: skip
    parts = [
        run_block(spec, lo, hi, threads)
        for (lo, hi), threads in zip(
            itertools.pairwise(case["split"]), case["threads"], strict=True
        )
    ]
    split = ensemble._assemble(spec, parts, columns, True, T_END, None, plant, cfg, 1)
    pd.testing.assert_frame_equal(one.metrics, split.metrics, check_exact=True)
    np.testing.assert_array_equal(one.ok, split.ok)
    for a, b in ((one.x, split.x), (one.u, split.u), (one.z, split.z)):
        if every:
            np.testing.assert_array_equal(a, b)
        else:
            assert a is None and b is None
    # The call itself on the largest thread count gives the same table too.
    many = simulate_many(
        plant, cfg, x0, T_END, 1e-3, REF, overrides=overrides, record_every=every,
        threads=max(case["threads"]),
    )  # fmt: skip
    pd.testing.assert_frame_equal(one.metrics, many.metrics, check_exact=True)
