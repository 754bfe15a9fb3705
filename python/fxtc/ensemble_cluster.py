"""The runs of :func:`fxtc.simulate_many` sharded over a dask.distributed cluster.

:func:`shard` cuts the runs into blocks of ``block_size``; each block is one task (a
deterministic key, ``retries``) that calls the local engine on its runs inside a worker.
The per-run arrays (``x0``, ``overrides``, ``T0`` and the per-run parameters of the plant's
fault) are cut to the block (:func:`fxtc.faults.take_runs`); the plant, the configuration and
the reference travel by pickle. Every run is computed from its own row, so the table is the
local one to the last bit and in run order.

dask is an optional dependency (``pip install "fxtc[distributed]"``): nothing here imports
it, the caller hands in a ``distributed.Client``.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import hashlib
import pickle
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc import _checks
from fxtc.errors import ConfigError
from fxtc.faults import take_runs

__all__ = ["shard"]


def _run_slice(payload: dict[str, Any]) -> Any:
    """Run one block in a worker; return its metrics table with global run numbers."""
    args = dict(payload)
    run = args.pop("run")
    lo = args.pop("lo")
    result = run(**args)
    if not result.complete:
        raise RuntimeError("simulate_many was interrupted in a worker")
    table = result.metrics
    table["run"] = table["run"].to_numpy() + lo
    return table


#: Errors of a lost scheduler connection (dask's ``CommClosedError`` is an ``OSError``).
_LOST = (OSError, TimeoutError)


def _cancelled(err: BaseException) -> bool:
    """Whether ``err`` says that the task was cancelled (a lost scheduler cancels them all)."""
    return isinstance(err, asyncio.CancelledError | concurrent.futures.CancelledError) or (
        type(err).__name__ == "FutureCancelledError"
    )


def shard(
    run: Callable[..., Any],
    client: Any,
    x0: npt.ArrayLike,
    arguments: Mapping[str, Any],
    *,
    block_size: int = 1024,
    threads: int = 1,
    retries: int = 2,
    missing: Callable[[int, int], Any] | None = None,
) -> tuple[Any, bool]:
    """Run ``run`` (the local :func:`fxtc.simulate_many`) block by block on a cluster.

    Blocks are collected as they finish. On Ctrl-C (while the blocks are submitted too), or
    when the scheduler is lost, the blocks not finished are cancelled and the table holds
    the finished ones, with the rows of the others from ``missing`` (runs marked
    ``"interrupted ..."``); ``complete`` is then ``False``. An error of a block (after the
    retries) propagates.

    Parameters
    ----------
    run : callable
        The local engine, :func:`fxtc.simulate_many` (picklable by reference).
    client : distributed.Client
        The cluster.
    x0 : array_like
        ``(M, n)`` initial states.
    arguments : Mapping
        The other arguments of :func:`fxtc.simulate_many`: ``plant``, ``controller``,
        ``t_end``, ``dt``, ``reference`` and optionally ``T0``, ``overrides``, ``substeps``.
    block_size : int, optional
        Runs per task (default 1024).
    threads : int, optional
        Engine threads per task (default 1, one per worker slot).
    retries : int, optional
        Retries of a failed task (a lost worker's blocks run again elsewhere).
    missing : callable, optional
        ``missing(lo, hi)``: the table rows of the runs ``lo .. hi - 1`` of a block that did
        not finish (default: no rows).

    Returns
    -------
    tuple
        ``(table, complete)``: the metrics table in run order (identical to a local call
        when complete) and whether every block finished.

    Raises
    ------
    fxtc.errors.ConfigError
        For an ``x0`` that is not ``(M, n)``, or a ``block_size``, ``threads`` or
        ``retries`` out of range.
    """
    import pandas as pd  # type: ignore[import-untyped]

    X0 = np.asarray(x0, dtype=np.float64)
    if X0.ndim != 2 or X0.shape[0] < 1:
        raise ConfigError(f"x0 has shape {X0.shape}: expected (M, n) with M >= 1", field="x0")
    try:
        block_size = _checks.integer(block_size, "block_size", minimum=1)
        threads = _checks.integer(threads, "threads", minimum=1)
        retries = _checks.integer(retries, "retries", minimum=0, maximum=1000)
    except TypeError as err:
        raise ConfigError(str(err)) from None
    args = dict(arguments)
    plant, controller = args.pop("plant"), args.pop("controller")
    cfg = controller.to_config() if hasattr(controller, "to_config") else dict(controller)
    m = X0.shape[0]
    over = {k: np.asarray(v) for k, v in (args.pop("overrides", None) or {}).items()}
    T0 = args.pop("T0", None)
    t0 = None if T0 is None else np.asarray(T0, dtype=np.float64)
    payloads = []
    bounds = []
    for lo in range(0, m, block_size):
        hi = min(m, lo + block_size)
        bounds.append((lo, hi))
        payloads.append(
            {
                **args,
                "run": run,
                "lo": lo,
                "plant": take_runs(plant, lo, hi, m),
                "controller": cfg,
                "x0": X0[lo:hi],
                "T0": None if t0 is None else (t0[lo:hi] if t0.ndim else float(t0)),
                "overrides": {k: v[lo:hi] for k, v in over.items()} or None,
                "threads": threads,
                "progress": False,
            }
        )
    parts: list[Any] = [None] * len(payloads)
    try:
        digest = hashlib.sha256(pickle.dumps(payloads)).hexdigest()[:16]
        keys = [f"fxtc-simulate-many-{digest}-{j:06d}" for j in range(len(payloads))]
        futures = client.map(_run_slice, payloads, key=keys, retries=retries, pure=False)
    except KeyboardInterrupt:
        # Ctrl-C before the blocks were submitted: none finished. A task the scheduler
        # received is released with its future, which no one holds.
        complete = False
    else:
        complete = _gather(client, futures, parts)
    if not complete and missing is not None:
        for j, (lo, hi) in enumerate(bounds):
            if parts[j] is None:
                parts[j] = missing(lo, hi)
    frames = [p for p in parts if p is not None]
    if not frames:
        return pd.DataFrame(), False
    return pd.concat(frames, ignore_index=True), complete


def _gather(client: Any, futures: list[Any], parts: list[Any]) -> bool:
    """Fill ``parts`` with the results as the blocks finish; return whether all did.

    Ctrl-C, a lost scheduler (a connection error, or every task cancelled with it) end the
    wait with the blocks finished so far; the error of a block itself propagates.
    """
    from distributed import as_completed

    index = {f.key: j for j, f in enumerate(futures)}
    pending = set(futures)
    try:
        for fut in as_completed(futures):  # type: ignore[no-untyped-call, unused-ignore]
            try:
                parts[index[fut.key]] = fut.result()
            except BaseException as err:
                if getattr(fut, "status", None) == "error":
                    raise _BlockError(err) from err
                raise
            pending.discard(fut)
        return True
    except _BlockError as wrapped:
        raise wrapped.error from None
    except KeyboardInterrupt:
        _fetch_finished(futures, parts, pending)
        return False
    except _LOST:
        return False
    except BaseException as err:
        if not _cancelled(err):
            raise
        return False
    finally:
        if pending:
            with contextlib.suppress(Exception):  # a lost scheduler: nothing left to cancel
                client.cancel(list(pending))


#: Seconds that Ctrl-C leaves to fetch the blocks finished but not yet fetched.
_FETCH_SECONDS = 5.0


def _fetch_finished(futures: list[Any], parts: list[Any], pending: set[Any]) -> None:
    """Fetch the blocks that finished before Ctrl-C was handled (a second Ctrl-C stops it)."""
    deadline = time.monotonic() + _FETCH_SECONDS
    try:
        for j, fut in enumerate(futures):
            left = deadline - time.monotonic()
            if parts[j] is not None or getattr(fut, "status", None) != "finished" or left <= 0:
                continue
            with contextlib.suppress(Exception):
                parts[j] = fut.result(timeout=left)
                pending.discard(fut)
    except KeyboardInterrupt:
        return


class _BlockError(Exception):
    """Carries the error of a block's own task past the handlers of a lost connection."""

    def __init__(self, error: BaseException) -> None:
        super().__init__(str(error))
        self.error = error
