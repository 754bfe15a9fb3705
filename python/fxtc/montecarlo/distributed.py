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

from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy.typing as npt
import pandas as pd  # type: ignore[import-untyped, unused-ignore]

from fxtc._docs import shared_parameters
from fxtc.ensemble import simulate_many
from fxtc.ensemble_cluster import shard
from fxtc.errors import FxtcError
from fxtc.montecarlo.blocks import BlockFailure, BlockTimeout, block_rows, run_block
from fxtc.montecarlo.spec import MonteCarloSpec

__all__ = ["SchedulerUnreachable", "block_key", "connect", "iter_blocks", "simulate_many_on"]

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


# ---------------------------------------------------------------------------- simulate_many
@shared_parameters
def simulate_many_on(
    client: Any,
    plant: Any,
    controller: Any,
    x0: npt.ArrayLike,
    t_end: float,
    dt: float,
    reference: Callable[[float], Any],
    *,
    block_size: int = 1024,
    threads: int = 1,
    retries: int = 2,
    **options: Any,
) -> pd.DataFrame:
    """:func:`fxtc.simulate_many` sharded over a dask.distributed cluster (metrics only).

    The runs are cut into blocks of ``block_size``, one task each (deterministic key,
    ``retries``) calling :func:`fxtc.simulate_many` inside a worker; the plant, the
    configuration and the reference must be picklable. ``fxtc.simulate_many(...,
    client=client)`` runs the same code, :func:`fxtc.ensemble_cluster.shard`.

    Parameters
    ----------
    client : distributed.Client
        The cluster.
    {plant/ensemble, controller/ensemble, x0/ensemble, t_end, dt, reference/ensemble}
    block_size, threads, retries
        Runs per task, engine threads per task, retries of a failed task.
    **options
        ``T0``, ``overrides``, ``substeps``, as for :func:`fxtc.simulate_many`.

    Returns
    -------
    pandas.DataFrame
        The metrics table of :func:`fxtc.simulate_many`, identical to a local call, in run
        order.
    """
    arguments = {"plant": plant, "controller": controller, "t_end": t_end, "dt": dt}
    arguments.update(reference=reference, **options)
    table: pd.DataFrame = shard(
        simulate_many,
        client,
        x0,
        arguments,
        block_size=block_size,
        threads=threads,
        retries=retries,
    )
    return table
