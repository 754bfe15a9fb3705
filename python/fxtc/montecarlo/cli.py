"""The ``fxtc montecarlo`` sub-command.

``fxtc montecarlo SPEC.toml [--out DIR] [--threads N] [--scheduler ADDRESS] [--resume]
[--overwrite] [--no-figures] [--allow-code]`` runs the sweep of a sweep file (see
:mod:`fxtc.montecarlo.spec` and ``examples/montecarlo_example_a.toml``) and writes into
``DIR`` (default ``out/montecarlo/NAME``): the finished blocks as they complete
(``blocks/``), the table ``runs.parquet`` and ``runs.csv`` (one row per run, in run order),
``summary.md``, ``settling_times.png``, ``starts.png`` and ``margins.png``, and
``manifest.json`` (spec hash and status).

Without ``--scheduler`` the runs stay in this process, on ``--threads`` threads (default:
one per core), one block per thread. With ``--scheduler ADDRESS`` the blocks run on the
workers of that dask scheduler, one block per worker slot. The table is the same either
way, to the last bit.

Every option is checked before anything is written: ``--threads`` is capped at
:data:`fxtc._checks.THREADS_PER_CORE` per core and at the blocks, ``--scheduler``
is ``tcp://HOST:PORT`` or ``tls://HOST:PORT``, ``--connect-timeout`` is finite, ``> 0`` and at
most an hour, ``--out`` is not empty. A sweep file that names code to import (a reference
of ``type = "python"``) is refused unless ``--allow-code`` is given.

Exit status: 0 when the sweep is complete (or stopped by its stop rule), 1 if a block failed
or two or more runs failed with the same plant error (one line gives the count and the
error), 2 on invalid input (the sweep file, the options, an ``--out`` that holds another sweep, an
unreachable scheduler), 130 on Ctrl-C (the finished blocks are saved, marked incomplete).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fxtc import _checks
from fxtc.errors import ConfigError
from fxtc.montecarlo.distributed import (
    SchedulerUnreachable,
    check_address,
    check_timeout,
    connect,
)
from fxtc.montecarlo.report import write_report
from fxtc.montecarlo.runner import SweepFailed, run_sweep
from fxtc.montecarlo.spec import MonteCarloSpec, load_spec
from fxtc.montecarlo.store import BlockStore, write_table

__all__ = ["add_subparser", "build_parser", "main", "run"]

_PROG = "fxtc montecarlo"


def _configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("spec", type=Path, help="sweep file (.toml or .json)")
    parser.add_argument(
        "--out", default=None, help="output directory (default: out/montecarlo/NAME)"
    )
    parser.add_argument(
        "--threads",
        type=int,
        default=None,
        help="local threads (default: one per core); with --scheduler: threads per task (1)",
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on this dask scheduler (tcp://host:8786)",
    )
    parser.add_argument(
        "--connect-timeout",
        type=float,
        default=10.0,
        metavar="S",
        help="give up reaching the scheduler after S seconds (default 10)",
    )
    parser.add_argument("--resume", action="store_true", help="keep the finished blocks in --out")
    parser.add_argument(
        "--overwrite", action="store_true", help="delete a previous sweep in --out first"
    )
    parser.add_argument("--no-figures", action="store_true", help="do not write PNG figures")
    parser.add_argument(
        "--allow-code",
        action="store_true",
        help="let the sweep file name Python code to import and call (a reference of "
        'type = "python"); without it such a file is refused before any import',
    )
    parser.add_argument(
        "--no-progress", action="store_true", help="no progress bar (default: on a terminal)"
    )


def add_subparser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``montecarlo`` sub-command to the ``fxtc`` parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-commands of the ``fxtc`` parser (``parser.add_subparsers()``).

    Returns
    -------
    argparse.ArgumentParser
        The sub-parser (its ``func`` default is :func:`run`).
    """
    sub: argparse.ArgumentParser = subparsers.add_parser(
        "montecarlo", help="run a Monte Carlo sweep or a grid of runs"
    )
    _configure(sub)
    sub.set_defaults(func=run)
    return sub


def build_parser() -> argparse.ArgumentParser:
    """Build a stand-alone parser of the sub-command.

    Returns
    -------
    argparse.ArgumentParser
        Parser of ``fxtc montecarlo`` arguments.
    """
    parser = argparse.ArgumentParser(prog=_PROG, description="Monte Carlo sweeps of fxtc")
    _configure(parser)
    return parser


def _error(message: str) -> int:
    print(f"{_PROG}: error: {message.splitlines()[0] if message else message}", file=sys.stderr)
    return 2


def _options(args: argparse.Namespace) -> tuple[MonteCarloSpec, Path, int | None]:
    """Check every option and read the sweep file; nothing is written or allocated yet."""
    if args.resume and args.overwrite:
        raise ConfigError("--resume and --overwrite exclude each other", field="resume")
    if args.out is not None and not str(args.out).strip():
        raise ConfigError("--out = '': must name a directory", field="out")
    if args.threads is not None:
        _checks.thread_count(args.threads, "--threads", 1)  # the bound, before the file
    if args.scheduler is not None:
        check_address(args.scheduler)
        check_timeout(args.connect_timeout)
    spec = load_spec(args.spec, allow_code=args.allow_code)
    threads = args.threads
    if threads is not None:
        runs = spec.block_size if args.scheduler is not None else spec.n_blocks
        threads = _checks.thread_count(threads, "--threads", runs)
    out = (
        Path(args.out)
        if args.out is not None
        else Path("out") / "montecarlo" / spec.scenario().name
    )
    return spec, out, threads


def run(args: argparse.Namespace) -> int:
    """Run the sub-command.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (see :func:`add_subparser`).

    Returns
    -------
    int
        Exit status (0 complete, 1 a block failed or runs failed alike, 2 invalid input,
        130 Ctrl-C).
    """
    client = None
    try:
        spec, out, threads = _options(args)
        if args.scheduler is not None:
            client = connect(args.scheduler, timeout=args.connect_timeout)
        store = BlockStore(out, spec, resume=args.resume, overwrite=args.overwrite)
        done = store.load() if args.resume else {}
    except (ConfigError, SchedulerUnreachable, TypeError) as err:
        if client is not None:
            client.close()
        return _error(str(err))
    except KeyboardInterrupt:
        if client is not None:
            client.close()
        return 130

    failure = None
    try:
        try:
            result = run_sweep(
                spec,
                threads=threads,
                client=client,
                progress=False if args.no_progress else None,
                done=done,
                on_block=store.write_block,
                on_failure=store.record_failure,
                warn=False,  # one line below instead of a warning
            )
        except SweepFailed as err:
            result = err.result
            failure = str(err)
        status = result.status
        write_table(result.table, out, spec, status)
        store.write_manifest(
            status, runs=len(result.table), interrupted=result.interrupted, stopped=result.stopped
        )
        write_report(result, out, figures=not args.no_figures)
    except BaseException as err:
        store.fail(err)
        raise
    finally:
        if client is not None:
            client.close()
    print(
        f"{_PROG}: {status}: {len(result.table)} of {spec.n_runs} runs in "
        f"{result.elapsed:.2f} s -> {out}",
        file=sys.stderr,
    )
    if result.interrupted:
        print(f"{_PROG}: interrupted: partial table saved, marked incomplete", file=sys.stderr)
        return 130
    code = 0
    if failure is not None or result.failed:
        for b, msg in sorted(result.failed.items()):
            print(f"{_PROG}: block {b}: {msg}", file=sys.stderr)
        code = 1
    if result.run_failure is not None:
        print(f"{_PROG}: {result.run_failure}", file=sys.stderr)
        code = 1
    return code


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the sub-command on its own (``python -m fxtc.montecarlo.cli``).

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments after ``montecarlo`` (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status.
    """
    return run(build_parser().parse_args(argv))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
