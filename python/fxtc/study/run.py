"""Running the study: one case, the pool of workers, and ``fxtc reproduce``.

:func:`reproduce` runs every case of :mod:`fxtc.study.cases` (and, with ``extras``, the
baselines, the Monte Carlo and the fixed-time sweep) in one pool of worker processes, the
most expensive first, and writes::

    metrics.json  {"meta": {"package_version", "git_commit", "dt": {name: s},
                            "units": {example: {...}}, "metrics": {key: definition},
                            "sampling"},
                   "cases": [{"name", "example": "A" | "electromechanical",
                   "fault": "incipient" | "abrupt", "mode", "dt", "T0",
                   "t_c": {"0.05": s, "0.02": s, "0.01": s} (null = never),
                   "max_abs_z1", "max_abs_z1_1s_to_fault", "max_abs_z1_after_fault",
                   "u_min", "u_max", "state_margin": [...], "barrier_margin": [...],
                   "violation": bool, "finite": bool}, ...]}
    cases.json    the cases (:class:`fxtc.case.Case` as dicts)
    table1.md     the paper's Table I (its printed rows labelled as such, every column
                  defined) next to ours, and the full metric table
    README.md     what each file is, and the one extra command, ``fxtc claims``
    {name}_*.png  the figures of :mod:`fxtc.plotting` (unless ``figures=False``)

and, with ``extras``, ``baselines.md``, ``baselines.json``, ``fixed_time.md``,
``fixed_time.json`` and ``fixed_time.png``. The Monte Carlo and the law's fixed-time sweep
run ``t_end`` (20 s) through the ensemble engine (:mod:`fxtc.study.engine`), whatever
``controller`` says; the cases and the baselines run through :func:`fxtc.simulate`.
The claims studies (:mod:`fxtc.claims`) are one more command, ``fxtc claims --out DIR``,
that adds its files to the same directory.
"""

from __future__ import annotations

import json
import os
import shlex
import sys
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import IO, Any

from fxtc import _checks, analysis
from fxtc._atomic import write_text, write_with
from fxtc.analysis.runs import worker_pool
from fxtc.case import CONTROLLERS, Case, json_safe, metrics_row
from fxtc.claims.report import metrics_meta
from fxtc.errors import ConfigError
from fxtc.plotting import save_figures
from fxtc.simulation import simulate
from fxtc.study import cases as plan
from fxtc.study import engine
from fxtc.study.report import (
    fmt,
    fmt_time,
    format_baselines,
    format_fixed_time,
    format_readme,
    format_table1,
    window,
)

__all__ = ["CLAIMS_COMMAND", "MAX_T_END", "output_directory", "reproduce", "run_case"]

#: Longest horizon of :func:`reproduce` [s] (a day of simulated time).
MAX_T_END = 86400.0

#: The one extra command of the study: the claims studies (:mod:`fxtc.claims`).
CLAIMS_COMMAND = "fxtc claims --out {out}"


def run_case(
    case: Case,
    out_dir: str | Path | None = None,
    controller: str = "compiled",
    figures: bool = True,
    save_data: bool = False,
) -> dict[str, Any]:
    """Simulate one case, optionally write its figures and data, and return its metrics.

    Parameters
    ----------
    case : fxtc.case.Case
        The case (the law or a baseline).
    out_dir : str or pathlib.Path, optional
        Directory for ``{name}_*.png`` (and ``{name}.npz``); nothing is written if ``None``.
    controller : {"compiled", "reference"}, optional
        :class:`fxtc.Controller` or :class:`fxtc.reference.ReferenceController` (the law
        only).
    figures : bool, optional
        Write the PNG figures (skipped for a run without samples).
    save_data : bool, optional
        Write the recorded signals to ``{name}.npz``.

    Returns
    -------
    dict
        ``{"row": metrics.json entry, "seconds": simulation wall time,
        "plot_seconds": figure wall time, "violation": str or None}``.
    """
    plant, ctrl, reference = case.build(controller)
    start = time.perf_counter()
    result = simulate(
        plant, ctrl, case.x0, case.t_end, case.dt, reference, substeps=case.substeps, progress=False
    )
    seconds = time.perf_counter() - start
    result.info["name"] = case.name
    row = metrics_row(case, result.metrics())
    plot_seconds = 0.0
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        if figures and len(result):
            start = time.perf_counter()
            save_figures(result, out, prefix=f"{case.name}_", title=f"{case.label}, {case.mode}")
            plot_seconds = time.perf_counter() - start
        if save_data:
            result.save_npz(out / f"{case.name}.npz")
    return {
        "row": row,
        "seconds": seconds,
        "plot_seconds": plot_seconds,
        "violation": None if result.violation is None else str(result.violation.error),
    }


def _baseline_case(case: Case) -> dict[str, Any]:
    """Run a baseline case compiled, or through :func:`run_case` if it stopped early."""
    return engine.baseline_case(case) or run_case(case)


@dataclass(frozen=True)
class _Task:
    """One unit of work for the worker pool."""

    cost: float
    key: tuple[Any, ...]
    fn: Any
    args: tuple[Any, ...]


def _chunks(items: Sequence[Any], count: int) -> list[list[Any]]:
    """Split into ``count`` contiguous, nearly equal, non-empty chunks."""
    count = max(1, min(count, len(items)))
    size, rest = divmod(len(items), count)
    out, pos = [], 0
    for j in range(count):
        step = size + (1 if j < rest else 0)
        out.append(list(items[pos : pos + step]))
        pos += step
    return out


def _extras_tasks(
    horizon: float, mc_samples: int, threads: int | None
) -> tuple[list[_Task], list[Case], dict[str, list[dict[str, Any]]]]:
    """Build the tasks of the extras; return them, the baseline cases and the FT starts."""
    tasks: list[_Task] = []
    bcases = plan.baseline_cases(horizon)
    for j, bc in enumerate(bcases):
        tasks.append(_Task(bc.samples * 5e-6, ("baseline", j), _baseline_case, (bc,)))
    if mc_samples > 0:
        steps = round(horizon / plan.MC_DT) + 1
        starts = analysis.sample_box(mc_samples, plan.MC_BOX, seed=0).tolist()
        for mode in ("paper", "compensated"):
            args = (mode, starts, horizon, threads)
            cost = mc_samples * steps * 2.9e-7
            tasks.append(_Task(cost, ("mc", mode), engine.monte_carlo, args))
    ft_starts: dict[str, list[dict[str, Any]]] = {}
    for name in plan.FT_CONTROLLERS:
        # The starts depend on the configuration only: the compiled law finds them.
        starts = analysis.fixed_time_starts(
            plan.extras_factory(name), plan.FT_LEVELS, dt=plan.FT_DT
        )
        ft_starts[name] = starts
        x0s = [s["x0"] for s in starts]
        if name in ("paper", "compensated"):
            cost = len(x0s) * (round(horizon / plan.FT_DT) + 1) * 3.2e-7
            task = _Task(cost, ("ft", name), engine.law_sweep, (name, x0s, horizon, threads))
        else:
            gains = plan.baseline_gains(name)
            cost = len(x0s) * (round(horizon / plan.FT_DT) + 1) * 1e-7
            sweep = (name, gains, x0s, horizon, threads)
            task = _Task(cost, ("ft", name), engine.baseline_sweep, sweep)
        tasks.append(task)
    return tasks, bcases, ft_starts


def reproduce(
    out_dir: str | Path = "results",
    t_end: float | None = None,
    jobs: int | None = None,
    controller: str = "compiled",
    extra: bool = False,
    figures: bool = True,
    save_data: bool = False,
    stream: IO[str] | None = None,
    extras: bool = True,
    mc_samples: int = plan.MC_SAMPLES,
) -> list[dict[str, Any]]:
    """Run every case, write figures, ``metrics.json`` and ``table1.md``, print the table.

    With ``extras`` (the default) it also compares the law with the baselines of
    :mod:`fxtc.baselines` (``baselines.md``, ``baselines.json``) and checks the fixed-time
    claim with :mod:`fxtc.analysis` (``fixed_time.md``, ``fixed_time.json`` and, with
    ``figures``, ``fixed_time.png``): a Monte Carlo over ``x(0)`` (``mc_samples`` per
    mode, :data:`fxtc.study.cases.MC_DT`) and the sweep of ``z_1(0)`` toward the barrier
    (:data:`fxtc.study.cases.FT_DT`). Every run lasts ``t_end`` and goes through the
    ensemble engine (the law's and the BLF baseline's). Every task shares one pool of
    worker processes.

    Parameters
    ----------
    out_dir : str or pathlib.Path, optional
        Output directory (created if missing).
    t_end : float, optional
        Final time of every case [s]; default 20 (as in the paper).
    jobs : int, optional
        Worker processes; default ``min(cpu_count, number of tasks)``. ``1`` runs in this
        process.
    controller : {"compiled", "reference"}, optional
        Controller implementation.
    extra : bool, optional
        Add the electromechanical start at rest (an extra *case*; unrelated to
        ``extras``).
    figures : bool, optional
        Write the PNG figures.
    save_data : bool, optional
        Write each case's signals to ``{name}.npz``.
    stream : file-like, optional
        Where to print the tables (default stdout); progress goes to stderr.
    extras : bool, optional
        Run the baselines, the Monte Carlo and the fixed-time check (default ``True``).
    mc_samples : int, optional
        Initial states per mode of the Monte Carlo (default 200; 0 skips it).

    Returns
    -------
    list of dict
        The ``metrics.json`` entries.

    Raises
    ------
    fxtc.errors.ConfigError
        If ``t_end`` (at most :data:`MAX_T_END`), ``jobs``, ``controller`` or
        ``mc_samples`` are invalid, or ``out_dir`` is not a writable directory.
    TypeError
        If one of them is of the wrong type.
    """
    _checks.choice(controller, "controller", CONTROLLERS)
    horizon = 20.0 if t_end is None else _checks.positive(t_end, "t_end")
    if horizon > MAX_T_END:
        raise _checks.fail("t_end", horizon, f"must be <= {MAX_T_END:g} s")
    mc_samples = _checks.integer(mc_samples, "mc_samples", minimum=0)
    if jobs is not None:
        jobs = _checks.integer(jobs, "jobs", minimum=1)
    cases = plan.default_cases(horizon, extra=extra)
    out = output_directory(out_dir)

    start = time.perf_counter()
    tasks = [
        _Task(
            c.samples * 6e-6 + (0.65 if figures else 0.0),
            ("case", i),
            run_case,
            (c, out, controller, figures, save_data),
        )
        for i, c in enumerate(cases)
    ]
    bcases: list[Case] = []
    ft_starts: dict[str, list[dict[str, Any]]] = {}
    if extras:
        # One engine thread per worker process; every core when the study runs in this one.
        threads = None if jobs == 1 else 1
        more, bcases, ft_starts = _extras_tasks(horizon, mc_samples, threads)
        tasks += more
    ncpu = os.cpu_count() or 1
    workers = min(ncpu, len(tasks)) if jobs is None else jobs
    tasks.sort(key=lambda task: -task.cost)  # longest first
    results: dict[tuple[Any, ...], Any] = {}

    def report(task: _Task, res: Any) -> None:
        results[task.key] = res
        if task.key[0] == "case":
            case = cases[task.key[1]]
            note = f"  STOPPED: {res['violation']}" if res["violation"] else ""
            what = f"{case.name}: simulate {res['seconds']:.1f} s, plot {res['plot_seconds']:.1f} s"
        elif task.key[0] == "baseline":
            note = f"  STOPPED: {res['violation']}" if res["violation"] else ""
            what = f"baseline {bcases[task.key[1]].name}: simulate {res['seconds']:.1f} s"
        else:
            note = ""
            kind = "Monte Carlo" if task.key[0] == "mc" else "fixed-time sweep"
            runs = len(res.status) if task.key[0] == "mc" else len(res)
            what = f"{kind} {task.key[1]}: {runs} runs"
        print(f"[{len(results)}/{len(tasks)}] {what}{note}", file=sys.stderr, flush=True)

    if workers == 1:
        for task in tasks:
            report(task, task.fn(*task.args))
    else:
        with worker_pool(workers) as pool:
            futures = {pool.submit(task.fn, *task.args): task for task in tasks}
            try:
                for fut in as_completed(futures):
                    report(futures[fut], fut.result())
            except KeyboardInterrupt:
                pool.shutdown(wait=False, cancel_futures=True)
                raise

    rows = [results[("case", i)]["row"] for i in range(len(cases))]
    doc = {"meta": metrics_meta(cases), "cases": rows}
    write_text(out / "metrics.json", json.dumps(doc, indent=2, allow_nan=False) + "\n")
    write_text(out / "cases.json", json.dumps([asdict(c) for c in cases], indent=2) + "\n")
    table = format_table1(rows, cases)
    write_text(out / "table1.md", table)
    printed = sys.stdout if stream is None else stream
    print(table, file=printed)
    if extras:
        written = _write_extras(
            out,
            rows,
            cases,
            bcases,
            ft_starts,
            results,
            horizon,
            mc_samples,
            figures,
            printed,
        )
        print("Also written: " + ", ".join(str(out / name) for name in written), file=printed)
    write_text(out / "README.md", format_readme(out, extras, figures))
    claims = CLAIMS_COMMAND.format(out=shlex.quote(str(out)))
    print(
        f"The claims studies (feasibility, band-width diagnostic, fair baselines, robustness) "
        f"are one more command: {claims}",
        file=printed,
    )
    print(
        f"total wall time {time.perf_counter() - start:.1f} s ({workers} workers)", file=sys.stderr
    )
    return rows


def _write_extras(
    out: Path,
    rows: Sequence[dict[str, Any]],
    cases: Sequence[Case],
    bcases: Sequence[Case],
    ft_starts: Mapping[str, list[dict[str, Any]]],
    results: Mapping[tuple[Any, ...], Any],
    horizon: float,
    mc_samples: int,
    figures: bool,
    printed: IO[str],
) -> list[str]:
    """Assemble the extras from the task results, write their files, print a summary."""
    t_ft = engine.horizon_of(horizon, plan.FT_DT)
    # Baselines.
    ours = []
    for case, row in zip(cases, rows, strict=True):
        if case.example == "A" and case.T0 == 10.0:
            ours.append((f"ours, {case.mode}", row))
    brows = [results[("baseline", j)]["row"] for j in range(len(bcases))]
    bdoc = format_baselines(ours, brows)
    write_text(out / "baselines.md", bdoc)
    write_text(
        out / "baselines.json", json.dumps({"cases": brows}, indent=2, allow_nan=False) + "\n"
    )
    # Monte Carlo.
    mc: dict[str, dict[str, Any]] = {}
    if mc_samples > 0:
        for mode in ("paper", "compensated"):
            mc[mode] = json_safe(results[("mc", mode)].summary())
    # Fixed-time sweep.
    ft_results: dict[str, analysis.FixedTimeResult] = {}
    for name, starts in ft_starts.items():
        ft_results[name] = analysis.FixedTimeResult.from_outcomes(
            name,
            plan.extras_factory(name),
            starts,
            results[("ft", name)],
            plan.EXTRAS_THRESHOLD,
            t_ft,
            plan.FT_DT,
        )
    ft = {name: json_safe(r.to_dict()) for name, r in ft_results.items()}
    write_text(
        out / "fixed_time.json",
        json.dumps({"monte_carlo": mc, "fixed_time": ft}, indent=2, allow_nan=False) + "\n",
    )
    write_text(out / "fixed_time.md", format_fixed_time(mc, ft, mc_samples, t_ft))
    written = list(plan.EXTRA_OUTPUTS)
    if figures:
        fig = analysis.plot_fixed_time(
            ft_results, title="Example A: settling time against the initial error"
        )
        write_with(out / "fixed_time.png", lambda tmp: fig.savefig(tmp, dpi=120))
    else:
        written.remove("fixed_time.png")
    # Printed summary.
    print("", file=printed)
    print("## Baselines (Example A, T0 = 10): max |z1| on [1 s, T0) / after T0", file=printed)
    for label, row in [*ours, *((b["controller"], b) for b in brows)]:
        print(
            f"  {row['fault']:9s} {label:22s} {window(row['max_abs_z1_1s_to_fault']):>8s} / "
            f"{window(row['max_abs_z1_after_fault']):>8s}   t_c(0.05) {fmt(row['t_c']['0.05'])}",
            file=printed,
        )
    print("", file=printed)
    print("## Fixed-time check (Example A, no fault)", file=printed)
    for mode, s in mc.items():
        print(
            f"  Monte Carlo {mode}: {s['fraction_inadmissible']:.0%} inadmissible, "
            f"{s['n_violated']} violated later, max t_c {fmt_time(s['settling_time_max'])} s "
            f"over {s['n_admissible']} admissible starts",
            file=printed,
        )
    for name, r in ft_results.items():
        s = r.summary()
        bound = "" if s["t_max"] is None else f", T_max {s['t_max']:.4g} s"
        print(
            f"  sweep {name}: sup t_c {fmt_time(s['settling_time_max'])} s over "
            f"{s['n_settled']}/{s['n_starts']} starts ({s['n_violated']} hit a barrier){bound}",
            file=printed,
        )
    return written


def output_directory(out_dir: str | Path) -> Path:
    """Create an output directory and check that it is writable.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        The directory (created with its parents if missing).

    Returns
    -------
    pathlib.Path
        The directory.

    Raises
    ------
    fxtc.errors.ConfigError
        If it names an existing file, or cannot be created or written.
    """
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".fxtc-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except FileExistsError:
        raise ConfigError(
            f"output directory {out}: exists and is not a directory", field="out"
        ) from None
    except OSError as err:
        raise ConfigError(
            f"output directory {out}: cannot write: {err.strerror or err}", field="out"
        ) from None
    return out
