"""Shard a sweep over a dask.distributed cluster.

One task is one block of runs (sized to a second or more, well above dask's per-task
overhead). Tasks are submitted with :meth:`distributed.Client.map`, one deterministic key per
block (``fxtc-montecarlo-<spec hash>-<block>``) and ``retries=spec.retries``. Each task gets
the sweep (a small picklable object) and its rows of the design, and rebuilds the plant and
the controller inside the worker: nothing is scattered, so nothing is lost with a worker. If
a worker dies, the scheduler runs its blocks again elsewhere; the table comes back complete,
in run order and identical to a local run.

A task uses ``threads`` engine threads (default 1), so a worker with ``k`` slots
(``dask worker ADDRESS --nthreads k``) runs ``k`` blocks at a time, one thread per slot and
no more.

``dask[distributed]`` is an optional dependency (``pip install "fxtc[distributed]"``).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

import pandas as pd  # type: ignore[import-untyped, unused-ignore]

from fxtc.errors import FxtcError
from fxtc.montecarlo.blocks import BlockFailure, BlockTimeout, block_rows, run_block
from fxtc.montecarlo.spec import MonteCarloSpec

__all__ = ["SchedulerUnreachable", "block_key", "connect", "iter_blocks"]

#: Default bound [s] on reaching a scheduler.
CONNECT_TIMEOUT = 10.0


class SchedulerUnreachable(FxtcError, ConnectionError):
    """No dask scheduler answered at the given address within the timeout."""


def connect(address: str, timeout: float = CONNECT_TIMEOUT) -> Any:
    """Connect to a running dask scheduler.

    Parameters
    ----------
    address : str
        Scheduler address, e.g. ``tcp://10.0.0.5:8786``.
    timeout : float, optional
        Give up after this many seconds (default 10).

    Returns
    -------
    distributed.Client
        A client of that cluster.

    Raises
    ------
    SchedulerUnreachable
        If nothing answers within ``timeout``.
    ImportError
        If dask.distributed is not installed.
    """
    try:
        from distributed import Client
    except ImportError as err:  # pragma: no cover - the extra is in [dev]
        raise ImportError(
            'a dask scheduler needs dask.distributed: pip install "fxtc[distributed]"'
        ) from err
    try:
        return Client(address, timeout=timeout, set_as_default=False)  # type: ignore[no-untyped-call, unused-ignore]
    except (OSError, TimeoutError, ValueError) as err:
        raise SchedulerUnreachable(
            f"cannot reach the dask scheduler at {address!r} within {timeout:g} s: "
            f"{type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}".rstrip(": ")
        ) from err


def block_key(spec: MonteCarloSpec, block: int) -> str:
    """Deterministic dask key of a block.

    Parameters
    ----------
    spec : MonteCarloSpec
        The sweep.
    block : int
        Block index.

    Returns
    -------
    str
        ``fxtc-montecarlo-<spec hash>-<block>``.
    """
    return f"fxtc-montecarlo-{spec.hash}-{block:06d}"


def _task(
    spec: MonteCarloSpec, rows: pd.DataFrame, block: int, threads: int
) -> pd.DataFrame | BlockFailure:
    """Run one block in a worker (a timeout is an outcome, not an error to retry)."""
    try:
        return run_block(spec, rows, block=block, threads=threads)
    except BlockTimeout as err:
        return BlockFailure(block, str(err))


def iter_blocks(
    client: Any,
    spec: MonteCarloSpec,
    design: pd.DataFrame,
    todo: Sequence[int],
    threads: int | None = None,
) -> Iterator[tuple[int, pd.DataFrame | BlockFailure]]:
    """Submit blocks and yield them as they finish.

    Parameters
    ----------
    client : distributed.Client
        The cluster.
    spec : MonteCarloSpec
        The sweep.
    design : pandas.DataFrame
        Output of :func:`fxtc.montecarlo.sample_design`.
    todo : sequence of int
        Blocks to run.
    threads : int or None, optional
        Engine threads per task (default 1).

    Yields
    ------
    tuple
        ``(block, table)`` or ``(block, BlockFailure)`` (an error that survived the
        retries, a timeout, a worker killed too often), in completion order. Closing the
        iterator cancels the blocks not yet finished.
    """
    from distributed import as_completed

    if not todo:
        return
    per_task = 1 if threads is None else int(threads)
    futures = client.map(
        _task,
        [spec] * len(todo),
        [block_rows(spec, design, b) for b in todo],
        list(todo),
        [per_task] * len(todo),
        key=[block_key(spec, b) for b in todo],
        retries=spec.retries,
        pure=False,
    )
    index = {f.key: b for f, b in zip(futures, todo, strict=True)}
    pending = set(futures)
    try:
        for fut in as_completed(futures):  # type: ignore[no-untyped-call, unused-ignore]
            b = index[fut.key]
            try:
                # Waits if the result was lost with its worker and is being computed again
                # (the block stays pending, so closing the iterator meanwhile cancels it).
                outcome = fut.result()
            except Exception as err:  # its error after the retries, a cancellation, a fetch
                outcome = BlockFailure(b, f"block {b} failed: {type(err).__name__}: {err}")
            pending.discard(fut)
            fut.release()
            yield b, outcome
    finally:
        if pending:
            client.cancel(list(pending))
