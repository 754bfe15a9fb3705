"""Shard a sweep over a dask.distributed cluster.

One task is one block of runs (sized to a second or more, well above dask's per-task
overhead). Tasks are submitted with :meth:`distributed.Client.map`, one deterministic key per
block (``fxtc-montecarlo-<spec hash>-<block>``) and ``retries=spec.retries``. Each task gets
the sweep (a small picklable object, with its ``allow_code`` consent: a worker imports
nothing the file names without it) and builds its rows of the design (a Latin hypercube's
rows, drawn jointly, are sent with the task), and rebuilds the plant and the controller
inside the worker: nothing is scattered, so nothing is lost with a worker. If
a worker dies, the scheduler runs its blocks again elsewhere; the table comes back complete,
in run order and identical to a local run.

A task uses ``threads`` engine threads (default 1), so a worker with ``k`` slots
(``dask worker ADDRESS --nthreads k``) runs ``k`` blocks at a time, one thread per slot and
no more.

``dask[distributed]`` is an optional dependency (``pip install "fxtc[distributed]"``).
"""

from __future__ import annotations

import asyncio
import gc
import sys
import time
import urllib.parse
from collections.abc import Iterator, Sequence
from typing import Any

import pandas as pd  # type: ignore[import-untyped, unused-ignore]

from fxtc import _checks
from fxtc.errors import ConfigError, FxtcError
from fxtc.montecarlo.blocks import BlockFailure, BlockTimeout, block_rows, run_block
from fxtc.montecarlo.design import Design
from fxtc.montecarlo.spec import MonteCarloSpec

__all__ = [
    "CONNECT_TIMEOUT",
    "MAX_CONNECT_TIMEOUT",
    "PROTOCOLS",
    "SchedulerUnreachable",
    "block_key",
    "check_address",
    "check_timeout",
    "connect",
    "iter_blocks",
]

#: Default bound [s] on reaching a scheduler.
CONNECT_TIMEOUT = 10.0
#: Largest accepted bound [s] on reaching a scheduler.
MAX_CONNECT_TIMEOUT = 3600.0
#: Protocols of a scheduler address (``HOST:PORT`` alone means ``tcp://``).
PROTOCOLS = ("tcp", "tls")


class SchedulerUnreachable(FxtcError, ConnectionError):
    """No dask scheduler answered at the given address within the timeout."""


def check_address(address: object) -> tuple[str, int]:
    """Check a scheduler address without contacting it.

    Parameters
    ----------
    address : object
        ``tcp://HOST:PORT``, ``tls://HOST:PORT`` or ``HOST:PORT``.

    Returns
    -------
    tuple
        ``(host, port)``.

    Raises
    ------
    fxtc.errors.ConfigError
        An empty address, another protocol (``inproc://``, ``ucx://``, ...), or no host or
        port (``field = "scheduler"``).
    """
    shown = _checks.show(address)
    if not isinstance(address, str) or not address.strip():
        raise ConfigError(
            f"--scheduler = {shown}: expected tcp://HOST:PORT", field="scheduler", value=address
        )
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme not in PROTOCOLS:
        raise ConfigError(
            f"--scheduler = {shown}: protocol {scheme[:20]!r} is not supported "
            "(expected tcp://HOST:PORT or tls://HOST:PORT)",
            field="scheduler",
            value=address,
        )
    try:
        parts = urllib.parse.urlsplit(f"//{rest}")
        host, port = parts.hostname, parts.port
    except ValueError:
        host, port = None, None
    if not host or port is None or parts.path or parts.query or parts.fragment:
        raise ConfigError(
            f"--scheduler = {shown}: expected {scheme}://HOST:PORT",
            field="scheduler",
            value=address,
        )
    return host, port


def check_timeout(timeout: object, name: str = "--connect-timeout") -> float:
    """Return a connection timeout: a finite number of seconds in ``(0, 3600]``.

    Parameters
    ----------
    timeout : object
        The timeout asked for.
    name : str, optional
        The option, for the message.

    Returns
    -------
    float
        The timeout.

    Raises
    ------
    TypeError
        Not a real number.
    fxtc.errors.ConfigError
        Not finite, ``<= 0`` or above :data:`MAX_CONNECT_TIMEOUT` (``field`` names it).
    """
    value = _checks.positive(timeout, name)
    if value > MAX_CONNECT_TIMEOUT:
        raise _checks.fail(name, value, f"must be <= {MAX_CONNECT_TIMEOUT:g} s")
    return value


def _unreachable(address: str, timeout: float, err: BaseException) -> SchedulerUnreachable:
    text = str(err).splitlines()[0] if str(err) else ""
    return SchedulerUnreachable(
        f"cannot reach the dask scheduler at {address!r} within {timeout:g} s: "
        f"{type(err).__name__}: {text[:120]}".rstrip(": ")
    )


def _quiet(unraisable: Any) -> None:
    """Drop the errors of a half-built client's ``__del__`` (it was never connected)."""


def connect(address: str, timeout: float = CONNECT_TIMEOUT) -> Any:
    """Connect to a running dask scheduler.

    The address is checked first (:func:`check_address`), then one request (dask's
    ``identity``) tells within ``timeout`` whether a scheduler answers there; only then is
    a :class:`distributed.Client` made, with the time left. A failure is one
    :class:`SchedulerUnreachable`, after at most about ``timeout`` seconds.

    Parameters
    ----------
    address : str
        Scheduler address, e.g. ``tcp://10.0.0.5:8786``.
    timeout : float, optional
        Give up after this many seconds (default 10; at most 3600).

    Returns
    -------
    distributed.Client
        A client of that cluster.

    Raises
    ------
    fxtc.errors.ConfigError
        A malformed address or timeout (see :func:`check_address`, :func:`check_timeout`).
    SchedulerUnreachable
        If nothing answers within ``timeout``.
    ImportError
        If dask.distributed is not installed.
    """
    check_address(address)
    timeout = check_timeout(timeout)
    try:
        from distributed import Client
    except ImportError as err:  # pragma: no cover - the extra is in [dev]
        raise ImportError(
            'a dask scheduler needs dask.distributed: pip install "fxtc[distributed]"'
        ) from err
    start = time.monotonic()
    try:
        asyncio.run(asyncio.wait_for(_identify(address, timeout), timeout))
    except Exception as err:  # refused, timed out, not a scheduler, garbage bytes
        raise _unreachable(address, timeout, err) from None
    left = max(1.0, timeout - (time.monotonic() - start))
    hook = sys.unraisablehook
    sys.unraisablehook = _quiet
    try:
        return Client(address, timeout=left, set_as_default=False)  # type: ignore[no-untyped-call, unused-ignore]
    except Exception as err:
        raise _unreachable(address, timeout, err) from None
    finally:
        gc.collect()  # a half-built client's __del__ runs now, under the quiet hook
        sys.unraisablehook = hook


async def _identify(address: str, timeout: float) -> None:
    """Ask ``address`` who it is (dask's ``identity``); raise unless a scheduler answers."""
    from distributed.comm.core import connect as open_comm

    comm = await open_comm(address, timeout=timeout)  # type: ignore[no-untyped-call, unused-ignore]
    try:
        await comm.write({"op": "identity", "reply": True})
        reply = await comm.read()
    finally:
        comm.abort()
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        kind = reply.get("type") if isinstance(reply, dict) else type(reply).__name__
        raise ConnectionError(f"not a dask scheduler (it answers as {str(kind)[:40]!r})")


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
    spec: MonteCarloSpec, rows: pd.DataFrame | None, block: int, threads: int
) -> pd.DataFrame | BlockFailure:
    """Run one block in a worker (a timeout is an outcome, not an error to retry).

    ``rows`` is ``None`` when the worker can build the block's rows itself (every design
    but a Latin hypercube, see :class:`fxtc.montecarlo.design.Design`).
    """
    try:
        if rows is None:
            rows = Design(spec, warn=False).rows(block)
        return run_block(spec, rows, block=block, threads=threads)
    except BlockTimeout as err:
        return BlockFailure(block, str(err))


def iter_blocks(
    client: Any,
    spec: MonteCarloSpec,
    design: Any,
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
    design : pandas.DataFrame or fxtc.montecarlo.design.Design
        Output of :func:`fxtc.montecarlo.sample_design`, or the lazy design (then every
        task but those of a Latin hypercube builds its own rows in the worker).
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
    joint = isinstance(design, pd.DataFrame) or getattr(design, "joint", True)
    futures = client.map(
        _task,
        [spec] * len(todo),
        [block_rows(spec, design, b) if joint else None for b in todo],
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
