"""The ``fxtc claims`` command: :func:`add_subparser` and :func:`run`."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

from fxtc.claims.run import run_claims

__all__ = ["add_subparser", "run"]


def add_subparser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``claims`` command to an :mod:`argparse` sub-parser set.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The object returned by ``parser.add_subparsers()``.

    Returns
    -------
    argparse.ArgumentParser
        The new sub-parser (its ``func`` default is :func:`run`).
    """
    p: argparse.ArgumentParser = subparsers.add_parser(
        "claims",
        help="test the paper's claims: feasibility, fixed time, baselines, robustness",
        description=(
            "Write admissible.*, fixed_time.json (band diagnostic, common-start sweep, bound), "
            "pareto.*, robustness.* and claims.json into --out."
        ),
    )
    p.add_argument("--out", default="results", help="output directory (default: results)")
    p.add_argument(
        "--quick", action="store_true", help="small budgets and horizons (minutes -> seconds)"
    )
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``fxtc claims``.

    Parameters
    ----------
    args : argparse.Namespace
        ``out`` (str) and ``quick`` (bool).

    Returns
    -------
    int
        Exit code (0 on success, 1 on an error, reported on one line).
    """
    start = time.perf_counter()
    try:
        doc = run_claims(args.out, quick=bool(getattr(args, "quick", False)))
    except (OSError, ValueError, ArithmeticError) as err:
        print(f"fxtc claims: {type(err).__name__}: {err}", file=sys.stderr)
        return 1
    wall = time.perf_counter() - start
    print(f"fxtc claims: wrote {args.out} in {wall:.1f} s")
    for key, value in doc["headline"].items():
        print(f"  {key}: {value}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry: ``python -m fxtc.claims.cli --out DIR``.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit code.
    """
    parser = argparse.ArgumentParser(prog="fxtc")
    sub = parser.add_subparsers(dest="command", required=True)
    add_subparser(sub)
    args = parser.parse_args(["claims", *(argv if argv is not None else sys.argv[1:])])
    return int(args.func(args))


if __name__ == "__main__":
    raise SystemExit(main())
