"""Reproduction of the paper's simulation study (``fxtc reproduce``).

Cases (spec sections 10 and 14), each 20 s:

* Example A (74), ``x(0) = [0.2, -0.3]``, ``xd = 0.5 sin t``, ``dt = 1e-3``: incipient fault
  (``nu = 8``) and abrupt fault, each at ``T0 = 10`` and ``T0 = 4``, in both modes (8 cases);
* the electromechanical system (77), ``x(0) = [0.2, 0, 0]``, ``xd = sin t``, ``dt = 1e-4``,
  abrupt voltage fault at ``T0 = 10``, both modes (2 cases); with ``extra=True`` also the
  start at rest ``x(0) = 0`` (2 more cases).

For every case the figures of :mod:`fxtc.plotting` are written as PNG files; then
``metrics.json`` (schema below) and ``table1.md`` (the paper's Table I next to ours, and the
full metric table) are written and the table is printed::

    {"cases": [{"name", "example": "A" | "electromechanical", "fault": "incipient" | "abrupt",
                "mode", "dt", "T0", "t_c": {"0.05": s, "0.02": s, "0.01": s} (null = never),
                "max_abs_z1", "max_abs_z1_1s_to_fault", "max_abs_z1_after_fault",
                "u_min", "u_max", "state_margin": [...], "barrier_margin": [...],
                "violation": bool, "finite": bool}, ...]}

Cases run in parallel worker processes (``jobs``), the most expensive first.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import IO, Any

from fxtc.errors import ConfigError

__all__ = [
    "CONTROLLERS",
    "PAPER_TABLE_I",
    "Case",
    "controller_class",
    "default_cases",
    "format_metrics_table",
    "format_table1",
    "metrics_row",
    "reproduce",
    "run_case",
]

#: Table I of the paper: method -> (max tracking error, error convergence time [s]).
PAPER_TABLE_I = (("[33]", "1.25", "—"), ("Ours (paper)", "0.3", "0.43"))

#: Controller implementations selectable by name.
CONTROLLERS = ("compiled", "reference")

#: Key order of one ``metrics.json`` case.
METRIC_KEYS = (
    "name",
    "example",
    "fault",
    "mode",
    "dt",
    "T0",
    "t_c",
    "max_abs_z1",
    "max_abs_z1_1s_to_fault",
    "max_abs_z1_after_fault",
    "u_min",
    "u_max",
    "state_margin",
    "barrier_margin",
    "violation",
    "finite",
)


@dataclass(frozen=True)
class Case:
    """One closed-loop case of the reproduction.

    Parameters
    ----------
    name : str
        File-name safe identifier.
    example : str
        ``"A"`` or ``"electromechanical"``.
    fault : str
        ``"incipient"`` or ``"abrupt"``.
    mode : str
        ``"paper"`` or ``"compensated"``.
    dt : float
        Sampling period [s].
    T0 : float or None
        Fault onset [s] (``None``: no fault).
    t_end : float
        Final time [s].
    x0 : tuple of float
        Initial physical state.
    nu : float or None
        Evolution rate of an incipient fault.
    """

    name: str
    example: str
    fault: str
    mode: str
    dt: float
    T0: float | None
    t_end: float
    x0: tuple[float, ...]
    nu: float | None = None

    @property
    def samples(self) -> int:
        """int: Number of controller calls."""
        return round(self.t_end / self.dt) + 1

    @property
    def label(self) -> str:
        """str: Human-readable description for tables."""
        ex = "A" if self.example == "A" else "EM"
        fault = f"incipient nu={self.nu:g}" if self.fault == "incipient" and self.nu else self.fault
        onset = "" if self.T0 is None else f", T0={self.T0:g}"
        x0 = ""
        if self.example != "A":
            x0 = ", x0=[" + ",".join(f"{v:g}" for v in self.x0) + "]"
        return f"{ex}, {fault}{onset}{x0}"


def default_cases(t_end: float = 20.0, extra: bool = False) -> list[Case]:
    """Return the cases of the reproduction.

    Parameters
    ----------
    t_end : float, optional
        Final time of every case [s] (default 20).
    extra : bool, optional
        Also run the electromechanical system from rest, ``x(0) = [0, 0, 0]``.

    Returns
    -------
    list of Case
        Example A: 2 faults x 2 onsets x 2 modes; electromechanical: 2 modes (4 with
        ``extra``).
    """
    cases = []
    for fault in ("incipient", "abrupt"):
        for T0 in (10.0, 4.0):
            for mode in ("paper", "compensated"):
                cases.append(
                    Case(
                        name=f"A_{fault}_T0-{T0:g}_{mode}",
                        example="A",
                        fault=fault,
                        mode=mode,
                        dt=1e-3,
                        T0=T0,
                        t_end=t_end,
                        x0=(0.2, -0.3),
                        nu=8.0 if fault == "incipient" else None,
                    )
                )
    starts = [((0.2, 0.0, 0.0), "")]
    if extra:
        starts.append(((0.0, 0.0, 0.0), "_rest"))
    for x0, tag in starts:
        for mode in ("paper", "compensated"):
            cases.append(
                Case(
                    name=f"EM_abrupt_T0-10{tag}_{mode}",
                    example="electromechanical",
                    fault="abrupt",
                    mode=mode,
                    dt=1e-4,
                    T0=10.0,
                    t_end=t_end,
                    x0=x0,
                )
            )
    return cases


def controller_class(controller: str) -> Any:
    """Return the controller class selected by name.

    Parameters
    ----------
    controller : {"compiled", "reference"}
        ``"compiled"`` for :class:`fxtc.Controller`, ``"reference"`` for
        :class:`fxtc.reference.ReferenceController`.

    Returns
    -------
    type
        A class with ``from_config(cfg)``.

    Raises
    ------
    fxtc.errors.ConfigError
        For any other name.
    """
    if controller == "compiled":
        from fxtc._fxtc import Controller

        return Controller
    if controller == "reference":
        from fxtc.reference import ReferenceController

        return ReferenceController
    raise ConfigError(
        f"controller = {controller!r}: expected one of {', '.join(CONTROLLERS)}",
        field="controller",
        value=controller,
    )


def metrics_row(case: Case, metrics: dict[str, Any]) -> dict[str, Any]:
    """Combine a case and its metrics into one ``metrics.json`` entry.

    Parameters
    ----------
    case : Case
        The case.
    metrics : dict
        Output of :meth:`fxtc.SimulationResult.metrics`.

    Returns
    -------
    dict
        The entry, keys in the order of the schema; non-finite numbers become ``None``.
    """
    row = {
        "name": case.name,
        "example": case.example,
        "fault": case.fault,
        "mode": case.mode,
        "dt": case.dt,
        "T0": case.T0,
        **{k: metrics[k] for k in METRIC_KEYS[6:]},
    }
    return {k: _json_safe(row[k]) for k in METRIC_KEYS}


def _json_safe(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _json_safe(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_json_safe(x) for x in v]
    return v


def build_case(case: Case) -> tuple[Any, dict[str, Any], Any]:
    """Build the plant (with its fault), the controller configuration and the reference.

    Parameters
    ----------
    case : Case
        The case.

    Returns
    -------
    plant : object
        :class:`fxtc.plants.ExampleA` or :class:`fxtc.plants.Electromechanical` with the
        case's additive fault.
    cfg : dict
        The preset configuration of the fixed-time law in the case's mode.
    reference : fxtc.Sine
        The reference of the example.

    Raises
    ------
    fxtc.errors.ConfigError
        An unknown example or fault, or a missing ``T0`` or ``nu``.
    """
    from fxtc import faults, plants, presets
    from fxtc.simulation import Sine

    profile: Any
    if case.T0 is None:
        raise ConfigError(f"case {case.name!r}: T0 is required", "T0")
    if case.fault == "incipient":
        if case.nu is None:
            raise ConfigError(f"case {case.name!r}: an incipient fault needs nu", "nu")
        profile = faults.Incipient(case.T0, case.nu)
    elif case.fault == "abrupt":
        profile = faults.Abrupt(case.T0)
    else:
        raise ConfigError(f"fault = {case.fault!r}: expected 'incipient' or 'abrupt'", "fault")
    fault = faults.AdditiveFault(profile, faults.PaperChi())
    plant: Any
    if case.example == "A":
        plant = plants.ExampleA(fault)
        cfg = presets.example_a_config(case.mode)
        reference = Sine(0.5, 1.0)
    elif case.example == "electromechanical":
        plant = plants.Electromechanical(fault)
        cfg = presets.electromechanical_config(case.mode)
        reference = Sine(1.0, 1.0)
    else:
        raise ConfigError(f"example = {case.example!r}: expected 'A' or 'electromechanical'")
    return plant, cfg, reference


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
    case : Case
        The case.
    out_dir : str or pathlib.Path, optional
        Directory for ``{name}_*.png`` (and ``{name}.npz``); nothing is written if ``None``.
    controller : {"compiled", "reference"}, optional
        :class:`fxtc.Controller` or :class:`fxtc.reference.ReferenceController`.
    figures : bool, optional
        Write the PNG figures.
    save_data : bool, optional
        Write the recorded signals to ``{name}.npz``.

    Returns
    -------
    dict
        ``{"row": metrics.json entry, "seconds": simulation wall time,
        "plot_seconds": figure wall time, "violation": str or None}``.
    """
    from fxtc.simulation import simulate

    cls = controller_class(controller)
    plant, cfg, reference = build_case(case)
    ctrl = cls.from_config(cfg)
    start = time.perf_counter()
    result = simulate(plant, ctrl, case.x0, case.t_end, case.dt, reference, progress=False)
    seconds = time.perf_counter() - start
    result.info["name"] = case.name
    row = metrics_row(case, result.metrics())
    plot_seconds = 0.0
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        if figures:
            from fxtc.plotting import save_figures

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


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None:
        return "never"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x, digits) for x in v) + "]"
    return str(v)


def _window(v: Any) -> str:
    return "-" if v is None else _fmt(v)


def format_metrics_table(rows: Sequence[dict[str, Any]], cases: Sequence[Case]) -> str:
    """Markdown table of every metric, in the layout of spec section 14.

    Parameters
    ----------
    rows : sequence of dict
        ``metrics.json`` entries.
    cases : sequence of Case
        The corresponding cases (same order).

    Returns
    -------
    str
        The table (``never`` = threshold not reached before the fault, ``-`` = empty window).
    """
    head = (
        "| case | mode | t_c(0.05) | t_c(0.02) | t_c(0.01) | max abs z1 | 1 s..T0 | after T0 "
        "| u range | state margin | barrier margin | violation | finite |"
    )
    lines = [head, "|" + "---|" * 13]
    for row, case in zip(rows, cases, strict=True):
        tc = row["t_c"]
        u_name = "u" if case.example == "A" else "V"
        u_range = f"{u_name} in [{_fmt(row['u_min'])}, {_fmt(row['u_max'])}]"
        lines.append(
            f"| {case.label} | {row['mode']} | {_fmt(tc['0.05'])} | {_fmt(tc['0.02'])} "
            f"| {_fmt(tc['0.01'])} | {_window(row['max_abs_z1'])} "
            f"| {_window(row['max_abs_z1_1s_to_fault'])} "
            f"| {_window(row['max_abs_z1_after_fault'])} "
            f"| {u_range} | {_fmt(row['state_margin'])} | {_fmt(row['barrier_margin'])} "
            f"| {_fmt(row['violation'])} | {_fmt(row['finite'])} |"
        )
    return "\n".join(lines)


def format_table1(rows: Sequence[dict[str, Any]], cases: Sequence[Case]) -> str:
    """Format the paper's Table I next to our Example A results, then all metrics.

    Parameters
    ----------
    rows : sequence of dict
        ``metrics.json`` entries.
    cases : sequence of Case
        The corresponding cases (same order).

    Returns
    -------
    str
        A Markdown document.
    """
    lines = [
        "# Table I: tracking performance comparison",
        "",
        "The paper states no threshold for its convergence time; this reproduction reports",
        "t_c(thr) = first time after which |z1| < thr holds until the fault onset T0,",
        "for thr = 0.05 / 0.02 / 0.01 (never = not reached before T0).",
        "",
        "| Method | Max tracking error | Error convergence time [s] |",
        "|---|---|---|",
    ]
    for method, err, tc in PAPER_TABLE_I:
        lines.append(f"| {method} | {err} | {tc} |")
    for row, case in zip(rows, cases, strict=True):
        if case.example != "A":
            continue
        tc = row["t_c"]
        lines.append(
            f"| This reproduction: {case.label}, {row['mode']} mode "
            f"| {_window(row['max_abs_z1'])} "
            f"| {_fmt(tc['0.05'])} / {_fmt(tc['0.02'])} / {_fmt(tc['0.01'])} |"
        )
    lines += ["", "## All cases", "", format_metrics_table(rows, cases), ""]
    return "\n".join(lines)


def reproduce(
    out_dir: str | Path = "results",
    t_end: float | None = None,
    jobs: int | None = None,
    controller: str = "compiled",
    extra: bool = False,
    figures: bool = True,
    save_data: bool = False,
    stream: IO[str] | None = None,
) -> list[dict[str, Any]]:
    """Run every case, write figures, ``metrics.json`` and ``table1.md``, print the table.

    Parameters
    ----------
    out_dir : str or pathlib.Path, optional
        Output directory (created if missing).
    t_end : float, optional
        Final time of every case [s]; default 20 (as in the paper).
    jobs : int, optional
        Worker processes; default ``min(cpu_count, number of cases)``. ``1`` runs in this
        process.
    controller : {"compiled", "reference"}, optional
        Controller implementation.
    extra : bool, optional
        Add the electromechanical start at rest.
    figures : bool, optional
        Write the PNG figures.
    save_data : bool, optional
        Write each case's signals to ``{name}.npz``.
    stream : file-like, optional
        Where to print the table (default stdout); progress goes to stderr.

    Returns
    -------
    list of dict
        The ``metrics.json`` entries.

    Raises
    ------
    fxtc.errors.ConfigError
        If ``t_end``, ``jobs`` or ``controller`` are invalid.
    """
    if controller not in CONTROLLERS:
        raise ConfigError(f"controller = {controller!r}: expected one of {', '.join(CONTROLLERS)}")
    horizon = 20.0 if t_end is None else float(t_end)
    if not (math.isfinite(horizon) and horizon > 0.0):
        raise ConfigError(f"t_end = {t_end!r}: must be finite and > 0", field="t_end")
    cases = default_cases(horizon, extra=extra)
    ncpu = os.cpu_count() or 1
    workers = min(ncpu, len(cases)) if jobs is None else int(jobs)
    if workers < 1:
        raise ConfigError(f"jobs = {jobs!r}: must be >= 1", field="jobs")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    controller_class(controller)  # fail early if the implementation is unavailable

    start = time.perf_counter()
    order = sorted(range(len(cases)), key=lambda i: -cases[i].samples)  # longest first
    outputs: dict[int, dict[str, Any]] = {}

    def report(i: int, res: dict[str, Any]) -> None:
        outputs[i] = res
        note = f"  STOPPED: {res['violation']}" if res["violation"] else ""
        print(
            f"[{len(outputs)}/{len(cases)}] {cases[i].name}: simulate {res['seconds']:.1f} s, "
            f"plot {res['plot_seconds']:.1f} s{note}",
            file=sys.stderr,
            flush=True,
        )

    if workers == 1:
        for i in order:
            report(i, run_case(cases[i], out, controller, figures, save_data))
    else:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            futures = {
                pool.submit(run_case, cases[i], out, controller, figures, save_data): i
                for i in order
            }
            for fut in as_completed(futures):
                report(futures[fut], fut.result())

    rows = [outputs[i]["row"] for i in range(len(cases))]
    doc = {"cases": rows}
    (out / "metrics.json").write_text(
        json.dumps(doc, indent=2, allow_nan=False) + "\n", encoding="utf-8"
    )
    (out / "cases.json").write_text(
        json.dumps([asdict(c) for c in cases], indent=2) + "\n", encoding="utf-8"
    )
    table = format_table1(rows, cases)
    (out / "table1.md").write_text(table, encoding="utf-8")
    print(table, file=stream or sys.stdout)
    print(
        f"total wall time {time.perf_counter() - start:.1f} s ({workers} workers)", file=sys.stderr
    )
    return rows
