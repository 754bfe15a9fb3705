"""The reports of the study: ``table1.md``, ``baselines.md``, ``fixed_time.md``.

Tables are built here; the prose around them is in Markdown templates, package data under
``fxtc/study/templates`` (:func:`template`, :class:`string.Template` placeholders
``$name``).
"""

from __future__ import annotations

import shlex
from collections.abc import Mapping, Sequence
from importlib import resources
from string import Template
from typing import Any

from fxtc.baselines import EXAMPLE_A_BLF_GAINS as BLF
from fxtc.baselines import EXAMPLE_A_DSC_GAINS as DSC
from fxtc.case import Case
from fxtc.claims.report import PAPER_TABLE_I_ROWS, metrics_columns, table1_header
from fxtc.study.cases import FT_DT, MC_DT, NBAR_T_END

__all__ = [
    "PAPER_TABLE_I",
    "fmt",
    "fmt_time",
    "format_baselines",
    "format_fixed_time",
    "format_metrics_table",
    "format_readme",
    "format_table1",
    "input_range",
    "template",
    "window",
]

#: Table I of the paper as printed: (method, max tracking error, convergence time [s]).
PAPER_TABLE_I = PAPER_TABLE_I_ROWS


def template(name: str, **values: object) -> list[str]:
    """Return the lines of a report template with its ``$placeholders`` filled in.

    Parameters
    ----------
    name : str
        File name under ``fxtc/study/templates`` (``"table1.md"``).
    **values : object
        Placeholder values (formatted with ``str``).

    Returns
    -------
    list of str
        The lines, without the final newline.
    """
    text = resources.files("fxtc.study").joinpath("templates", name).read_text(encoding="utf-8")
    filled = Template(text).substitute({k: str(v) for k, v in values.items()})
    return filled.removesuffix("\n").split("\n")


def fmt(v: Any, digits: int = 3) -> str:
    """Format a metric for a table.

    Parameters
    ----------
    v : object
        A number, bool, list or ``None``.
    digits : int, optional
        Significant digits of floats.

    Returns
    -------
    str
        ``never`` for ``None``, ``yes``/``no`` for bools, lists in brackets.
    """
    if v is None:
        return "never"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    if isinstance(v, list):
        return "[" + ", ".join(fmt(x, digits) for x in v) + "]"
    return str(v)


def window(v: Any) -> str:
    """Format a windowed metric.

    Parameters
    ----------
    v : object
        A number or ``None``.

    Returns
    -------
    str
        ``-`` for ``None`` or a list of ``None`` (an empty window, no sample), else
        :func:`fmt`.
    """
    empty = v is None or (isinstance(v, list) and all(x is None for x in v))
    return "-" if empty else fmt(v)


def input_range(row: Mapping[str, Any], name: str = "") -> str:
    """Format the range of the control input of a row (``-`` if no sample was recorded).

    Parameters
    ----------
    row : Mapping
        A ``metrics.json`` entry.
    name : str, optional
        Name of the input (``"u in [...]"``); none by default.

    Returns
    -------
    str
        ``"u in [-23.3, 4.1]"``, ``"[-23.3, 4.1]"`` or ``"-"``.
    """
    if row["u_min"] is None or row["u_max"] is None:
        return "-"
    interval = f"[{fmt(row['u_min'])}, {fmt(row['u_max'])}]"
    return f"{name} in {interval}" if name else interval


def format_metrics_table(rows: Sequence[dict[str, Any]], cases: Sequence[Case]) -> str:
    """Markdown table of every metric, in the layout of ``docs/law.md`` §14.

    Parameters
    ----------
    rows : sequence of dict
        ``metrics.json`` entries.
    cases : sequence of fxtc.case.Case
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
        u_range = input_range(row, "V" if case.example == "electromechanical" else "u")
        lines.append(
            f"| {case.label} | {row['mode']} | {fmt(tc['0.05'])} | {fmt(tc['0.02'])} "
            f"| {fmt(tc['0.01'])} | {window(row['max_abs_z1'])} "
            f"| {window(row['max_abs_z1_1s_to_fault'])} "
            f"| {window(row['max_abs_z1_after_fault'])} "
            f"| {u_range} | {window(row['state_margin'])} | {window(row['barrier_margin'])} "
            f"| {fmt(row['violation'])} | {fmt(row['finite'])} |"
        )
    return "\n".join(lines)


def format_table1(rows: Sequence[dict[str, Any]], cases: Sequence[Case]) -> str:
    """Format the paper's Table I next to our Example A results, then all metrics.

    The head (:func:`fxtc.claims.report.table1_header`) defines every column and labels the
    paper's printed rows "as printed in the paper"; the all-cases table follows with the
    definitions of its columns (:func:`fxtc.claims.report.metrics_columns`).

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
    lines = table1_header().split("\n")
    for row, case in zip(rows, cases, strict=True):
        if case.example != "A":
            continue
        tc = row["t_c"]
        lines.append(
            f"| This reproduction: {case.label}, {row['mode']} mode "
            f"| {window(row['max_abs_z1'])} "
            f"| {fmt(tc['0.05'])} / {fmt(tc['0.02'])} / {fmt(tc['0.01'])} |"
        )
    lines += ["", "## All cases", "", "Columns:", "", metrics_columns(), ""]
    lines += [format_metrics_table(rows, cases), ""]
    return "\n".join(lines)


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
        Rows of the baseline cases (:func:`fxtc.case.metrics_row`).

    Returns
    -------
    str
        A Markdown document.
    """
    lines = template(
        "baselines.md",
        dsc_k=DSC["k"],
        blf_k=BLF["k"],
        blf_c=BLF["c"],
        blf_kb=BLF["kb"],
        tau=DSC["tau"],
    )
    lines += [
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
                f"| {fault} | {label} | {fmt(tc['0.05'])} | {fmt(tc['0.02'])} "
                f"| {fmt(tc['0.01'])} | {window(row['max_abs_z1'])} "
                f"| {window(row['max_abs_z1_1s_to_fault'])} "
                f"| {window(row['max_abs_z1_after_fault'])} "
                f"| {input_range(row)} | {window(row['state_margin'])} "
                f"| {window(row['barrier_margin'])} | {fmt(row['violation'])} "
                f"| {fmt(row['finite'])} |"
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
                order = ", ".join(f"{label} {fmt(v)}" for v, label in ranked)
                lines.append(f"* {fault}, {what}, lowest first: {order}.")
    lines.append("")
    return "\n".join(lines)


def fmt_time(v: Any) -> str:
    """Format a time with 3 significant digits.

    Parameters
    ----------
    v : float or None
        The time [s].

    Returns
    -------
    str
        ``-`` for ``None``.
    """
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
        Length of each run [s] (the Monte Carlo and the sweeps).

    Returns
    -------
    str
        A Markdown document.
    """
    lines = template("fixed_time.md", horizon=f"{horizon:g}")
    if mc:
        lines += template("fixed_time_monte_carlo.md", mc_samples=mc_samples, mc_dt=f"{MC_DT:g}")
        lines += [
            "| mode | inadmissible | violated (within 10 ms) | admissible | max t_c [s] "
            "| median t_c [s] | abs(x2) >= 1 | max abs x1, x2 | Nbar (est.) |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for mode, s in mc.items():
            exc = s["fraction_state_exceeded"]
            lines.append(
                f"| {mode} | {s['fraction_inadmissible']:.0%} "
                f"| {s['fraction_violated']:.1%} ({s['n_violated_within_10ms']}) "
                f"| {s['fraction_admissible']:.0%} | {fmt_time(s['settling_time_max'])} "
                f"| {fmt_time(s['settling_time_median'])} "
                f"| {'-' if exc is None else f'{exc:.0%}'} | {fmt(s['max_abs_x'])} "
                f"| {window(s['nbar'])} |"
            )
        lines.append("")
    labels = list(ft)
    lines += template("fixed_time_sweep.md", ft_dt=f"{FT_DT:g}")
    lines += [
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
            cell = "never" if any(t is None for t in tcs) else fmt_time(max(tcs, default=None))
            if hits:
                first = min(h for h in hits if h is not None) if any(hits) else None
                cell = f"barrier hit at {fmt_time(first)} s" + ("" if not tcs else f"; {cell}")
            cells.append(cell)
        lines.append(f"| {rho:g} | " + " | ".join(cells) + " |")
    lines += template("fixed_time_bound.md", nbar_window=f"{min(horizon, NBAR_T_END):g}")
    lines += [
        "| controller | sup observed t_c [s] | Nbar (est.) | T_max [s] | paper (73) [s] "
        "| T_max / observed | lambda1 | lambda2 | mu |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for label in labels:
        s = ft[label]["summary"]
        b = ft[label]["bound"]
        if b is None:
            lines.append(
                f"| {label} | {fmt_time(s['settling_time_max'])} | - | none (asymptotic law) "
                "| - | - | - | - | - |"
            )
            continue
        ratio = s["t_max_over_observed"]
        lines.append(
            f"| {label} | {fmt_time(s['settling_time_max'])} | {fmt(b['nbar'])} "
            f"| {b['t_max']:.4g} | {b['t_max_paper']:.4g} "
            f"| {'-' if ratio is None else f'{ratio:.3g}'} | {b['lambda1']:.3g} "
            f"| {b['lambda2']:.3g} | {fmt(b['mu'])} |"
        )
    notes = ["", "Notes:", ""]
    bounded = [(label, ft[label]) for label in labels if ft[label]["bound"] is not None]
    if bounded:
        label, d = bounded[0]
        b, s = d["bound"], d["summary"]
        ratio = s["t_max_over_observed"]
        gap = "" if ratio is None else f", {ratio:.2g} times the sup observed for {label}"
        notes += template(
            "fixed_time_note_bound.md",
            lambda1=f"{b['lambda1']:.3g}",
            lambda2=f"{b['lambda2']:.3g}",
            t_max=f"{b['t_max']:.4g}",
            gap=gap,
        )
    notes += template("fixed_time_notes.md")
    lines += notes
    return "\n".join(lines)


def format_readme(out: Any, extras: bool, figures: bool) -> str:
    """Format the ``README.md`` of a results directory: the files and the next command.

    Parameters
    ----------
    out : str or pathlib.Path
        The results directory (as given to ``fxtc reproduce --out``).
    extras : bool
        Whether the extras were written.
    figures : bool
        Whether the figures were written.

    Returns
    -------
    str
        A Markdown document.
    """
    lines = template("results_readme.md", claims=f"fxtc claims --out {shlex.quote(str(out))}")
    if not extras:
        lines += ["", "The extras were skipped (`--no-extras`)."]
    if not figures:
        lines += ["", "The figures were skipped (`--no-figures`)."]
    return "\n".join(lines) + "\n"
