"""Summary of a sweep: a Markdown report and three figures.

* ``summary.md``: status (complete or not), the sweep, the classes of the runs
  (admissible, inadmissible, violated), settling-time statistics and worst-case margins;
* ``settling_times.png``: the distribution of ``t_c`` for the three bands;
* ``starts.png``: admissible and inadmissible starts over the first two swept quantities;
* ``margins.png``: the distributions of the worst state and barrier margins.

A run is *inadmissible* when the controller refused its first sample (``violation_k == 0``:
the law is undefined at that start, see ``docs/law.md`` §11), *violated* when it was stopped
later, and *admissible* when it reached ``t_end``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd  # type: ignore[import-untyped, unused-ignore]

from fxtc._atomic import write_text
from fxtc._figures import report_figure, save_report_figure

if TYPE_CHECKING:
    from fxtc.montecarlo.runner import SweepResult

__all__ = ["classify", "format_summary", "save_figures", "summarize", "write_report"]

_TC = ("t_c_0.05", "t_c_0.02", "t_c_0.01")
_COLORS = {"admissible": "tab:green", "violated": "tab:orange", "inadmissible": "tab:red"}


def classify(table: pd.DataFrame) -> pd.Series:
    """Class of every run.

    Parameters
    ----------
    table : pandas.DataFrame
        Rows with ``violation`` and ``violation_k``.

    Returns
    -------
    pandas.Series
        ``"admissible"``, ``"violated"`` or ``"inadmissible"`` per row.
    """
    if table.empty:
        return pd.Series([], dtype=object)
    stopped = table["violation"].notna()
    first = stopped & (pd.to_numeric(table["violation_k"], errors="coerce") == 0)
    out = pd.Series("admissible", index=table.index, dtype=object)
    out[stopped] = "violated"
    out[first] = "inadmissible"
    return out


def _stats(values: pd.Series) -> dict[str, float | int]:
    v = pd.to_numeric(values, errors="coerce").dropna()
    count = int(v.shape[0])
    if count == 0:
        return {"count": 0}
    std = float(v.std(ddof=1)) if count > 1 else math.nan
    return {
        "count": count,
        "mean": float(v.mean()),
        "std": std,
        "stderr": std / math.sqrt(count) if count > 1 else math.nan,
        "min": float(v.min()),
        "median": float(v.median()),
        "p95": float(v.quantile(0.95)),
        "max": float(v.max()),
    }


def summarize(result: SweepResult) -> dict[str, Any]:
    """Figures of the summary.

    Parameters
    ----------
    result : SweepResult
        A finished (or partial) sweep.

    Returns
    -------
    dict
        ``status``, ``runs``, ``n_runs``, ``classes`` (counts), ``state_exceeded``,
        ``non_finite``, ``settling`` (statistics per band), ``worst`` (the worst margins
        and their runs), ``elapsed``.
    """
    table = result.table
    classes = classify(table)
    counts = {k: int((classes == k).sum()) for k in ("admissible", "inadmissible", "violated")}
    worst: dict[str, Any] = {}
    for col, pick in (
        ("state_margin_min", "min"),
        ("barrier_margin_min", "min"),
        ("max_abs_z1_after_fault", "max"),
        ("u_min", "min"),
        ("u_max", "max"),
    ):
        if col in table.columns and not table.empty:
            values = pd.to_numeric(table[col], errors="coerce")
            if values.notna().any():
                idx = values.idxmin() if pick == "min" else values.idxmax()
                worst[col] = {"value": float(values[idx]), "run": int(table["run"][idx])}
    exceeded = 0
    if "state_margin_min" in table.columns and not table.empty:
        exceeded = int((pd.to_numeric(table["state_margin_min"], errors="coerce") <= 0).sum())
    return {
        "status": result.status,
        "runs": len(table),
        "n_runs": result.spec.n_runs,
        "blocks": len(result.blocks),
        "n_blocks": result.spec.n_blocks,
        "failed": dict(result.failed),
        "classes": counts,
        "state_exceeded": exceeded,
        "non_finite": int((~table["finite"].astype(bool)).sum()) if not table.empty else 0,
        "settling": {
            c: _stats(table[c][classes == "admissible"]) if c in table.columns else {"count": 0}
            for c in _TC
        },
        "worst": worst,
        "elapsed": result.elapsed,
    }


def _g(v: Any) -> str:
    if isinstance(v, float):
        return "n/a" if math.isnan(v) else f"{v:.4g}"
    return str(v)


def format_summary(result: SweepResult) -> str:
    """Format the Markdown summary.

    Parameters
    ----------
    result : SweepResult
        A finished (or partial) sweep; its figures come from :func:`summarize`.

    Returns
    -------
    str
        The text of ``summary.md``.
    """
    spec = result.spec
    s = summarize(result)
    scn = spec.scenario()
    lines = [f"# Monte Carlo: {scn.name}", ""]
    if s["status"] == "complete":
        lines.append(f"Status: **complete**, {s['runs']} runs.")
    elif s["status"] == "stopped":
        lines.append(
            f"Status: **stopped early** by the stop rule after {s['runs']} of {s['n_runs']} runs."
        )
    else:
        why = "interrupted" if result.interrupted else "failed blocks"
        lines.append(
            f"Status: **INCOMPLETE** ({why}): {s['runs']} of {s['n_runs']} runs, "
            f"{s['blocks']} of {s['n_blocks']} blocks."
        )
    for b, msg in sorted(s["failed"].items()):
        lines.append(f"- block {b}: {msg}")
    lines += [
        "",
        "## Sweep",
        "",
        f"- file: `{Path(spec.source).name}`, spec hash `{spec.hash}`",
        f"- method `{spec.method}`, n = {spec.n}, seed = {spec.seed}, {spec.n_runs} runs "
        f"in blocks of {spec.block_size}",
        f"- plant `{scn.plant_params.get('class', scn.example)}`, fault `{scn.fault}`"
        + (f" at T0 = {scn.T0:g} s" if scn.T0 is not None else "")
        + f", mode `{scn.mode}`, dt = {scn.dt:g} s, t_end = {scn.t_end:g} s",
    ]
    if spec.x0 is not None:
        d = spec.x0
        shape = (
            f"ball of radius {d.radius:g}"
            if d.domain == "ball"
            else "box of half-widths " + ", ".join(f"{h:g}" for h in d.half_width)
        )
        lines.append(f"- x0: {shape} around ({', '.join(f'{c:g}' for c in d.center)})")
    for v in spec.variables:
        rng = f"mean {v.a:g}, std {v.b:g}" if v.dist == "normal" else f"[{v.a:g}, {v.b:g}]"
        lines.append(f"- `{v.name}`: {v.dist} {rng}")
    c = s["classes"]
    lines += [
        "",
        "## Runs",
        "",
        "| class | runs | share |",
        "|---|---:|---:|",
    ]
    for k in ("admissible", "inadmissible", "violated"):
        share = c[k] / s["runs"] if s["runs"] else math.nan
        lines.append(f"| {k} | {c[k]} | {_g(share)} |")
    lines += [
        "",
        f"State constraint reached: {s['state_exceeded']} runs; non-finite: {s['non_finite']}.",
        "",
        "## Settling time of the admissible runs [s]",
        "",
        "| band | count | mean | std | stderr | min | median | p95 | max |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for col in _TC:
        st = s["settling"][col]
        cells = [_g(st.get(k, math.nan)) for k in ("mean", "std", "stderr", "min", "median")]
        cells += [_g(st.get(k, math.nan)) for k in ("p95", "max")]
        lines.append(f"| {col[4:]} | {st['count']} | " + " | ".join(cells) + " |")
    lines += ["", "## Worst cases", "", "| figure | value | run |", "|---|---:|---:|"]
    for col, w in s["worst"].items():
        lines.append(f"| {col} | {_g(w['value'])} | {w['run']} |")
    lines += ["", f"Wall time of this invocation: {s['elapsed']:.2f} s.", ""]
    return "\n".join(lines)


def _axes_columns(result: SweepResult) -> list[str]:
    cols = list(result.spec.columns)
    if len(cols) < 2:
        cols += [c for c in ("x0_1", "x0_2") if c not in cols and c in result.table.columns]
    return cols[:2]


def save_figures(result: SweepResult, out: str | Path) -> list[Path]:
    """Write the three figures.

    Parameters
    ----------
    result : SweepResult
        A finished (or partial) sweep.
    out : str or pathlib.Path
        Directory.

    Returns
    -------
    list of pathlib.Path
        ``settling_times.png``, ``starts.png``, ``margins.png`` (those that could be drawn).
    """
    out = Path(out)
    table = result.table
    written: list[Path] = []
    if table.empty:
        return written
    classes = classify(table)
    adm = classes == "admissible"

    fig = report_figure((6.4, 4.0))
    ax = fig.subplots()
    for col in _TC:
        v = pd.to_numeric(table.loc[adm, col], errors="coerce").dropna().to_numpy()
        if v.size:
            ax.hist(v, bins=min(50, max(5, int(np.sqrt(v.size)))), alpha=0.5, label=col[4:])
    ax.set_xlabel("settling time t_c [s]")
    ax.set_ylabel("runs")
    ax.set_title(f"Settling times ({int(adm.sum())} admissible runs)")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(title="band |z1| <")
    fig.tight_layout()
    written.append(save_report_figure(fig, out / "settling_times.png"))

    cols = _axes_columns(result)
    fig = report_figure((5.6, 4.8))
    ax = fig.subplots()
    for k, color in _COLORS.items():
        sel = classes == k
        if not sel.any():
            continue
        xs = table.loc[sel, cols[0]].to_numpy(dtype=float)
        ys = (
            table.loc[sel, cols[1]].to_numpy(dtype=float)
            if len(cols) > 1
            else np.zeros(int(sel.sum()))
        )
        ax.scatter(xs, ys, s=6, c=color, label=f"{k} ({int(sel.sum())})")
    ax.set_xlabel(cols[0])
    ax.set_ylabel(cols[1] if len(cols) > 1 else "")
    ax.set_title("Admissible and inadmissible starts")
    ax.legend(fontsize="small", markerscale=2)
    fig.tight_layout()
    written.append(save_report_figure(fig, out / "starts.png"))

    fig = report_figure((9.0, 3.8))
    axes = fig.subplots(1, 2)
    for ax, col, label in (
        (axes[0], "state_margin_min", "min_i (kc_i - max |x_i|)"),
        (axes[1], "barrier_margin_min", "min_i min_t (kb_i - |z_i|)"),
    ):
        v = pd.to_numeric(table[col], errors="coerce").dropna().to_numpy()
        if v.size:
            ax.hist(v, bins=min(50, max(5, int(np.sqrt(v.size)))), color="tab:blue")
            ax.axvline(float(v.min()), color="tab:red", ls="--", label=f"worst {v.min():.3g}")
            ax.legend(fontsize="small")
        ax.set_xlabel(label)
        ax.set_ylabel("runs")
    fig.suptitle("Worst-case margins per run")
    fig.tight_layout()
    written.append(save_report_figure(fig, out / "margins.png"))
    return written


def write_report(result: SweepResult, out: str | Path, figures: bool = True) -> list[Path]:
    """Write ``summary.md`` and (optionally) the figures.

    Parameters
    ----------
    result : SweepResult
        A finished (or partial) sweep, for :func:`format_summary` and :func:`save_figures`.
    out : str or pathlib.Path
        Directory (created if missing).
    figures : bool, optional
        Also write the PNG figures.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "summary.md"
    write_text(path, format_summary(result))
    written = [path]
    if figures:
        written += save_figures(result, out)
    return written
