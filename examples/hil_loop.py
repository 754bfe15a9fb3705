"""A paced hardware-in-the-loop loop: ``step(..., out=record)`` at a fixed rate.

Run it from the repository root::

    python examples/hil_loop.py                    # 2 s at 1 kHz against Example A
    python examples/hil_loop.py --t-end 0.2 --rate 500
    FXTC_EXAMPLE_T_END=0.2 python examples/hil_loop.py

Each tick waits for its deadline ``t0 + k dt`` by spinning on ``time.perf_counter_ns``,
reads the state (here: the simulated Example A plant; on a rig: the sensors), calls
``ctrl.step(x, xd, xd_dot, xd_ddot, dt, out=rec)``, which fills the preallocated
:class:`fxtc.StepRecord` ``rec`` in place (``rec.u``, ``rec.z``, ``rec.varrho``,
``rec.theta_hat``, ... are NumPy arrays owned by the record: nothing is allocated per
tick), writes ``rec.u`` to the actuator (here: one RK4 step of the plant under zero-order
hold) and logs a few terms into arrays sized before the loop. The warm-up ticks, a
collected and frozen garbage collector, and a loop that never builds Python objects keep
the tail short (see ``docs/benchmarks.md`` for the measured figures and ``benches/paced_loop.py``
for the full benchmark).

The output: the number of ticks, the step-time median, p99 and max, the tick lateness,
and the final tracking error.
"""

from __future__ import annotations

import argparse
import gc
import math
import os
import sys
import time
from collections.abc import Sequence

import fxtc
import numpy as np
from fxtc import plants, presets
from fxtc.rk4 import stepper


def parse(argv: Sequence[str] | None) -> argparse.Namespace:
    """Read the options (the horizon also from ``FXTC_EXAMPLE_T_END``)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = float(os.environ.get("FXTC_EXAMPLE_T_END", "2.0"))
    p.add_argument("--t-end", type=float, default=default, help="loop duration [s] (default 2)")
    p.add_argument("--rate", type=float, default=1000.0, help="loop rate [Hz] (default 1000)")
    p.add_argument("--warmup", type=int, default=200, help="untimed ticks first (default 200)")
    p.add_argument("--mode", choices=("paper", "compensated"), default="compensated")
    return p.parse_args(argv)


def percentile(values: np.ndarray, q: float) -> float:
    """Return the ``q``-th percentile of nanosecond figures, in microseconds."""
    return float(np.percentile(values, q)) / 1e3


def main(argv: Sequence[str] | None = None) -> int:
    """Run the paced loop and print its timing."""
    args = parse(argv)
    dt = 1.0 / args.rate
    ticks = max(1, round(args.t_end / dt))
    plant = plants.ExampleA()
    advance = stepper(plant.rhs, 2, dt, 1)
    ctrl = presets.example_a(mode=args.mode)
    rec = fxtc.StepRecord(ctrl)

    # Warm-up: the first calls are the slow ones (caches, branch predictors). Each call
    # starts from the reset state, so the filters never run away from a frozen x.
    x = [0.2, -0.3]
    for _ in range(args.warmup):
        ctrl.reset()
        ctrl.step(x, 0.0, 0.5, 0.0, dt, out=rec)
    ctrl.reset()

    step_ns = np.zeros(ticks, dtype=np.int64)
    late_ns = np.zeros(ticks, dtype=np.int64)
    z1 = np.zeros(ticks)
    u = np.zeros(ticks)
    period = round(dt * 1e9)
    clock = time.perf_counter_ns
    gc.collect()
    gc.freeze()
    try:
        start = clock() + period
        for k in range(ticks):
            deadline = start + k * period
            now = clock()
            while now < deadline:  # spin: sleep() wakes up too late for 1 kHz
                now = clock()
            t = k * dt
            xd, xd_dot, xd_ddot = 0.5 * math.sin(t), 0.5 * math.cos(t), -0.5 * math.sin(t)
            t0 = clock()
            ctrl.step(x, xd, xd_dot, xd_ddot, dt, out=rec)  # fills rec in place
            t1 = clock()
            step_ns[k] = t1 - t0
            late_ns[k] = now - deadline
            z1[k] = rec.z[0]
            u[k] = rec.u
            x = advance(t, x, rec.u)  # the actuator: u held over [t, t + dt)
    except fxtc.BarrierViolation as err:  # the controller refused the state: stop safely
        print(f"stopped at tick {k}: {err}", file=sys.stderr)
        return 1
    finally:
        gc.unfreeze()

    print(f"{ticks} ticks at {args.rate:g} Hz ({args.mode} mode)")
    print(
        f"step(): median {percentile(step_ns, 50):.2f} us, p99 {percentile(step_ns, 99):.2f} us,"
        f" max {step_ns.max() / 1e3:.2f} us"
    )
    print(
        f"tick lateness: median {percentile(late_ns, 50):.2f} us,"
        f" p99 {percentile(late_ns, 99):.2f} us, max {late_ns.max() / 1e3:.2f} us"
    )
    print(f"final |z1| = {abs(z1[-1]):.3g}, peak |u| = {np.abs(u).max():.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
