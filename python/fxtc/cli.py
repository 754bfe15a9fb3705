"""Command-line interface: ``fxtc reproduce`` and ``fxtc simulate``.

``fxtc reproduce [--out DIR] [--t-end T] [--jobs N] [--controller {compiled,reference}]
[--extra] [--no-figures] [--save-data] [--no-extras] [--mc-samples N]`` runs the paper's
cases, then (unless ``--no-extras``) the comparison with the baselines (``baselines.md``) and
the fixed-time check (``fixed_time.md``, ``fixed_time.json``, ``fixed_time.png``), see
:mod:`fxtc.reproduce`.

``fxtc simulate SCENARIO.toml [--out DIR] [--controller ...] [--csv]`` runs one case described
by a scenario file (see ``examples/scenario_example_a.toml`` and
:func:`fxtc.config.load_scenario`) and writes its figures, ``metrics.json`` and
``{name}.npz`` (and ``{name}.csv`` with ``--csv``).

Exit status: 0 on success, 1 if a case reports a violation (a run stopped early by a barrier
violation or another controller error, or a state constraint was exceeded), 2 on invalid
arguments or configuration.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from fxtc.errors import ConfigError

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser of the ``fxtc`` command.

    Returns
    -------
    argparse.ArgumentParser
        Parser with the ``reproduce`` and ``simulate`` sub-commands.
    """
    parser = argparse.ArgumentParser(
        prog="fxtc",
        description="Neuroadaptive fixed-time control with actuator faults: simulations.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    rep = sub.add_parser("reproduce", help="run the paper's simulation study")
    rep.add_argument("--out", default="results", help="output directory (default: results)")
    rep.add_argument("--t-end", type=float, default=None, help="final time of every case [s]")
    rep.add_argument("--jobs", type=int, default=None, help="worker processes (default: CPUs)")
    rep.add_argument(
        "--controller",
        choices=("compiled", "reference"),
        default="compiled",
        help="controller implementation (default: compiled)",
    )
    rep.add_argument("--extra", action="store_true", help="add the motor start at rest")
    rep.add_argument("--no-figures", action="store_true", help="do not write PNG figures")
    rep.add_argument("--save-data", action="store_true", help="write each case's .npz")
    rep.add_argument(
        "--no-extras",
        action="store_true",
        help="skip the baseline comparison, the Monte Carlo and the fixed-time check",
    )
    rep.add_argument(
        "--mc-samples",
        type=int,
        default=None,
        help="initial states per mode of the Monte Carlo (default 200; 0 skips it)",
    )

    sim = sub.add_parser("simulate", help="run one scenario file")
    sim.add_argument("scenario", type=Path, help="scenario file (.toml or .json)")
    sim.add_argument("--out", default=None, help="output directory (default: out/NAME)")
    sim.add_argument(
        "--controller",
        choices=("compiled", "reference"),
        default="compiled",
        help="controller implementation (default: compiled)",
    )
    sim.add_argument("--csv", action="store_true", help="also write the signals as CSV")
    sim.add_argument("--no-figures", action="store_true", help="do not write PNG figures")
    return parser


def _simulate(args: argparse.Namespace) -> int:
    from fxtc.config import load_scenario
    from fxtc.plotting import save_figures
    from fxtc.reproduce import Case, controller_class, format_metrics_table, metrics_row
    from fxtc.simulation import simulate

    scn = load_scenario(args.scenario)
    cls = controller_class(args.controller)
    ctrl = cls.from_config(scn.controller)
    result = simulate(
        scn.plant, ctrl, scn.x0, scn.t_end, scn.dt, scn.reference, substeps=scn.substeps
    )
    result.info["name"] = scn.name
    case = Case(
        name=scn.name,
        example=scn.example,
        fault=scn.fault,
        mode=scn.controller["mode"],
        dt=scn.dt,
        T0=scn.T0,
        t_end=scn.t_end,
        x0=scn.x0,
        nu=getattr(getattr(getattr(scn.plant, "fault", None), "profile", None), "nu", None),
    )
    row = metrics_row(case, result.metrics())
    out = Path(args.out) if args.out is not None else Path("out") / scn.name
    out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").write_text(
        json.dumps({"cases": [row]}, indent=2, allow_nan=False) + "\n", encoding="utf-8"
    )
    result.save_npz(out / f"{scn.name}.npz")
    if args.csv:
        result.save_csv(out / f"{scn.name}.csv")
    if not args.no_figures:
        save_figures(result, out, prefix=f"{scn.name}_", title=scn.name)
    print(format_metrics_table([row], [case]))
    if result.violation is not None:
        v = result.violation
        print(f"run stopped at t = {v.time:g} s (sample {v.k}): {v.error}", file=sys.stderr)
    return 1 if row["violation"] else 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``fxtc`` command.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status (0 success, 1 a run stopped early, 2 invalid input).
    """
    args = build_parser().parse_args(argv)
    try:
        if args.command == "reproduce":
            from fxtc.reproduce import MC_SAMPLES, reproduce

            rows = reproduce(
                out_dir=args.out,
                t_end=args.t_end,
                jobs=args.jobs,
                controller=args.controller,
                extra=args.extra,
                figures=not args.no_figures,
                save_data=args.save_data,
                extras=not args.no_extras,
                mc_samples=MC_SAMPLES if args.mc_samples is None else args.mc_samples,
            )
            return 1 if any(r["violation"] for r in rows) else 0
        return _simulate(args)
    except ConfigError as err:
        print(f"fxtc: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
