"""Many runs: a Monte Carlo over initial states and gains, two ways.

Run it from the repository root::

    python examples/monte_carlo.py                     # 2000 runs of 20 s
    python examples/monte_carlo.py --t-end 0.5 --n 64  # a quick look
    FXTC_EXAMPLE_T_END=0.5 python examples/monte_carlo.py --out out/mc_example

1. :func:`fxtc.simulate_many` runs ``M`` closed loops of Example A (the abrupt fault of the
   paper at ``T0``) from starts drawn in the constraint box, with a per-run override of the
   first gain ``c1_1``: one compiled controller bank, every core, one metrics row per run
   (a :class:`pandas.DataFrame`). Run ``i`` is the same, to the last bit, as
   ``fxtc.simulate`` from the same start.
2. :func:`fxtc.montecarlo.run` does the same from a sweep document (the layout of
   ``examples/montecarlo_example_a.toml``): Sobol' starts around ``x(0)``, seeded per run,
   in blocks, with the table (and, with ``--out``, ``runs.parquet``, ``runs.csv``,
   ``summary.md`` and the figures). With ``client=distributed.Client(ADDRESS)`` the same
   call shards the blocks over a dask cluster, and the table is identical.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

import fxtc
import numpy as np
from fxtc import analysis, montecarlo, plants, presets


def parse(argv: Sequence[str] | None) -> argparse.Namespace:
    """Read the options (the horizon also from ``FXTC_EXAMPLE_T_END``)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = float(os.environ.get("FXTC_EXAMPLE_T_END", "20.0"))
    p.add_argument("--t-end", type=float, default=default, help="run length [s] (default 20)")
    p.add_argument("--n", type=int, default=2000, help="runs of part 1 (default 2000)")
    p.add_argument("--out", default=None, help="write the sweep of part 2 into this directory")
    p.add_argument("--threads", type=int, default=None, help="threads (default: every core)")
    return p.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    """Run both studies and print their summaries."""
    args = parse(argv)
    dt = 1e-3
    t_end = max(1, round(args.t_end / dt)) * dt
    T0 = min(10.0, t_end / 2)

    # 1. simulate_many: starts in the constraint box, a per-run gain.
    x0 = analysis.sample_box(args.n, ((-0.6, 0.6), (-1.0, 1.0)), seed=1)
    c1 = presets.example_a_config("compensated")["c1"]
    rng = np.random.default_rng(2)
    c1_runs = np.tile(np.asarray(c1, dtype=np.float64), (args.n, 1))
    c1_runs[:, 0] *= rng.uniform(0.5, 2.0, args.n)
    plant = plants.ExampleA(
        fxtc.faults.AdditiveFault(fxtc.faults.Abrupt(T0), fxtc.faults.PaperChi())
    )
    res = fxtc.simulate_many(
        plant,
        presets.example_a_config("compensated"),
        x0,
        t_end,
        dt,
        fxtc.Sine(0.5, 1.0),
        overrides={"c1": c1_runs},
        threads=args.threads,
        progress=False,
    )
    table = res.metrics
    ok = table[res.ok]
    print(f"simulate_many: {len(table)} runs of {t_end:g} s, {res.ok.mean():.0%} ran to the end")
    if len(ok):
        tc = ok["t_c_0.02"].dropna()
        print(
            f"  admissible runs: t_c(0.02) median {tc.median():.3g} s, max {tc.max():.3g} s;"
            f" max |z1| after T0 median {ok['max_abs_z1_after_fault'].median():.3g}"
        )
    refused = table.loc[~res.ok, "violation"].str.extract(r"stage (\d)")[0].value_counts()
    print(f"  refused or stopped, by stage: {refused.sort_index().to_dict()}")

    # 2. fxtc.montecarlo: a sweep document, seeded, in blocks.
    spec = {
        "name": "monte_carlo_example",
        "fault": {"type": "abrupt", "T0": T0},
        "controller": {"mode": "paper"},
        "simulation": {"dt": dt, "t_end": t_end},
        "sweep": {"method": "sobol", "n": 64, "seed": 0, "x0": {"half_width": 0.05}},
    }
    sweep = montecarlo.run(spec, threads=args.threads, progress=False, out=args.out)
    rows = sweep.table
    print(
        f"fxtc.montecarlo: {len(rows)} runs ({sweep.status}),"
        f" t_c(0.05) max {rows['t_c_0.05'].max():.3g} s"
        + (f", written to {args.out}" if args.out else "")
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
