"""Monte Carlo and sweeps of closed-loop runs, locally or on a dask.distributed cluster.

A sweep file (:mod:`fxtc.montecarlo.spec`) is a scenario plus a ``[sweep]`` table: initial
states in a box or a ball, fault times and magnitudes and gains, sampled on a grid, at random,
by Latin hypercube or by Sobol' points (:mod:`fxtc.montecarlo.design`). :func:`run` runs it in
blocks (:mod:`fxtc.montecarlo.runner`) on local threads or, with ``client=``, over a cluster
(:mod:`fxtc.montecarlo.distributed`), and returns one row per run in run order; with ``out=``
it also writes the table, ``summary.md`` and the figures (:mod:`fxtc.montecarlo.report`).

>>> from fxtc import montecarlo
>>> spec = montecarlo.spec_from_dict(
...     {"simulation": {"t_end": 0.1}, "sweep": {"n": 4, "x0": {"half_width": 0.05}}}
... )
>>> montecarlo.run(spec, progress=False).table.shape[0]
4

The same seed gives the same table, whatever the threads, the blocks or the workers.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import pandas as pd  # type: ignore[import-untyped, unused-ignore]

from fxtc.montecarlo.design import run_seed, sample_design, unit_design
from fxtc.montecarlo.report import classify, format_summary, summarize, write_report
from fxtc.montecarlo.runner import (
    METRIC_COLUMNS,
    BlockTimeout,
    SweepFailed,
    SweepResult,
    run_block,
    run_sweep,
)
from fxtc.montecarlo.spec import (
    MonteCarloSpec,
    StopWhen,
    Variable,
    X0Domain,
    load_spec,
    spec_from_dict,
)
from fxtc.montecarlo.store import BlockStore, write_table
from fxtc.montecarlo.study import monte_carlo_starts

__all__ = [
    "METRIC_COLUMNS",
    "BlockTimeout",
    "MonteCarloSpec",
    "StopWhen",
    "SweepFailed",
    "SweepResult",
    "Variable",
    "X0Domain",
    "classify",
    "format_summary",
    "load_spec",
    "monte_carlo_starts",
    "run",
    "run_block",
    "run_seed",
    "run_sweep",
    "sample_design",
    "spec_from_dict",
    "summarize",
    "unit_design",
    "write_report",
]


def run(
    spec: MonteCarloSpec | Mapping[str, Any] | str | Path,
    *,
    threads: int | None = None,
    client: Any = None,
    stop_when: Callable[[pd.DataFrame], bool] | None = None,
    progress: bool | None = None,
    out: str | Path | None = None,
    resume: bool = False,
    overwrite: bool = False,
    figures: bool = True,
    allow_code: bool = False,
) -> SweepResult:
    """Run a sweep (the library form of ``fxtc montecarlo``).

    Parameters
    ----------
    spec : MonteCarloSpec, Mapping, str or pathlib.Path
        A validated sweep, a sweep document, or the path of a sweep file.
    threads : int or None, optional
        Locally: threads, one block each (default: one per core). On a cluster: engine
        threads per block task (default 1, one per worker slot).
    client : distributed.Client, optional
        Shard the blocks over this cluster; ``None`` (default) runs here on local threads.
    stop_when : callable, optional
        ``stop_when(table) -> bool``, checked between blocks on the finished blocks ``0..j``
        in run order (default: the file's ``[sweep.stop_when]``).
    progress : bool or None, optional
        One aggregate progress bar on stderr; ``None`` shows it only on a terminal.
    out : str or pathlib.Path, optional
        Write the blocks as they finish, then ``runs.parquet``, ``runs.csv``,
        ``summary.md``, the figures and ``manifest.json`` into this directory.
    resume : bool, optional
        With ``out``: skip the blocks already written by the same sweep.
    overwrite : bool, optional
        With ``out``: delete a previous sweep there first.
    figures : bool, optional
        With ``out``: also write the PNG figures.
    allow_code : bool, optional
        When ``spec`` is a document or a file: let it name code to import (a ``python``
        reference; default ``False``, refused before anything is imported).

    Returns
    -------
    SweepResult
        The runs in run order, and whether the sweep is complete.

    Raises
    ------
    fxtc.errors.ConfigError
        For an invalid sweep, or an ``out`` that holds another sweep.
    SweepFailed
        If a block fails and ``continue_on_error`` is off (``.result`` holds the rest).

    Warns
    -----
    fxtc.errors.RunFailureWarning
        Once per sweep, when two or more runs failed with the same plant error
        (:attr:`SweepResult.run_failure`).
    """
    if isinstance(spec, str | Path):
        spec = load_spec(spec, allow_code=allow_code)
    elif not isinstance(spec, MonteCarloSpec):
        spec = spec_from_dict(spec, allow_code=allow_code)
    if out is None:
        return run_sweep(
            spec, threads=threads, client=client, stop_when=stop_when, progress=progress
        )
    store = BlockStore(out, spec, resume=resume, overwrite=overwrite)
    try:
        result = run_sweep(
            spec,
            threads=threads,
            client=client,
            stop_when=stop_when,
            progress=progress,
            done=store.load() if resume else None,
            on_block=store.write_block,
            on_failure=store.record_failure,
        )
        write_table(result.table, Path(out), spec, result.status)
        store.write_manifest(result.status, runs=len(result.table), interrupted=result.interrupted)
        write_report(result, out, figures=figures)
    except SweepFailed as err:
        failed = err.result
        try:
            write_table(failed.table, Path(out), spec, failed.status)
            store.write_manifest(failed.status, runs=len(failed.table))
        except BaseException as write_err:
            store.fail(write_err)
            raise
        raise
    except BaseException as err:
        store.fail(err)
        raise
    return result
