"""Memory held by the compiled controller stays flat over 100,000 calls.

``tracemalloc`` sees Python's allocators (every object the binding could leak: floats,
arrays, exceptions); the resident set size also covers Rust's allocator. The figures are
printed (run with ``-s``) and bounded.
"""

from __future__ import annotations

import gc
import os
import tracemalloc
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import fxtc
import numpy as np
import pytest
from controller_cases import example_a, vector_inputs

CALLS = 100_000


@contextmanager
def traced() -> Iterator[dict[str, int]]:
    out: dict[str, int] = {}
    gc.collect()
    tracemalloc.start()
    try:
        gc.collect()
        start = tracemalloc.get_traced_memory()[0]
        tracemalloc.reset_peak()
        yield out
        gc.collect()
        end, peak = tracemalloc.get_traced_memory()
        out["retained"] = end - start
        out["peak"] = peak - start
    finally:
        tracemalloc.stop()


def rss_bytes() -> int | None:
    statm = Path("/proc/self/statm")
    if not statm.exists():
        return None
    return int(statm.read_text().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _runner(form: str) -> Callable[[int], None]:
    c = fxtc.Controller.from_config(example_a())
    conv: dict[str, Callable[[np.ndarray], Any]] = {
        "ndarray": lambda x: x,
        "list": lambda x: x.tolist(),
        "tuple": lambda x: tuple(x.tolist()),
    }
    inputs = [(conv[form](x), *rest) for x, *rest in vector_inputs("example_a_paper")]
    period = len(inputs)

    def run(calls: int) -> None:
        step, reset = c.step, c.reset
        for k in range(calls):
            i = k % period
            if i == 0:
                reset()
            x, xd, xd_dot, xd_ddot, dt = inputs[i]
            step(x, xd, xd_dot, xd_ddot, dt)

    return run


@pytest.mark.parametrize("form", ["ndarray", "list", "tuple"])
def test_step_memory_is_flat(form: str) -> None:
    run = _runner(form)
    run(5_000)  # warm-up: caches, lazily imported classes
    rss0 = rss_bytes()
    with traced() as mem:
        run(CALLS)
    rss1 = rss_bytes()
    print(f"\n{form}: {CALLS} step() calls retain {mem['retained']} B (peak {mem['peak']} B)")
    assert mem["retained"] < 1024
    assert mem["peak"] < 16 * 1024
    if rss0 is not None and rss1 is not None:
        print(f"{form}: resident set grew by {rss1 - rss0} B")
        assert rss1 - rss0 < 1024 * 1024


def test_error_path_memory_is_flat() -> None:
    c = fxtc.Controller.from_config(example_a())

    def run(calls: int) -> None:
        for _ in range(calls):
            try:
                c.step([0.7, 0.0], 0.0, 0.0, 0.0, 1e-3)
            except fxtc.BarrierViolation:
                pass

    run(2_000)
    with traced() as mem:
        run(20_000)
    print(f"\n20000 failing step() calls retain {mem['retained']} B")
    assert mem["retained"] < 4096


def test_properties_and_batches_release_their_arrays() -> None:
    c = fxtc.Controller.from_config(example_a())
    inputs = vector_inputs("example_a_paper")
    x = np.array([i[0] for i in inputs])
    xd = np.array([i[1] for i in inputs])
    xd_dot = np.array([i[2] for i in inputs])
    c.step(*inputs[0])

    def run(calls: int) -> None:
        for _ in range(calls):
            c.z, c.varrho, c.theta_hat, c.filter_state, c.get_state(), c.terms
        for _ in range(calls // 100):
            c.reset()
            c.step_batch(x, xd, xd_dot, 0.0, 1e-3)

    run(1_000)
    with traced() as mem:
        run(10_000)
    print(f"\nproperty reads and batches retain {mem['retained']} B")
    assert mem["retained"] < 4096
