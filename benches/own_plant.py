"""Benchmark of a user plant with per-run parameters in simulate_many (a script, not a test).

Example A written as a user class with NumPy ``rhs_many`` and two per-run parameters
(``per_run = ("gain", "a")``: an input gain spread over [0.9, 1.1] and the quadratic
coefficient over [0.09, 0.11]), ``M`` runs without a fault, metrics only, through
:func:`fxtc.simulate_many` on 1, 2 and 8 threads; the three tables must be equal to the
last bit, and a few runs equal to :func:`fxtc.simulate` of their plant; then the same runs
on a dask ``LocalCluster`` of two worker processes on 127.0.0.1 (blocks of 1024 runs), whose
table must be the same again (skipped with ``--no-cluster``). The built-in
:class:`fxtc.plants.ExampleA` (the compiled loop) on the same starts is the reference
wall time. Every figure is measured in this one run of the script.

Usage::

    python benches/own_plant.py                       # 10,000 runs of 5 s
    python benches/own_plant.py --runs 600 --t-end 0.2 --no-cluster   # a quick look
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import warnings
from typing import Any

import fxtc
import numpy as np
import pandas as pd  # type: ignore[import-untyped, unused-ignore]
from fxtc import faults, plants, presets
from fxtc.errors import FxtcWarning
from fxtc.simulation import Sine

DT = 1e-3
REF = Sine(0.5, 1.0)


class Spread:
    """Example A with a per-run input gain and quadratic coefficient."""

    per_run = ("gain", "a")
    state_bounds = (0.6, 1.0)

    def __init__(self, gain: Any, a: Any) -> None:
        self.gain = gain
        self.a = a

    def rhs(self, t: float, x: Any, u: float) -> tuple[float, float]:
        """Return ``dx/dt`` of one run."""
        x1, x2 = x
        return (x2 + self.a * x1 * x1, 0.1 * x1 * x2 - 0.2 * x1 + self.gain * u)

    def rhs_many(self, t: float, X: Any, U: Any) -> Any:
        """Return ``dX/dt`` of every run."""
        x1, x2 = X[:, 0], X[:, 1]
        out = np.empty_like(X)
        out[:, 0] = x2 + self.a * x1 * x1
        out[:, 1] = 0.1 * x1 * x2 - 0.2 * x1 + self.gain * U
        return out


def _timed(plant: Any, x0: Any, t_end: float, threads: int) -> tuple[float, Any]:
    start = time.perf_counter()
    res = fxtc.simulate_many(
        plant, presets.example_a_config(), x0, t_end, DT, REF, threads=threads, progress=False
    )
    return time.perf_counter() - start, res


def _cluster(plant: Any, x0: Any, t_end: float, local: Any) -> None:
    import distributed

    with (
        distributed.LocalCluster(  # type: ignore[no-untyped-call, unused-ignore]
            n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
            dashboard_address=None, silence_logs=50,
        ) as cluster,
        distributed.Client(cluster) as client,  # type: ignore[no-untyped-call, unused-ignore]
    ):  # fmt: skip
        start = time.perf_counter()
        res = fxtc.simulate_many(
            plant, presets.example_a_config(), x0, t_end, DT, REF, client=client,
            block_size=1024, progress=False,
        )  # fmt: skip
        wall = time.perf_counter() - start
    pd.testing.assert_frame_equal(res.metrics, local, check_exact=True)
    print(f"user plant on a LocalCluster (2 processes, blocks of 1024): {wall:.2f} s, "
          "table identical to the last bit")  # fmt: skip


def main() -> None:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10_000)
    parser.add_argument("--t-end", type=float, default=5.0)
    parser.add_argument("--no-cluster", action="store_true", help="skip the dask cluster")
    args = parser.parse_args()
    m, t_end = args.runs, args.t_end
    rng = np.random.default_rng(0)
    x0 = np.array([0.2, -0.3]) + rng.uniform(-0.05, 0.05, (m, 2))
    gain, a = rng.uniform(0.9, 1.1, m), rng.uniform(0.09, 0.11, m)
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"{m} runs of {t_end:g} s at dt = {DT:g}")  # fmt: skip
    tables = {}
    for threads in (1, 2, 8):
        wall, res = _timed(Spread(gain, a), x0, t_end, threads)
        tables[threads] = res.metrics
        print(f"user plant, per-run gain and a, {threads} threads: {wall:.2f} s")
    for threads in (2, 8):
        pd.testing.assert_frame_equal(tables[threads], tables[1], check_exact=True)
    print("tables on 1, 2 and 8 threads: identical to the last bit")
    cfg = presets.example_a_config()
    for i in (0, m // 2, m - 1):
        plant = faults.select(Spread(gain, a), i)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FxtcWarning)
            single = fxtc.simulate(plant, fxtc.Controller.from_config(cfg), x0[i], t_end, DT, REF)
        met, row = single.metrics(), tables[1].iloc[i]
        assert row["u_max"] == met["u_max"] and row["max_abs_z1"] == met["max_abs_z1"], i
    print("runs 0, M/2, M-1: equal to fxtc.simulate of their plant")
    if not args.no_cluster:
        _cluster(Spread(gain, a), x0, t_end, tables[1])
    for threads in (1, 2):
        wall, _ = _timed(plants.ExampleA(), x0, t_end, threads)
        print(f"built-in ExampleA (compiled loop), {threads} threads: {wall:.2f} s")


if __name__ == "__main__":
    main()
