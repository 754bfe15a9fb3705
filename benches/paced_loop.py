"""A paced control loop: ``Controller.step`` called at a fixed rate against the Example A
plant, as a hardware-in-the-loop user would run it.

Each tick waits (spinning on ``time.perf_counter_ns``) for its deadline ``t0 + k dt``, reads
the plant state, calls ``step`` (timed alone), and advances the plant by one RK4 step under
zero-order hold. The same loop is then run with the empty binding call ``fxtc._fxtc._noop`` in
place of ``step``: its figures are the floor of any call from Python into the extension.

Reported, for ``step`` and for the floor: median, p99, p99.9 and max of the call time, and the
tick lateness (how late each tick started against its deadline), plus the cost of the first
call in a fresh process (``--first-call``) and, in the same loop, ``step(..., out=record)``
(``--record``).

Options that change the tail: ``--gc`` (``freeze``: ``gc.freeze()`` after warm-up, the
default; ``disable``: no collection while the loop runs; ``on``: the collector as it is),
``--warmup`` (untimed ticks before timing, default 1000).

Usage::

    python benches/python_latency.py  # the hot-loop figure
    python benches/paced_loop.py [--seconds 10] [--rate 1000] [--gc freeze] [--record]
    python benches/paced_loop.py --first-call
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import fxtc
import fxtc._fxtc as ext
from _table import print_table
from fxtc import plants, presets

FIRST_CALL = """
import time
t0 = time.perf_counter_ns()
import fxtc
from fxtc import presets
t1 = time.perf_counter_ns()
c = presets.example_a()
t2 = time.perf_counter_ns()
c.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
t3 = time.perf_counter_ns()
c.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
t4 = time.perf_counter_ns()
c2 = presets.example_a()
t5 = time.perf_counter_ns()
c2.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
t6 = time.perf_counter_ns()
print(t1 - t0, t2 - t1, t3 - t2, t4 - t3, t6 - t5)
"""


def quantiles(values: list[int]) -> dict[str, float]:
    """Median, p99, p99.9 and max of a list of nanosecond figures."""
    s = sorted(values)
    if not s:
        return {"median": math.nan, "p99": math.nan, "p999": math.nan, "max": math.nan}

    def q(p: float) -> float:
        return float(s[min(len(s) - 1, round(p * (len(s) - 1)))])

    return {"median": statistics.median(s), "p99": q(0.99), "p999": q(0.999), "max": float(s[-1])}


def rk4(plant: Any, t: float, x: list[float], u: float, h: float) -> list[float]:
    """One RK4 step of ``plant.rhs`` under a held input ``u``."""
    f = plant.rhs
    k1 = f(t, x, u)
    k2 = f(t + h / 2, [a + h / 2 * b for a, b in zip(x, k1, strict=True)], u)
    k3 = f(t + h / 2, [a + h / 2 * b for a, b in zip(x, k2, strict=True)], u)
    k4 = f(t + h, [a + h * b for a, b in zip(x, k3, strict=True)], u)
    return [
        a + h / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4, strict=True)
    ]


def paced(
    call: Callable[..., float],
    ticks: int,
    warmup: int,
    dt: float,
    gc_mode: str,
    record: Any = None,
) -> tuple[list[int], list[int]]:
    """Run ``warmup + ticks`` paced ticks; return the call times and lateness [ns] of the
    timed ones."""
    plant = plants.ExampleA()
    period = round(dt * 1e9)
    pc = time.perf_counter_ns
    x = [0.2, -0.3]
    calls: list[int] = []
    late: list[int] = []
    if gc_mode == "disable":
        gc.disable()
    try:
        start = pc() + period
        for k in range(warmup + ticks):
            if k == warmup and gc_mode == "freeze":
                gc.collect()
                gc.freeze()
            deadline = start + k * period
            now = pc()
            while now < deadline:
                now = pc()
            t = k * dt
            xd, xd_dot, xd_ddot = 0.5 * math.sin(t), 0.5 * math.cos(t), -0.5 * math.sin(t)
            if record is None:
                t0 = pc()
                u = call(x, xd, xd_dot, xd_ddot, dt)
                t1 = pc()
            else:
                t0 = pc()
                u = call(x, xd, xd_dot, xd_ddot, dt, out=record)
                t1 = pc()
            if k >= warmup:
                calls.append(t1 - t0)
                late.append(now - deadline)
            x = rk4(plant, t, x, u, dt)
    finally:
        gc.enable()
        if gc_mode == "freeze":
            gc.unfreeze()
    return calls, late


def first_call(runs: int) -> dict[str, float]:
    """Medians over ``runs`` fresh interpreters of: import, construction, first step, second
    step, first step of a second controller [ns]."""
    rows = []
    for _ in range(runs):
        out = subprocess.run(
            [sys.executable, "-c", FIRST_CALL], capture_output=True, text=True, check=True
        )
        rows.append([int(v) for v in out.stdout.split()])
    names = ["import", "construct", "first_step", "second_step", "second_controller_first_step"]
    return {n: statistics.median(r[i] for r in rows) for i, n in enumerate(names)}


def main(argv: list[str] | None = None) -> int:
    """Run the paced loops and print a Markdown table (and optionally JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="timed seconds per loop")
    parser.add_argument("--rate", type=float, default=1000.0, help="ticks per second")
    parser.add_argument("--warmup", type=int, default=1000, help="untimed ticks first")
    parser.add_argument("--gc", choices=["freeze", "disable", "on"], default="freeze")
    parser.add_argument("--record", action="store_true", help="also time step(..., out=record)")
    parser.add_argument("--first-call", action="store_true", help="only the first-call figures")
    parser.add_argument("--runs", type=int, default=20, help="fresh processes for --first-call")
    parser.add_argument("--json", type=Path, default=None, help="also write the results here")
    args = parser.parse_args(argv)

    if args.first_call:
        fc = first_call(args.runs)
        print(f"first call, medians of {args.runs} fresh processes [us]:")
        for k, v in fc.items():
            print(f"  {k}: {v / 1000:.1f}")
        return 0

    dt = 1.0 / args.rate
    ticks = round(args.seconds * args.rate)
    ctrl = presets.example_a()
    loops: list[tuple[str, Callable[..., float], Any]] = [
        ("step()", ctrl.step, None),
        ("empty call (_noop)", ext._noop, None),
    ]
    if args.record:
        loops.insert(1, ("step(..., out=StepRecord)", ctrl.step, ext.StepRecord(ctrl)))
    results = []
    for label, call, record in loops:
        ctrl.reset()
        calls, late = paced(call, ticks, args.warmup, dt, args.gc, record)
        results.append({"case": label, "call": quantiles(calls), "lateness": quantiles(late)})

    print(
        f"Paced loop: {args.rate:.0f} Hz for {args.seconds:g} s ({ticks} ticks after "
        f"{args.warmup} warm-up ticks), Example A plant (RK4), gc={args.gc}, "
        f"Python {sys.version.split()[0]}, fxtc {fxtc.__version__}"
    )
    print()
    header = ("call", "median [ns]", "p99", "p99.9", "max", "lateness median [ns]")
    header += ("lateness p99", "lateness max")
    table = []
    for r in results:
        c, lt = r["call"], r["lateness"]
        times = (c["median"], c["p99"], c["p999"], c["max"], lt["median"], lt["p99"], lt["max"])
        table.append([r["case"], *(f"{v:.0f}" for v in times)])
    print_table(header, "lrrrrrrr", table)
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=2), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
