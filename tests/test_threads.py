"""Thread behaviour of the compiled controller.

Documented behaviour under test:

* independent controllers in parallel threads give exactly the serial results;
* one controller shared by threads is never corrupted. ``step`` holds the GIL and runs no
  Python code while it holds the controller, so concurrent ``step`` calls are serialised:
  the final state is that of the same number of calls made one after the other;
* ``step_batch`` releases the GIL while it computes; a call on the same controller from
  another thread meanwhile raises ``RuntimeError`` (PyO3's borrow check) and changes nothing.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import fxtc
import numpy as np
import pytest
from controller_cases import VECTOR_NAMES, snapshot, trajectory, vector, vector_inputs

SAFE = ([0.02, 0.1], 0.0, 0.0, 0.0, 1e-3)  # a constant input that stays inside the barriers


@contextmanager
def fast_switching() -> Iterator[None]:
    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        yield
    finally:
        sys.setswitchinterval(old)


def run_threads(targets: list[Callable[[], Any]]) -> list[Any]:
    results: list[Any] = [None] * len(targets)
    errors: list[BaseException] = []
    barrier = threading.Barrier(len(targets))

    def wrap(i: int, fn: Callable[[], Any]) -> None:
        try:
            barrier.wait()
            results[i] = fn()
        except BaseException as exc:  # re-raised below in the main thread
            errors.append(exc)

    threads = [threading.Thread(target=wrap, args=(i, f)) for i, f in enumerate(targets)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
        assert not t.is_alive()
    if errors:
        raise errors[0]
    return results


def _free_threaded() -> bool:
    import sysconfig

    return bool(sysconfig.get_config_var("Py_GIL_DISABLED"))


@pytest.mark.skipif(not _free_threaded(), reason="needs a free-threaded CPython build")
def test_import_keeps_the_gil_disabled() -> None:
    # The extension declares `gil_used = false`: importing it must not re-enable the GIL.
    import fxtc._fxtc  # noqa: F401

    assert not sys._is_gil_enabled()  # type: ignore[attr-defined]


@pytest.mark.parametrize("threads", [2, 4, 8])
def test_independent_controllers_match_serial(threads: int) -> None:
    names = [VECTOR_NAMES[i % len(VECTOR_NAMES)] for i in range(threads)]
    serial = {
        n: trajectory(fxtc.Controller.from_config(vector(n)["config"]), vector_inputs(n))
        for n in set(names)
    }

    def job(name: str) -> list[list[bytes]]:
        c = fxtc.Controller.from_config(vector(name)["config"])
        inputs = vector_inputs(name)
        out = []
        for _ in range(5):
            c.reset()
            out.append(trajectory(c, inputs))
        return out

    with fast_switching():
        results = run_threads([lambda n=n: job(n) for n in names])
    mismatches = sum(
        run != serial[n] for n, runs in zip(names, results, strict=True) for run in runs
    )
    assert mismatches == 0


def test_shared_controller_steps_are_serialised() -> None:
    shared = fxtc.Controller.from_config(vector("example_a_paper")["config"])
    per_thread = 1500

    def hammer() -> tuple[int, list[BaseException]]:
        ok, errs = 0, []
        for _ in range(per_thread):
            try:
                shared.step(*SAFE)
                ok += 1
            except RuntimeError as exc:
                errs.append(exc)
            # Reading properties concurrently must be safe too.
            assert shared.z.shape == (2,)
        return ok, errs

    with fast_switching():
        results = run_threads([hammer] * 4)
    ok = sum(r[0] for r in results)
    errors = [e for r in results for e in r[1]]
    assert all("borrow" in str(e).lower() for e in errors)
    assert ok + len(errors) == 4 * per_thread
    serial = fxtc.Controller.from_config(vector("example_a_paper")["config"])
    for _ in range(ok):
        serial.step(*SAFE)
    assert snapshot(shared) == snapshot(serial)


def test_shared_controller_during_step_batch() -> None:
    cfg = vector("example_a_paper")["config"]
    shared = fxtc.Controller.from_config(cfg)
    rows = 20000
    x = np.tile(np.array(SAFE[0]), (rows, 1))
    done = threading.Event()

    def batches() -> int:
        total = 0
        try:
            for _ in range(3):
                while True:
                    try:
                        shared.step_batch(x, 0.0, 0.0, 0.0, 1e-3)
                        total += rows
                        break
                    except RuntimeError:  # the other thread holds the controller
                        time.sleep(0)
        finally:
            done.set()
        return total

    def steps() -> tuple[int, int]:
        ok = refused = 0
        while not done.is_set():
            try:
                shared.step(*SAFE)
                ok += 1
            except RuntimeError as exc:
                assert "borrow" in str(exc).lower()
                refused += 1
        return ok, refused

    with fast_switching():
        total_rows, (ok, refused) = run_threads([batches, steps])
    print(f"steps applied {ok}, refused while a batch held the controller {refused}")
    serial = fxtc.Controller.from_config(cfg)
    serial.step_batch(np.tile(np.array(SAFE[0]), (total_rows + ok, 1)), 0.0, 0.0, 0.0, 1e-3)
    assert snapshot(shared) == snapshot(serial)


def test_step_batch_releases_the_gil() -> None:
    c = fxtc.Controller.from_config(vector("example_a_paper")["config"])
    rows = 400_000
    x = np.tile(np.array(SAFE[0]), (rows, 1))
    stamps: list[float] = []
    stop = threading.Event()

    def ticker() -> None:
        while not stop.is_set():
            stamps.append(time.perf_counter())

    t = threading.Thread(target=ticker)
    t.start()
    try:
        time.sleep(0.01)
        t0 = time.perf_counter()
        c.step_batch(x, 0.0, 0.0, 0.0, 1e-3)
        t1 = time.perf_counter()
    finally:
        stop.set()
        t.join()
    lo, hi = t0 + 0.25 * (t1 - t0), t1 - 0.25 * (t1 - t0)
    inside = sum(lo < s < hi for s in stamps)
    assert inside > 0, f"no progress of another thread during a {t1 - t0:.3f} s batch"
