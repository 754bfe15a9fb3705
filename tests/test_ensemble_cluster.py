"""simulate_many on a real dask cluster on loopback: Ctrl-C and a lost scheduler lose nothing.

Issue 23, point 4. A scheduler and a worker run as processes on 127.0.0.1; once the call
has fetched two blocks, the test sends SIGINT to itself or kills the scheduler. Either way
the call returns the finished blocks (their rows equal the local ones) with
``complete = False``, the runs of the other blocks marked ``interrupted``, within seconds.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from fxtc import plants, presets
from fxtc.ensemble import simulate_many
from fxtc.simulation import Sine

distributed = pytest.importorskip("distributed")

pytestmark = pytest.mark.timeout(120)

REF = Sine(0.5, 1.0)
M, BLOCK = 24, 4


class _Slow:
    """Example A, slowed down so that the blocks finish one after the other."""

    def __init__(self) -> None:
        self.inner = plants.ExampleA()

    def rhs_many(self, t: float, X: Any, U: Any) -> Any:
        time.sleep(0.0004)
        return self.inner.rhs_many(t, X, U)


def _x0() -> Any:
    return np.tile([0.2, -0.3], (M, 1)) + np.linspace(0.0, 0.05, M)[:, None]


@pytest.fixture
def scheduler(tmp_path: Path) -> Iterator[tuple[subprocess.Popen[bytes], Any]]:
    """A scheduler and one single-thread worker on 127.0.0.1, and a client connected to it."""
    info = tmp_path / "scheduler.json"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    sched = subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
         "--port", "0", "--no-dashboard", "--scheduler-file", str(info)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
    )  # fmt: skip
    worker = None
    try:
        deadline = time.monotonic() + 30
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(0.3)  # the file is written before it is complete
        worker = subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file",
             str(info), "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
        )  # fmt: skip
        client = distributed.Client(scheduler_file=str(info), timeout=30)
        try:
            client.wait_for_workers(1, timeout=30)
            yield sched, client
        finally:
            client.close(timeout=2)
    finally:
        for proc in (worker, sched):
            if proc is not None:
                proc.kill()
                proc.wait()


def _after_two_blocks(monkeypatch: pytest.MonkeyPatch, action: Any) -> None:
    """Run ``action`` (from another thread) once the call has fetched two blocks."""
    real = distributed.as_completed

    def counted(futures: Any) -> Any:
        for j, fut in enumerate(real(futures)):
            if j == 2:  # the call asks for a third block: it has fetched two
                threading.Thread(target=action, daemon=True).start()
            yield fut

    monkeypatch.setattr(distributed, "as_completed", counted)


def _check_partial(res: Any, elapsed: float) -> None:
    done = res.done
    assert not res.complete and 2 * BLOCK <= done.sum() < M and done.sum() % BLOCK == 0
    assert list(res.metrics["run"]) == list(range(M))
    local = simulate_many(_Slow(), presets.example_a_config(), _x0(), 0.3, 1e-3, REF)
    pd.testing.assert_frame_equal(res.metrics[done], local.metrics[done], check_exact=True)
    lost = res.metrics["violation"][~done]
    assert all(v.startswith("interrupted: block of runs") for v in lost)
    assert not res.ok[~done].any()
    assert elapsed < 30.0


def test_a_lost_scheduler_returns_the_finished_blocks(
    scheduler: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    sched, client = scheduler
    _after_two_blocks(monkeypatch, sched.kill)
    start = time.monotonic()
    res = simulate_many(
        _Slow(), presets.example_a_config(), _x0(), 0.3, 1e-3, REF, client=client,
        block_size=BLOCK,
    )  # fmt: skip
    _check_partial(res, time.monotonic() - start)


def test_ctrl_c_returns_the_finished_blocks(
    scheduler: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    _, client = scheduler
    _after_two_blocks(monkeypatch, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.monotonic()
    res = simulate_many(
        _Slow(), presets.example_a_config(), _x0(), 0.3, 1e-3, REF, client=client,
        block_size=BLOCK,
    )  # fmt: skip
    _check_partial(res, time.monotonic() - start)
    # The cluster is still usable: the cancelled blocks left nothing behind.
    monkeypatch.undo()
    again = simulate_many(
        plants.ExampleA(), presets.example_a_config(), _x0(), 0.05, 1e-3, REF, client=client,
        block_size=BLOCK,
    )  # fmt: skip
    assert again.complete and again.ok.all()
