"""Run a sweep in blocks: on local threads, or over a dask.distributed cluster.

The runs of a sweep are cut into consecutive blocks of ``block_size`` runs (block ``b`` holds
runs ``b * block_size ..``). A block is the unit of work, of progress, of early stopping, of
resuming and of failure:

* :func:`run_block` runs one block from the sweep and its rows of the design, rebuilding the
  plant and the controller (on a cluster, inside the worker) and calling
  :func:`fxtc.simulate_many` once;
* :func:`run_sweep` runs the blocks not yet done, locally on ``threads`` threads (that many
  blocks at a time, one engine thread each, started in run order; a lone block gets every
  thread) or, with ``client=``, as dask tasks (see :mod:`fxtc.montecarlo.distributed`), and
  assembles one row per run in run order.

Results do not depend on where or how the runs are split: every run is computed from its
own row, and the engine gives the same bits whatever the block size or the thread count.

``stop_when(table)`` is evaluated between blocks on the finished blocks ``0..j`` in run
order, and the sweep keeps exactly the blocks ``0..j`` of the first ``j`` where it holds, so
the stopping point does not depend on the order in which blocks finish. With ``continue_on_error``
a failed block is reported and the others go on. Ctrl-C returns the finished blocks, marked
incomplete (the running blocks are dropped).

A sweep with a ``timeout`` watches every sample of its blocks: the reference is wrapped in a
check of the clock, so a block that runs too long stops within one sample and counts as
failed, and a cancelled block (Ctrl-C, early stop) stops at once. The wrapped reference
takes the engine's NumPy loop instead of its compiled loop (which only takes a plain
:class:`fxtc.Sine`), so such sweeps are slower. Without a timeout the blocks run in the
compiled loop: progress then moves block by block, and Ctrl-C waits for the running blocks.
"""

from __future__ import annotations

import functools
import math
import os
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from typing import Any

import pandas as pd  # type: ignore[import-untyped, unused-ignore]

from fxtc.ensemble_table import common_failure
from fxtc.errors import FxtcError, RunFailureWarning
from fxtc.montecarlo.blocks import (
    METRIC_COLUMNS,
    BlockFailure,
    BlockTimeout,
    block_rows,
    normalize_table,
    run_block,
)
from fxtc.montecarlo.design import Design
from fxtc.montecarlo.distributed import iter_blocks
from fxtc.montecarlo.spec import MonteCarloSpec

__all__ = [
    "METRIC_COLUMNS",
    "BlockFailure",
    "BlockTimeout",
    "SweepFailed",
    "SweepResult",
    "block_rows",
    "normalize_table",
    "run_block",
    "run_sweep",
    "standard_error",
]

StopFn = Callable[[pd.DataFrame], bool]


class SweepFailed(FxtcError, RuntimeError):
    """A block failed and ``continue_on_error`` is off.

    Parameters
    ----------
    message : str
        What failed.
    result : SweepResult
        The blocks finished before the failure (``complete`` is ``False``).
    """

    def __init__(self, message: str, result: SweepResult) -> None:
        super().__init__(message)
        self.result = result


@dataclass
class SweepResult:
    """The finished runs of a sweep.

    Parameters
    ----------
    spec : MonteCarloSpec
        The sweep.
    table : pandas.DataFrame
        One row per finished run, in run order: ``run``, ``seed``, the design columns that
        the engine does not report itself (such as ``fault.T0``), then the engine's columns
        (``x0_1..x0_n``, override columns such as ``c1_1``, and :data:`METRIC_COLUMNS`).
    blocks : tuple of int
        The blocks in ``table``.
    failed : dict
        Block index -> message of the blocks that failed or timed out.
    stopped : bool
        ``stop_when`` ended the sweep early.
    interrupted : bool
        Ctrl-C ended the sweep early.
    elapsed : float
        Wall time [s] of this call (not of resumed blocks).
    """

    spec: MonteCarloSpec
    table: pd.DataFrame
    blocks: tuple[int, ...]
    failed: dict[int, str] = field(default_factory=dict)
    stopped: bool = False
    interrupted: bool = False
    elapsed: float = 0.0

    @property
    def complete(self) -> bool:
        """bool: Every run of the sweep is in the table."""
        return len(self.blocks) == self.spec.n_blocks and not self.failed

    @property
    def run_failure(self) -> str | None:
        """The line saying that two or more runs failed with the same plant error, or None.

        ``"12 of 16 runs failed with the same error: ..."`` over every block of the table
        (resumed ones included), for the error most runs share (see
        :func:`fxtc.ensemble_table.common_failure`); ``None`` otherwise.
        """
        if "violation" not in self.table.columns:
            return None
        found = common_failure(self.table["violation"])
        if found is None:
            return None
        count, total, text = found
        return f"{count} of {total} runs failed with the same error: {text}"

    @property
    def status(self) -> str:
        """str: ``"complete"``, ``"stopped"`` (by ``stop_when``) or ``"incomplete"``."""
        if self.complete:
            return "complete"
        if self.stopped and not self.failed and not self.interrupted:
            return "stopped"
        return "incomplete"


# ---------------------------------------------------------------------------- the sweep
def _local_blocks(
    spec: MonteCarloSpec,
    design: Design,
    todo: list[int],
    threads: int | None,
    progress: Callable[[int], Callable[[float], None]] | None = None,
) -> Iterator[tuple[int, pd.DataFrame | BlockFailure]]:
    """Run blocks on local threads, ``threads`` blocks at a time with one engine thread each.

    Blocks are started in run order and yielded as they finish. A lone block gets every
    thread. Closing the iterator (early stop, Ctrl-C) cancels the blocks still running.
    """
    workers = threads if threads is not None else (os.cpu_count() or 1)

    def outcome(b: int, call: Callable[[], pd.DataFrame]) -> pd.DataFrame | BlockFailure:
        try:
            return call()
        except BlockTimeout as err:
            return BlockFailure(b, str(err))
        except (FxtcError, ArithmeticError, ValueError, TypeError, MemoryError) as err:
            return BlockFailure(b, f"block {b} failed: {type(err).__name__}: {err}")

    if workers <= 1 or len(todo) <= 1:
        for b in todo:
            call = functools.partial(
                run_block,
                spec,
                block_rows(spec, design, b),
                block=b,
                threads=threads,
                on_progress=None if progress is None else progress(b),
            )
            yield b, outcome(b, call)
        return
    cancel = threading.Event()
    pending: dict[Future[pd.DataFrame | BlockFailure], int] = {}
    queue = iter(todo)
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="fxtc-montecarlo") as pool:

        def submit() -> None:
            b = next(queue, None)
            if b is None:
                return
            rows = block_rows(spec, design, b)
            call = functools.partial(
                run_block,
                spec,
                rows,
                block=b,
                threads=1,
                cancel=cancel,
                on_progress=None if progress is None else progress(b),
            )
            pending[pool.submit(outcome, b, call)] = b

        for _ in range(workers):
            submit()
        try:
            while pending:
                finished, _ = wait(list(pending), return_when=FIRST_COMPLETED)
                for fut in sorted(finished, key=lambda f: pending[f]):
                    b = pending.pop(fut)
                    submit()
                    yield b, fut.result()
        finally:
            cancel.set()


class _Progress:
    """One aggregate bar: runs done out of the total, fed by blocks as they advance."""

    def __init__(self, bar: Any, sizes: Mapping[int, int]) -> None:
        self.bar = bar
        self.sizes = sizes
        self.shown: dict[int, float] = {}
        self.lock = threading.Lock()

    def for_block(self, block: int) -> Callable[[float], None]:
        def advance(amount: float) -> None:
            with self.lock:
                seen = self.shown.get(block, 0.0)
                step = min(amount, self.sizes[block] - seen)
                if step > 0.0:
                    self.shown[block] = seen + step
                    self._update(step)

        return advance

    def finish(self, block: int) -> None:
        with self.lock:
            rest = self.sizes[block] - self.shown.get(block, 0.0)
            self.shown[block] = float(self.sizes[block])
            if rest > 0.0:
                self._update(rest)

    def _update(self, amount: float) -> None:
        self.bar.n = min(float(self.bar.total), self.bar.n + amount)
        self.bar.update(0)


def _progress_bar(total: int, initial: int, progress: bool | None) -> Any:
    show = progress
    if show is None:
        isatty = getattr(sys.stderr, "isatty", None)
        show = bool(isatty and isatty())
    if not show:
        return None
    from tqdm import tqdm  # type: ignore[import-untyped]

    return tqdm(
        total=total,
        initial=initial,
        unit="run",
        file=sys.stderr,
        desc="fxtc montecarlo",
        mininterval=0.5,
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total} runs [{elapsed}<{remaining}]",
    )


def _concat(parts: Mapping[int, pd.DataFrame], blocks: list[int]) -> pd.DataFrame:
    if not blocks:
        return pd.DataFrame()
    return pd.concat([parts[b] for b in blocks], ignore_index=True)


def run_sweep(
    spec: MonteCarloSpec,
    *,
    threads: int | None = None,
    client: Any = None,
    stop_when: StopFn | None = None,
    progress: bool | None = None,
    done: Mapping[int, pd.DataFrame] | None = None,
    on_block: Callable[[int, pd.DataFrame], None] | None = None,
    on_failure: Callable[[int, str], None] | None = None,
    warn: bool = True,
) -> SweepResult:
    """Run a sweep.

    Parameters
    ----------
    spec : MonteCarloSpec
        The sweep.
    threads : int or None, optional
        Locally: threads, that is blocks at a time with one engine thread each (default:
        one per core). On a cluster: engine threads per block task (default 1: a worker
        with ``k`` slots runs ``k`` blocks at a time, one thread each).
    client : distributed.Client, optional
        Shard the blocks over this cluster's workers; ``None`` runs them here.
    stop_when : callable, optional
        ``stop_when(table) -> bool`` on the finished blocks ``0..j``; default
        ``spec.stop_when``.
    progress : bool or None, optional
        One aggregate progress bar on stderr (runs done out of the total); ``None`` shows
        it only on a terminal.
    done : Mapping, optional
        Blocks already finished (block index -> table), e.g. read back to resume.
    on_block : callable, optional
        ``on_block(block, table)`` after each new block (e.g. to write it to disk).
    on_failure : callable, optional
        ``on_failure(block, message)`` after each failed block.
    warn : bool, optional
        Warn once when two or more runs failed with the same plant error (default
        ``True``; see :attr:`SweepResult.run_failure`).

    Returns
    -------
    SweepResult
        The finished runs in run order.

    Raises
    ------
    SweepFailed
        If a block fails and ``spec.continue_on_error`` is off; ``.result`` holds the
        blocks finished before.

    Warns
    -----
    fxtc.errors.RunFailureWarning
        Once per sweep, when two or more runs failed with the same plant error (the blocks
        themselves do not warn).
    """
    t_start = time.perf_counter()
    stop = stop_when if stop_when is not None else spec.stop_when
    design = Design(spec)
    parts: dict[int, pd.DataFrame] = dict(done or {})
    todo = [b for b in range(spec.n_blocks) if b not in parts]
    failed: dict[int, str] = {}
    initial = sum(len(t) for t in parts.values())
    bar = _progress_bar(spec.n_runs, initial, progress)
    sizes = {b: spec.block_range(b)[1] - spec.block_range(b)[0] for b in todo}
    meter = None if bar is None else _Progress(bar, sizes)
    prefix = 0  # blocks 0..prefix-1 are finished and were tested by stop_when
    stopped_at: int | None = None
    interrupted = False
    failure: str | None = None

    def test_prefix() -> int | None:
        nonlocal prefix
        while prefix < spec.n_blocks and prefix in parts:
            prefix += 1
            if stop is not None and stop(_concat(parts, list(range(prefix)))):
                return prefix - 1
        return None

    if client is not None:
        source = iter_blocks(client, spec, design, todo, threads)
    else:
        source = _local_blocks(
            spec, design, todo, threads, None if meter is None else meter.for_block
        )
    try:
        stopped_at = test_prefix()
        for b, outcome in source if stopped_at is None else ():
            if isinstance(outcome, BlockFailure):
                failed[b] = outcome.message
                if on_failure is not None:
                    on_failure(b, outcome.message)
                if not spec.continue_on_error:
                    failure = outcome.message
                    break
                continue
            parts[b] = outcome
            if on_block is not None:
                on_block(b, outcome)
            if meter is not None:
                meter.finish(b)
            stopped_at = test_prefix()
            if stopped_at is not None:
                break
    except KeyboardInterrupt:
        interrupted = True
    finally:
        close = getattr(source, "close", None)
        if close is not None:
            close()
        if bar is not None:
            bar.close()
    if stopped_at is not None:
        blocks = list(range(stopped_at + 1))
    else:
        blocks = sorted(parts)
    result = SweepResult(
        spec=spec,
        table=_concat(parts, blocks),
        blocks=tuple(blocks),
        failed=failed,
        stopped=stopped_at is not None,
        interrupted=interrupted,
        elapsed=time.perf_counter() - t_start,
    )
    message = result.run_failure if warn else None
    if message is not None:
        warnings.warn(f"fxtc.montecarlo: {message}", RunFailureWarning, stacklevel=2)
    if failure is not None:
        raise SweepFailed(failure, result)
    return result


def standard_error(values: Any) -> float:
    """Return the standard error of the mean of the finite values.

    Parameters
    ----------
    values : array_like
        Samples (NaN and missing values are skipped).

    Returns
    -------
    float
        ``std / sqrt(count)`` (NaN with fewer than two values).
    """
    v = pd.Series(values, dtype="float64").dropna()
    if v.shape[0] < 2:
        return math.nan
    return float(v.std(ddof=1)) / math.sqrt(v.shape[0])
