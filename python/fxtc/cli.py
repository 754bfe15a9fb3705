"""Command-line interface: ``fxtc reproduce``, ``simulate``, ``montecarlo``, ``claims``.

``fxtc reproduce [--out DIR] [--t-end T] [--jobs N] [--controller {compiled,reference}]
[--rest-start] [--no-figures] [--save-data] [--extras | --no-extras] [--mc-samples N]``
runs the paper's cases (``--rest-start`` adds the electromechanical start at rest), then
(unless ``--no-extras``) the comparison with the baselines (``baselines.md``) and the
fixed-time check (``fixed_time.md``, ``fixed_time.json``, ``fixed_time.png``), see
:mod:`fxtc.study`.

``fxtc simulate SCENARIO.toml [--out DIR] [--controller ...] [--csv] [--no-figures]
[--allow-code]`` runs one case described by a scenario file (see
``examples/scenario_example_a.toml`` and :func:`fxtc.scenario.load_scenario`) and writes its
figures, ``{name}.npz`` (and ``{name}.csv`` with ``--csv``) and ``metrics.json``, each one
atomically (a failed write leaves the previous file or none). Interrupted with Ctrl-C, it
writes the samples computed so far. A scenario that names code to import (a reference of
``type = "python"``) is refused unless ``--allow-code`` is given.

``fxtc montecarlo SPEC.toml [--out DIR] [--threads N] [--scheduler ADDRESS] [--resume]
[--overwrite] [--no-figures] [--no-progress] [--allow-code]`` runs a sweep file on local
threads or on a dask scheduler (:mod:`fxtc.montecarlo.cli`). ``fxtc claims [--out DIR]
[--quick]`` runs the studies of the paper's claims: feasibility, the band-width fixed-time
diagnostic, the tuned baselines and robustness (:mod:`fxtc.claims.cli`), beside the files
of ``fxtc reproduce``. ``fxtc tune SPEC.toml [--out DIR]`` searches gains from requirements
(:mod:`fxtc.tune.spec`); ``fxtc benchmark SPEC.toml [--out DIR] [--trials N]`` searches
every controller family alike and reports the fronts on held-out scenarios
(:mod:`fxtc.tune.benchmark`).

Exit status (:data:`EXIT_CODES`): 0 on success; 1 if a case reports a violation (a run
stopped early by a barrier violation or another error, or a state constraint was
exceeded), a block of ``fxtc montecarlo`` failed or two or more of its runs failed with the
same plant error (one line with the count), a study of ``fxtc claims`` failed or a search
of ``fxtc tune`` or ``fxtc benchmark`` found no configuration meeting the requirements; 2
on a user error (invalid arguments, configuration, scenario or sweep file, an output that
cannot be written, a run too large for the memory, an unreachable scheduler), reported on
one line ``fxtc: error: ...`` (size options are checked before anything is allocated:
``--mc-samples`` is at most :data:`MAX_MC_SAMPLES`, ``--jobs`` at most four per core); 130
on Ctrl-C; 3 on an internal error (one line; set
``FXTC_TRACEBACK=1`` to see the traceback). ``fxtc --version`` prints the version.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import traceback
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import fxtc
from fxtc import _checks
from fxtc._atomic import write_text, write_with
from fxtc.case import CONTROLLERS, Case, metrics_row
from fxtc.claims import cli as claims_cli
from fxtc.errors import ConfigError, FxtcError
from fxtc.montecarlo import cli as montecarlo_cli
from fxtc.plotting import save_figures
from fxtc.scenario import load_scenario
from fxtc.simulation import SimulationResult, simulate
from fxtc.study.cases import MC_SAMPLES
from fxtc.study.report import format_metrics_table
from fxtc.study.run import output_directory, reproduce
from fxtc.tune import benchmark_spec as benchmark_cli
from fxtc.tune import spec as tune_cli

__all__ = ["EXIT_CODES", "MAX_MC_SAMPLES", "build_parser", "main"]

#: Exit status of the ``fxtc`` command by outcome.
EXIT_CODES = {"ok": 0, "violation": 1, "error": 2, "internal": 3, "interrupted": 130}

#: Largest ``--mc-samples`` of ``fxtc reproduce`` (initial states per mode).
MAX_MC_SAMPLES = 1_000_000

#: Exceptions that are the user's input, reported on one line with exit status 2.
_USER_ERRORS = (FxtcError, TypeError, ValueError, OSError, MemoryError)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, ``fxtc: error: ...``, exit 2."""

    def error(self, message: str) -> NoReturn:
        print(f"fxtc: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_CODES["error"])


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser of the ``fxtc`` command.

    Returns
    -------
    argparse.ArgumentParser
        Parser with ``--version`` and the ``reproduce``, ``simulate``, ``montecarlo`` and
        ``claims`` sub-commands.
    """
    parser = _Parser(
        prog="fxtc",
        description="Neuroadaptive fixed-time control with actuator faults: simulations.",
        allow_abbrev=False,
    )
    parser.add_argument("--version", action="version", version=f"fxtc {fxtc.__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    rep = sub.add_parser(
        "reproduce",
        help="run the paper's simulation study",
        epilog="The studies of the paper's claims: --claims here, or fxtc claims --out DIR.",
        allow_abbrev=False,
    )
    rep.add_argument("--out", default="results", help="output directory (default: results)")
    rep.add_argument("--t-end", type=float, default=None, help="final time of every case [s]")
    rep.add_argument("--jobs", type=int, default=None, help="worker processes (default: CPUs)")
    rep.add_argument(
        "--controller",
        choices=CONTROLLERS,
        default="compiled",
        help="controller implementation (default: compiled)",
    )
    rep.add_argument(
        "--rest-start",
        action="store_true",
        help="add the electromechanical cases started at rest, x(0) = 0",
    )
    rep.add_argument("--no-figures", action="store_true", help="do not write PNG figures")
    rep.add_argument("--save-data", action="store_true", help="write each case's .npz")
    rep.add_argument(
        "--extras",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="run the baseline comparison, the Monte Carlo and the fixed-time check "
        "(default: --extras)",
    )
    rep.add_argument(
        "--claims",
        action="store_true",
        help="then run the studies of the paper's claims into the same directory "
        "(as fxtc claims --out DIR; minutes, not seconds)",
    )
    rep.add_argument(
        "--mc-samples",
        type=int,
        default=MC_SAMPLES,
        help=f"initial states per mode of the Monte Carlo (default {MC_SAMPLES}; 0 skips it)",
    )

    sim = sub.add_parser("simulate", help="run one scenario file", allow_abbrev=False)
    sim.add_argument("scenario", type=Path, help="scenario file (.toml or .json)")
    sim.add_argument("--out", default=None, help="output directory (default: out/NAME)")
    sim.add_argument(
        "--controller",
        choices=CONTROLLERS,
        default="compiled",
        help="controller implementation (default: compiled)",
    )
    sim.add_argument("--csv", action="store_true", help="also write the signals as CSV")
    sim.add_argument("--no-figures", action="store_true", help="do not write PNG figures")
    sim.add_argument(
        "--allow-code",
        action="store_true",
        help="let the scenario file name Python code to import and call (a reference of "
        'type = "python"); without it such a file is refused before any import',
    )
    sim.set_defaults(func=_simulate)
    rep.set_defaults(func=_reproduce)
    extras = ((montecarlo_cli, _montecarlo), (claims_cli, _claims), (tune_cli, _tune))
    for extra, func in (*extras, (benchmark_cli, _benchmark)):
        added = extra.add_subparser(sub)
        added.allow_abbrev = False
        added.set_defaults(func=func)
    return parser


def _write_outputs(
    case: Case, result: SimulationResult, out: Path, args: argparse.Namespace
) -> dict[str, Any]:
    """Write the files of ``fxtc simulate`` (each one atomically); return the metrics row.

    The data files come first and ``metrics.json`` last, so a ``metrics.json`` is never left
    beside a missing or partial ``.npz``.
    """
    row = metrics_row(case, result.metrics())
    text = json.dumps({"cases": [row]}, indent=2, allow_nan=False) + "\n"
    write_with(out / f"{case.name}.npz", result.save_npz)
    if args.csv:
        write_with(out / f"{case.name}.csv", result.save_csv)
    write_text(out / "metrics.json", text)
    if not args.no_figures:
        if len(result):
            save_figures(result, out, prefix=f"{case.name}_", title=case.name)
        else:
            print("fxtc: no sample was recorded: no figure written", file=sys.stderr)
    return row


def _out_option(out: str | None) -> None:
    """Refuse an empty ``--out`` (it would name the current directory)."""
    if out is not None and not out.strip():
        raise ConfigError("--out = '': must name a directory", field="out")


def _simulate(args: argparse.Namespace) -> int:
    _out_option(args.out)
    case = load_scenario(args.scenario, allow_code=args.allow_code)
    plant, ctrl, reference = case.build(args.controller)
    out = output_directory(args.out if args.out is not None else Path("out") / case.name)
    try:
        result = simulate(
            plant, ctrl, case.x0, case.t_end, case.dt, reference, substeps=case.substeps
        )
    except KeyboardInterrupt as exc:
        partial = getattr(exc, "partial", None)
        if isinstance(partial, SimulationResult):
            partial.info["name"] = case.name
            _write_outputs(case, partial, out, args)
            print(f"fxtc: interrupted: {len(partial)} samples written to {out}", file=sys.stderr)
        raise
    result.info["name"] = case.name
    row = _write_outputs(case, result, out, args)
    print(format_metrics_table([row], [case]))
    if result.violation is not None:
        v = result.violation
        print(f"run stopped at t = {v.time:g} s (sample {v.k}): {v.error}", file=sys.stderr)
    return EXIT_CODES["violation"] if row["violation"] else EXIT_CODES["ok"]


def _reproduce(args: argparse.Namespace) -> int:
    _out_option(args.out)
    _checks.integer(args.mc_samples, "mc_samples", minimum=0, maximum=MAX_MC_SAMPLES)
    if args.jobs is not None:
        cores = os.cpu_count() or 1
        _checks.integer(args.jobs, "jobs", minimum=1, maximum=_checks.THREADS_PER_CORE * cores)
    rows = reproduce(
        out_dir=args.out,
        t_end=args.t_end,
        jobs=args.jobs,
        controller=args.controller,
        extra=args.rest_start,
        figures=not args.no_figures,
        save_data=args.save_data,
        extras=args.extras,
        mc_samples=args.mc_samples,
    )
    violated = any(r["violation"] for r in rows)
    if args.claims and claims_cli.run(argparse.Namespace(out=args.out, quick=False)) != 0:
        return EXIT_CODES["violation"]
    return EXIT_CODES["violation"] if violated else EXIT_CODES["ok"]


def _montecarlo(args: argparse.Namespace) -> int:
    return int(montecarlo_cli.run(args))


def _claims(args: argparse.Namespace) -> int:
    _out_option(args.out)
    output_directory(args.out)  # an unusable --out is a user error (exit 2)
    return EXIT_CODES["ok"] if claims_cli.run(args) == 0 else EXIT_CODES["violation"]


def _tune(args: argparse.Namespace) -> int:
    _out_option(args.out)
    output_directory(args.out)  # an unusable --out is a user error (exit 2)
    return EXIT_CODES["ok"] if tune_cli.run(args) == 0 else EXIT_CODES["violation"]


def _benchmark(args: argparse.Namespace) -> int:
    _out_option(args.out)
    output_directory(args.out)  # an unusable --out is a user error (exit 2)
    return EXIT_CODES["ok"] if benchmark_cli.run(args) == 0 else EXIT_CODES["violation"]


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: Any = None,
    line: str | None = None,
) -> None:
    """Print a warning as one line, ``fxtc: warning: ...``."""
    print(f"fxtc: warning: {_one_line(message)}", file=sys.stderr)


def _one_line(err: BaseException | str) -> str:
    text = " ".join(str(err).split()) or type(err).__name__
    return text if len(text) <= 300 else text[:297] + "..."


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``fxtc`` command.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0 success, 1 a violation, 2 a user error, 3 an internal error, 130
        interrupted (see :data:`EXIT_CODES`).
    """
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help, --version and usage errors
        return int(exc.code or 0) if not isinstance(exc.code, str) else EXIT_CODES["error"]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default")
            warnings.showwarning = _show_warning
            return int(args.func(args))
    except KeyboardInterrupt:
        print("fxtc: interrupted", file=sys.stderr)
        return EXIT_CODES["interrupted"]
    except MemoryError as err:
        print(f"fxtc: error: out of memory ({_one_line(err)})", file=sys.stderr)
        return EXIT_CODES["error"]
    except _USER_ERRORS as err:
        print(f"fxtc: error: {_one_line(err)}", file=sys.stderr)
        return EXIT_CODES["error"]
    except Exception as err:
        if os.environ.get("FXTC_TRACEBACK"):
            traceback.print_exc()
        print(
            f"fxtc: internal error: {type(err).__name__}: {_one_line(err)}"
            " (set FXTC_TRACEBACK=1 for the traceback)",
            file=sys.stderr,
        )
        return EXIT_CODES["internal"]


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
