"""Benchmark of ``fxtc montecarlo``: local threads against a LocalCluster of 2 worker processes.

The sweep: Example A starts uniform in ``[0.2, -0.3] +- 0.05``, 20 s at ``dt = 1e-3``, the
paper's abrupt fault at ``T0 = 10 s``, metrics only. Measured in one run of this script:

* ``simulate_many`` on the same starts, bare (the engine's figure);
* the sweep on local threads (``fxtc.montecarlo.run``), then the writing of the output
  directory (table, summary, figures: the rest of what ``fxtc montecarlo`` does);
* the same sweep on a ``LocalCluster(n_workers=2, threads_per_worker=1, processes=True)``
  (cluster start-up reported apart), and its overhead against local threads.

Usage::

    python benches/montecarlo.py [--runs 10000] [--t-end 20] [--block-size N] [--no-cluster]
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import fxtc
import numpy as np
import pandas as pd
from _table import print_table
from fxtc import montecarlo as mc
from fxtc.ensemble import simulate_many
from fxtc.montecarlo.store import write_table


def sweep_doc(runs: int, t_end: float, block_size: int | None) -> dict[str, Any]:
    sweep: dict[str, Any] = {
        "method": "random",
        "n": runs,
        "seed": 0,
        "x0": {"center": [0.2, -0.3], "half_width": 0.05},
    }
    if block_size is not None:
        sweep["block_size"] = block_size
    return {
        "name": "bench_montecarlo",
        "fault": {"type": "abrupt", "T0": 10.0},
        "simulation": {"dt": 1e-3, "t_end": t_end},
        "sweep": sweep,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10_000)
    ap.add_argument("--t-end", type=float, default=20.0)
    ap.add_argument("--block-size", type=int, default=None)
    ap.add_argument("--threads", type=int, default=None, help="local threads (default: cores)")
    ap.add_argument("--no-cluster", action="store_true")
    args = ap.parse_args(argv)

    spec = mc.spec_from_dict(sweep_doc(args.runs, args.t_end, args.block_size))
    print(f"# fxtc montecarlo benchmark, {dt.datetime.now(dt.UTC):%Y-%m-%d %H:%M} UTC")
    print(f"command: python benches/{os.path.basename(__file__)} {' '.join(sys.argv[1:])}")
    print(
        f"machine: {platform.platform()}, {os.cpu_count()} logical CPUs, "
        f"Python {platform.python_version()}, fxtc {fxtc.__version__}"
    )
    print(
        f"sweep: {spec.n_runs} runs, t_end = {args.t_end:g} s, dt = 1e-3, abrupt fault at 10 s, "
        f"{spec.n_blocks} blocks of {spec.block_size}"
    )
    rows: list[tuple[str, float]] = []

    design = mc.sample_design(spec)
    scn = spec.scenario()
    plant, controller, reference = scn.build()
    x0 = design[["x0_1", "x0_2"]].to_numpy()
    t = time.perf_counter()
    bare = simulate_many(
        plant,
        controller,
        x0,
        scn.t_end,
        scn.dt,
        reference,
        threads=args.threads,
        progress=False,
    )
    rows.append(("simulate_many, bare (one call)", time.perf_counter() - t))

    t = time.perf_counter()
    local = mc.run(spec, threads=args.threads, progress=False)
    rows.append(("montecarlo.run, local threads", time.perf_counter() - t))
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        write_table(local.table, Path(tmp), spec, local.status)
        mc.write_report(local, tmp)
        rows.append(("writing DIR: Parquet, CSV, summary, 3 figures", time.perf_counter() - t))
    same = bare.metrics.drop(columns=["run"]).reset_index(drop=True)
    np.testing.assert_array_equal(
        local.table["max_abs_z1"].to_numpy(), same["max_abs_z1"].to_numpy()
    )

    if not args.no_cluster:
        from distributed import Client, LocalCluster

        t = time.perf_counter()
        with (
            LocalCluster(
                n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
            ) as cluster,
            Client(cluster) as client,
        ):
            client.run(lambda: __import__("fxtc.montecarlo"))
            rows.append(("LocalCluster start-up (2 processes)", time.perf_counter() - t))
            t = time.perf_counter()
            remote = mc.run(spec, client=client, progress=False)
            rows.append(("montecarlo.run, LocalCluster of 2 workers", time.perf_counter() - t))
        pd.testing.assert_frame_equal(local.table, remote.table, check_exact=True)

    print()
    table = []
    for name, secs in rows:
        rate = "" if "start-up" in name or "writing" in name else f"{spec.n_runs / secs:.0f}"
        table.append([name, f"{secs:.2f}", rate])
    print_table(("what", "wall [s]", "runs/s"), "lrr", table)
    figures = dict(rows)
    loc = figures["montecarlo.run, local threads"]
    print()
    print(f"sweep overhead over bare simulate_many: {loc / figures[rows[0][0]] - 1:+.1%}")
    if not args.no_cluster:
        clu = figures["montecarlo.run, LocalCluster of 2 workers"]
        print(f"cluster overhead over local threads: {clu / loc - 1:+.1%}")
        print("cluster table identical to the local one: yes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
