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

import functools
import json
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Mapping, Sequence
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


# ---------------------------------------------------------------------------- extras
#: Baselines of ``baselines.md``: ``(kind, feedforward, label)``.
BASELINE_VARIANTS = (
    ("dsc", True, "DSC"),
    ("dsc", False, "DSC, no feedforward"),
    ("blf", True, "BLF"),
    ("blf", False, "BLF, no feedforward"),
)
#: Monte Carlo over initial states: samples per mode, box of ``x(0)``, sampling period.
MC_SAMPLES = 200
MC_BOX = ((-0.6, 0.6), (-1.0, 1.0))
MC_DT = 1e-3
#: Fixed-time check: distances ``|z_1(0)|/kb_1``, sampling period, controllers.
FT_LEVELS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99)
FT_DT = 1e-4
FT_CONTROLLERS = ("paper", "compensated", "blf")
#: Horizon of the Monte Carlo and fixed-time runs [s] (shorter if ``t_end`` is shorter).
EXTRAS_T_END = 2.0
#: Settling band of the extras.
EXTRAS_THRESHOLD = 0.05
#: Files written by the extras.
EXTRA_OUTPUTS = (
    "baselines.md",
    "baselines.json",
    "fixed_time.md",
    "fixed_time.json",
    "fixed_time.png",
)


@dataclass(frozen=True)
class BaselineCase:
    """A baseline controller on one Example A case.

    Parameters
    ----------
    case : Case
        The plant, fault and horizon (its ``mode`` is not used).
    kind : str
        ``"dsc"`` or ``"blf"`` (see :mod:`fxtc.baselines`).
    feedforward : bool
        Feed the known ``xd_dot`` and ``s_i_dot`` forward.
    label : str
        Name in the tables.
    """

    case: Case
    kind: str
    feedforward: bool
    label: str

    @property
    def name(self) -> str:
        """str: File-name safe identifier."""
        stem = self.case.name.rsplit("_", 1)[0]
        return f"{stem}_{self.kind}{'' if self.feedforward else '-noff'}"


def baseline_cases(t_end: float = 20.0) -> list[BaselineCase]:
    """Return the baseline runs: Example A, both faults at ``T0 = 10``, every variant.

    Parameters
    ----------
    t_end : float, optional
        Final time [s] (default 20).

    Returns
    -------
    list of BaselineCase
        ``2 faults x len(BASELINE_VARIANTS)`` runs.
    """
    out = []
    for case in default_cases(t_end):
        if case.example != "A" or case.T0 != 10.0 or case.mode != "paper":
            continue
        for kind, ff, label in BASELINE_VARIANTS:
            out.append(BaselineCase(case, kind, ff, label))
    return out


def run_baseline_case(bcase: BaselineCase) -> dict[str, Any]:
    """Simulate one baseline case and return its metrics.

    Parameters
    ----------
    bcase : BaselineCase
        The case.

    Returns
    -------
    dict
        ``{"row": metrics.json entry with "mode" = the baseline's kind and an extra key
        "controller" = its label, "seconds": wall time, "violation": str or None}``.
    """
    from fxtc.baselines import example_a_baseline
    from fxtc.simulation import simulate

    plant, _, reference = build_case(bcase.case)
    ctrl = example_a_baseline(bcase.kind, bcase.feedforward)
    case = bcase.case
    start = time.perf_counter()
    result = simulate(plant, ctrl, case.x0, case.t_end, case.dt, reference, progress=False)
    seconds = time.perf_counter() - start
    row = metrics_row(case, result.metrics())
    row["name"] = bcase.name
    row["mode"] = bcase.kind if bcase.feedforward else f"{bcase.kind}-noff"
    return {
        "row": {"controller": bcase.label, **row},
        "seconds": seconds,
        "violation": None if result.violation is None else str(result.violation.error),
    }


def law_controller(controller: str, mode: str) -> Any:
    """Build the fixed-time law with the Example A gains (a picklable factory target).

    Parameters
    ----------
    controller : {"compiled", "reference"}
        Implementation.
    mode : {"paper", "compensated"}
        Mode of the law.

    Returns
    -------
    object
        A new controller.
    """
    from fxtc import presets

    return controller_class(controller).from_config(presets.example_a_config(mode))


def extras_factory(name: str, controller: str = "compiled") -> Any:
    """Return a picklable factory of an Example A controller of the extras.

    Parameters
    ----------
    name : str
        ``"paper"`` or ``"compensated"`` (the fixed-time law), ``"dsc"`` or ``"blf"`` (a
        baseline with feedforward).
    controller : {"compiled", "reference"}, optional
        Implementation of the fixed-time law.

    Returns
    -------
    functools.partial
        Called with no argument, it builds a fresh controller.
    """
    if name in ("paper", "compensated"):
        return functools.partial(law_controller, controller, name)
    from fxtc.baselines import example_a_baseline

    return functools.partial(example_a_baseline, name)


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
    horizon: float, controller: str, mc_samples: int
) -> tuple[list[_Task], list[BaselineCase], dict[str, list[dict[str, Any]]]]:
    """Build the tasks of the extras; return them, the baseline cases and the FT starts."""
    from fxtc import analysis, plants

    tasks: list[_Task] = []
    bcases = baseline_cases(horizon)
    for j, bc in enumerate(bcases):
        tasks.append(_Task(bc.case.samples * 1.5e-5, ("baseline", j), run_baseline_case, (bc,)))
    t_x = min(horizon, EXTRAS_T_END)
    slow = 1.0 if controller == "compiled" else 3.0
    if mc_samples > 0:
        for mode in ("paper", "compensated"):
            starts = analysis.sample_box(mc_samples, MC_BOX, seed=0).tolist()
            factory = extras_factory(mode, controller)
            steps = round(t_x / MC_DT) + 1
            for j, chunk in enumerate(_chunks(starts, 4)):
                args = (factory, plants.ExampleA, chunk, t_x, MC_DT, EXTRAS_THRESHOLD, None)
                cost = len(chunk) * steps * 0.45e-5 * slow
                tasks.append(_Task(cost, ("mc", mode, j), analysis.simulate_starts, args))
    ft_starts: dict[str, list[dict[str, Any]]] = {}
    steps = round(t_x / FT_DT) + 1
    for name in FT_CONTROLLERS:
        factory = extras_factory(name, controller)
        starts = analysis.fixed_time_starts(factory, FT_LEVELS, dt=FT_DT)
        ft_starts[name] = starts
        per_step = 1.5e-5 if name not in ("paper", "compensated") else 1e-5 * slow
        for j, chunk in enumerate(_chunks(starts, 4)):
            x0s = [s["x0"] for s in chunk]
            args = (factory, plants.ExampleA, x0s, t_x, FT_DT, EXTRAS_THRESHOLD, None)
            cost = len(chunk) * steps * per_step
            tasks.append(_Task(cost, ("ft", name, j), analysis.simulate_starts, args))
    return tasks, bcases, ft_starts


def format_baselines(
    ours: Sequence[tuple[str, dict[str, Any]]], baselines: Sequence[dict[str, Any]]
) -> str:
    """Format ``baselines.md``: our law against the baselines, per fault.

    Parameters
    ----------
    ours : sequence of (str, dict)
        ``(label, metrics.json entry)`` of the fixed-time law's Example A cases at
        ``T0 = 10``.
    baselines : sequence of dict
        Rows of :func:`run_baseline_case`.

    Returns
    -------
    str
        A Markdown document.
    """
    from fxtc.baselines import EXAMPLE_A_BLF_GAINS as BLF
    from fxtc.baselines import EXAMPLE_A_DSC_GAINS as DSC

    lines = [
        "# Baselines: Example A, fault at T0 = 10 s",
        "",
        "The fixed-time law (paper and compensated modes) against two baselines that use the",
        "same command filters and the same information (no model of the f_i, none of the",
        "fault):",
        "",
        "* DSC: classical dynamic-surface backstepping, varrho_i = -k_i z_i - z_{i-1} + ydot_i",
        "  (no barrier, no neural network, no fractional or high powers);",
        "* BLF: the barrier backstepping of the law without its fixed-time and neural terms,",
        "  varrho_i = -k_i z_i - c_i xi_i - (D_i/D_{i-1}) z_{i-1} + ydot_i - [i<n] xi_i/2",
        "  (an asymptotic law).",
        "",
        '"no feedforward": without the known ydot_i = xd_dot, s_i_dot (and xi_i/2), i.e. with',
        "the information of paper mode; the plain variants match compensated mode.",
        f"Gains: DSC k = {DSC['k']}; BLF k = {BLF['k']}, c = {BLF['c']}, kb = {BLF['kb']};",
        f"tau = {DSC['tau']} for all. k_2 = 40 = c_21 of the law; k_1 was chosen so that the peak",
        "|u| of DSC and BLF is within about 10 % of paper mode's.",
        "The DSC barrier margin is kb_i - max |z_i| for kb = [0.6, 1] (not enforced by DSC;",
        "a negative margin means |z_i| went beyond the barrier the other laws respect).",
        "",
        "| fault | controller | t_c(0.05) | t_c(0.02) | t_c(0.01) | max abs z1 | 1 s..T0 "
        "| after T0 | u range | state margin | barrier margin | violation | finite |",
        "|" + "---|" * 13,
    ]
    rows = [(label, row) for label, row in ours] + [(b["controller"], b) for b in baselines]
    for fault in ("incipient", "abrupt"):
        sel = [(label, row) for label, row in rows if row["fault"] == fault]
        for label, row in sel:
            tc = row["t_c"]
            lines.append(
                f"| {fault} | {label} | {_fmt(tc['0.05'])} | {_fmt(tc['0.02'])} "
                f"| {_fmt(tc['0.01'])} | {_window(row['max_abs_z1'])} "
                f"| {_window(row['max_abs_z1_1s_to_fault'])} "
                f"| {_window(row['max_abs_z1_after_fault'])} "
                f"| [{_fmt(row['u_min'])}, {_fmt(row['u_max'])}] | {_fmt(row['state_margin'])} "
                f"| {_fmt(row['barrier_margin'])} | {_fmt(row['violation'])} "
                f"| {_fmt(row['finite'])} |"
            )
    lines.append("")
    for fault in ("incipient", "abrupt"):
        sel = [(label, row) for label, row in rows if row["fault"] == fault]
        for key, what in (
            ("max_abs_z1_1s_to_fault", "max |z1| on [1 s, T0)"),
            ("max_abs_z1_after_fault", "max |z1| after T0"),
        ):
            ranked = sorted(
                ((row[key], label) for label, row in sel if row[key] is not None),
                key=lambda p: p[0],
            )
            if ranked:
                order = ", ".join(f"{label} {_fmt(v)}" for v, label in ranked)
                lines.append(f"* {fault}, {what}, lowest first: {order}.")
    lines.append("")
    return "\n".join(lines)


def _fmt_time(v: Any) -> str:
    return "-" if v is None else f"{v:.3g}"


def format_fixed_time(
    mc: Mapping[str, dict[str, Any]],
    ft: Mapping[str, dict[str, Any]],
    mc_samples: int,
    horizon: float,
) -> str:
    """Format ``fixed_time.md``: the Monte Carlo and the fixed-time check.

    Parameters
    ----------
    mc : Mapping of str to dict
        Mode -> :meth:`fxtc.analysis.MonteCarloResult.summary` (may be empty).
    ft : Mapping of str to dict
        Label -> :meth:`fxtc.analysis.FixedTimeResult.to_dict`.
    mc_samples : int
        Samples per mode.
    horizon : float
        Length of each run [s].

    Returns
    -------
    str
        A Markdown document.
    """
    lines = [
        "# Fixed-time check (Example A, no fault)",
        "",
        "Settling time t_c = first time after which |z1| < 0.05 holds until the end of the run",
        f"({horizon:g} s). Reference xd = 0.5 sin t.",
        "",
    ]
    if mc:
        lines += [
            "## Monte Carlo over initial states",
            "",
            f"{mc_samples} states per mode drawn uniformly from |x1| < 0.6, |x2| < 1 (seed 0),",
            f"dt = {MC_DT:g} s. Inadmissible: refused at the first sample (|z_i(0)| >= kb_i, with",
            "s_2(0) = varrho_1(0)); violated: a barrier was jumped later (time recorded);",
            "admissible: ran to the end. The last columns are over the admissible runs.",
            "",
            "| mode | inadmissible | violated (within 10 ms) | admissible | max t_c [s] "
            "| median t_c [s] | abs(x2) >= 1 | max abs x1, x2 | Nbar (est.) |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for mode, s in mc.items():
            exc = s["fraction_state_exceeded"]
            lines.append(
                f"| {mode} | {s['fraction_inadmissible']:.0%} "
                f"| {s['fraction_violated']:.1%} ({s['n_violated_within_10ms']}) "
                f"| {s['fraction_admissible']:.0%} | {_fmt_time(s['settling_time_max'])} "
                f"| {_fmt_time(s['settling_time_median'])} "
                f"| {'-' if exc is None else f'{exc:.0%}'} | {_fmt(s['max_abs_x'])} "
                f"| {_fmt(s['nbar'])} |"
            )
        lines.append("")
    labels = list(ft)
    lines += [
        "## Settling time against the initial error",
        "",
        "Starts z1(0) = +-rho kb1 with x2(0) = varrho_1(0), i.e. z2(0) = 0 (every start passes",
        f"the first sample), dt = {FT_DT:g} s. Each cell: the larger t_c of the two signs, or",
        "the time at which a barrier was jumped.",
        "",
        "| rho = abs(z1(0))/kb1 | " + " | ".join(labels) + " |",
        "|---|" + "---|" * len(labels),
    ]
    levels = sorted({row["level"] for d in ft.values() for row in d["starts"]})
    for rho in levels:
        cells = []
        for label in labels:
            rows = [r for r in ft[label]["starts"] if r["level"] == rho]
            tcs = [r["settling_time"] for r in rows if r["status"] == "admissible"]
            hits = [r["violation_time"] for r in rows if r["status"] != "admissible"]
            cell = "never" if any(t is None for t in tcs) else _fmt_time(max(tcs, default=None))
            if hits:
                first = min(h for h in hits if h is not None) if any(hits) else None
                cell = f"barrier hit at {_fmt_time(first)} s" + ("" if not tcs else f"; {cell}")
            cells.append(cell)
        lines.append(f"| {rho:g} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## Guaranteed bound against observation",
        "",
        "T_max is the bound of the stability analysis (Lemma 2 with the summed Lyapunov",
        "terms, eq. (73) corrected to K^(beta-1), K = 3n - 1), evaluated with theta = 0.5,",
        "Vbar = 1 and Nbar = the largest sup |d varrho_1/dt| estimated by finite differences",
        "over the admissible sweep runs; 'paper (73)' is the formula as printed.",
        "",
        "| controller | sup observed t_c [s] | Nbar (est.) | T_max [s] | paper (73) [s] "
        "| T_max / observed | lambda1 | lambda2 | mu |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for label in labels:
        s = ft[label]["summary"]
        b = ft[label]["bound"]
        if b is None:
            lines.append(
                f"| {label} | {_fmt_time(s['settling_time_max'])} | - | none (asymptotic law) "
                "| - | - | - | - | - |"
            )
            continue
        ratio = s["t_max_over_observed"]
        lines.append(
            f"| {label} | {_fmt_time(s['settling_time_max'])} | {_fmt(b['nbar'])} "
            f"| {b['t_max']:.4g} | {b['t_max_paper']:.4g} "
            f"| {'-' if ratio is None else f'{ratio:.3g}'} | {b['lambda1']:.3g} "
            f"| {b['lambda2']:.3g} | {_fmt(b['mu'])} |"
        )
    notes = ["", "Notes:", ""]
    bounded = [(label, ft[label]) for label in labels if ft[label]["bound"] is not None]
    if bounded:
        label, d = bounded[0]
        b, s = d["bound"], d["summary"]
        ratio = s["t_max_over_observed"]
        gap = "" if ratio is None else f", {ratio:.2g} times the sup observed for {label}"
        notes += [
            f"* lambda1 = {b['lambda1']:.3g} and lambda2 = {b['lambda2']:.3g} are capped by the",
            "  leakage gains r_i (lambda1, lambda2 <= min r_i), so T_max is of order 1/r_i",
            f"  whatever the trajectory: T_max = {b['t_max']:.4g} s{gap}. A valid bound, but",
            "  no prediction of the settling time.",
            "* With the default Young constant varsigma = max Nbar^2 tau, mu = 1/(2 tau) - 1/2",
            "  does not depend on Nbar, so the bound does not move with the estimate. The",
            "  estimate is no trajectory bound in continuous time either: |z1|^alpha",
            "  (alpha < 1) has an infinite slope at z1 = 0, so the finite difference grows as",
            "  dt decreases.",
        ]
    notes += [
        "* paper mode does not feed xd_dot forward and keeps a tracking ripple of about",
        "  0.04 (see table1.md), just inside the 0.05 band: its t_c at small rho is the time",
        "  the ripple enters the band, not the end of a transient.",
        "* On a bounded admissible set any stable law has a bounded settling time. What",
        "  separates fixed-time from asymptotic convergence is the trend as z1(0) -> kb1",
        "  (V(0) -> infinity); compare the columns.",
        "",
    ]
    lines += notes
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
    extras: bool = True,
    mc_samples: int = MC_SAMPLES,
) -> list[dict[str, Any]]:
    """Run every case, write figures, ``metrics.json`` and ``table1.md``, print the table.

    With ``extras`` (the default) it also compares the law with the baselines of
    :mod:`fxtc.baselines` (``baselines.md``, ``baselines.json``) and checks the fixed-time
    claim with :mod:`fxtc.analysis` (``fixed_time.md``, ``fixed_time.json`` and, with
    ``figures``, ``fixed_time.png``): a Monte Carlo over ``x(0)`` (``mc_samples`` per
    mode, :data:`MC_DT`) and the sweep of ``z_1(0)`` toward the barrier (:data:`FT_DT`),
    each run ``min(t_end, 2)`` s long. Every run shares one pool of worker processes.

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
        Add the electromechanical start at rest.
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
        If ``t_end``, ``jobs``, ``controller`` or ``mc_samples`` are invalid.
    """
    if controller not in CONTROLLERS:
        raise ConfigError(f"controller = {controller!r}: expected one of {', '.join(CONTROLLERS)}")
    horizon = 20.0 if t_end is None else float(t_end)
    if not (math.isfinite(horizon) and horizon > 0.0):
        raise ConfigError(f"t_end = {t_end!r}: must be finite and > 0", field="t_end")
    if isinstance(mc_samples, bool) or not isinstance(mc_samples, int) or mc_samples < 0:
        raise ConfigError(
            f"mc_samples = {mc_samples!r}: must be an integer >= 0", field="mc_samples"
        )
    cases = default_cases(horizon, extra=extra)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    controller_class(controller)  # fail early if the implementation is unavailable

    start = time.perf_counter()
    tasks = [
        _Task(
            c.samples * 1e-5 + (0.6 if figures else 0.0),
            ("case", i),
            run_case,
            (c, out, controller, figures, save_data),
        )
        for i, c in enumerate(cases)
    ]
    bcases: list[BaselineCase] = []
    ft_starts: dict[str, list[dict[str, Any]]] = {}
    if extras:
        more, bcases, ft_starts = _extras_tasks(horizon, controller, mc_samples)
        tasks += more
    ncpu = os.cpu_count() or 1
    workers = min(ncpu, len(tasks)) if jobs is None else int(jobs)
    if workers < 1:
        raise ConfigError(f"jobs = {jobs!r}: must be >= 1", field="jobs")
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
            what = f"{kind} {task.key[1]} part {task.key[2] + 1}: {len(res)} runs"
        print(f"[{len(results)}/{len(tasks)}] {what}{note}", file=sys.stderr, flush=True)

    if workers == 1:
        for task in tasks:
            report(task, task.fn(*task.args))
    else:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            futures = {pool.submit(task.fn, *task.args): task for task in tasks}
            for fut in as_completed(futures):
                report(futures[fut], fut.result())

    rows = [results[("case", i)]["row"] for i in range(len(cases))]
    doc = {"cases": rows}
    (out / "metrics.json").write_text(
        json.dumps(doc, indent=2, allow_nan=False) + "\n", encoding="utf-8"
    )
    (out / "cases.json").write_text(
        json.dumps([asdict(c) for c in cases], indent=2) + "\n", encoding="utf-8"
    )
    table = format_table1(rows, cases)
    (out / "table1.md").write_text(table, encoding="utf-8")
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
            controller,
            horizon,
            mc_samples,
            figures,
            printed,
        )
        print("Also written: " + ", ".join(str(out / name) for name in written), file=printed)
    print(
        f"total wall time {time.perf_counter() - start:.1f} s ({workers} workers)", file=sys.stderr
    )
    return rows


def _write_extras(
    out: Path,
    rows: Sequence[dict[str, Any]],
    cases: Sequence[Case],
    bcases: Sequence[BaselineCase],
    ft_starts: Mapping[str, list[dict[str, Any]]],
    results: Mapping[tuple[Any, ...], Any],
    controller: str,
    horizon: float,
    mc_samples: int,
    figures: bool,
    printed: IO[str],
) -> list[str]:
    """Assemble the extras from the task results, write their files, print a summary."""
    from fxtc import analysis

    t_x = min(horizon, EXTRAS_T_END)
    # Baselines.
    ours = []
    for case, row in zip(cases, rows, strict=True):
        if case.example == "A" and case.T0 == 10.0:
            ours.append((f"ours, {case.mode}", row))
    brows = [results[("baseline", j)]["row"] for j in range(len(bcases))]
    bdoc = format_baselines(ours, brows)
    (out / "baselines.md").write_text(bdoc, encoding="utf-8")
    (out / "baselines.json").write_text(
        json.dumps({"cases": brows}, indent=2, allow_nan=False) + "\n", encoding="utf-8"
    )
    # Monte Carlo.
    mc: dict[str, dict[str, Any]] = {}
    if mc_samples > 0:
        for mode in ("paper", "compensated"):
            parts = sorted(k for k in results if k[0] == "mc" and k[1] == mode)
            outcomes = [o for k in parts for o in results[k]]
            info = {
                "box": [list(b) for b in MC_BOX],
                "seed": 0,
                "state_bounds": [0.6, 1.0],
            }
            res = analysis.MonteCarloResult.from_outcomes(
                outcomes, EXTRAS_THRESHOLD, t_x, MC_DT, info
            )
            mc[mode] = _json_safe(res.summary())
    # Fixed-time sweep.
    ft_results: dict[str, analysis.FixedTimeResult] = {}
    for name, starts in ft_starts.items():
        parts = sorted(k for k in results if k[0] == "ft" and k[1] == name)
        outcomes = [o for k in parts for o in results[k]]
        ft_results[name] = analysis.FixedTimeResult.from_outcomes(
            name,
            extras_factory(name, controller),
            starts,
            outcomes,
            EXTRAS_THRESHOLD,
            t_x,
            FT_DT,
            bound_factory=extras_factory(name, "compiled"),
        )
    ft = {name: _json_safe(r.to_dict()) for name, r in ft_results.items()}
    (out / "fixed_time.json").write_text(
        json.dumps({"monte_carlo": mc, "fixed_time": ft}, indent=2, allow_nan=False) + "\n",
        encoding="utf-8",
    )
    (out / "fixed_time.md").write_text(format_fixed_time(mc, ft, mc_samples, t_x), encoding="utf-8")
    written = list(EXTRA_OUTPUTS)
    if figures:
        fig = analysis.plot_fixed_time(
            ft_results, title="Example A: settling time against the initial error"
        )
        fig.savefig(out / "fixed_time.png", dpi=120)
    else:
        written.remove("fixed_time.png")
    # Printed summary.
    print("", file=printed)
    print("## Baselines (Example A, T0 = 10): max |z1| on [1 s, T0) / after T0", file=printed)
    for label, row in [*ours, *((b["controller"], b) for b in brows)]:
        print(
            f"  {row['fault']:9s} {label:22s} {_window(row['max_abs_z1_1s_to_fault']):>8s} / "
            f"{_window(row['max_abs_z1_after_fault']):>8s}   t_c(0.05) {_fmt(row['t_c']['0.05'])}",
            file=printed,
        )
    print("", file=printed)
    print("## Fixed-time check (Example A, no fault)", file=printed)
    for mode, s in mc.items():
        print(
            f"  Monte Carlo {mode}: {s['fraction_inadmissible']:.0%} inadmissible, "
            f"{s['n_violated']} violated later, max t_c {_fmt_time(s['settling_time_max'])} s "
            f"over {s['n_admissible']} admissible starts",
            file=printed,
        )
    for name, r in ft_results.items():
        s = r.summary()
        bound = "" if s["t_max"] is None else f", T_max {s['t_max']:.4g} s"
        print(
            f"  sweep {name}: sup t_c {_fmt_time(s['settling_time_max'])} s over "
            f"{s['n_settled']}/{s['n_starts']} starts ({s['n_violated']} hit a barrier){bound}",
            file=printed,
        )
    return written
