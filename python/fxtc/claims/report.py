"""Writing the result files of ``fxtc claims``, and the honest headers of the study files.

:func:`table1_header` and :func:`metrics_meta` are for the study that writes ``table1.md``
and ``metrics.json`` (``fxtc reproduce``): the first labels the paper's printed rows and
defines every column, the second is the top-level ``"meta"`` of ``metrics.json``.
"""

from __future__ import annotations

import json
import math
import subprocess
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

import fxtc
from fxtc._atomic import write_text
from fxtc._figures import report_figure, save_report_figure
from fxtc.claims.band import markdown as band_markdown
from fxtc.claims.settling import markdown as settling_markdown
from fxtc.feasibility import plot_admissible_set

__all__ = [
    "BAND_CAVEAT",
    "BOUND_CAVEAT",
    "METRIC_DEFINITIONS",
    "PAPER_TABLE_I_ROWS",
    "PARETO_CAVEAT",
    "git_commit",
    "metrics_columns",
    "metrics_meta",
    "table1_header",
    "write_admissible",
    "write_fixed_time",
    "write_pareto",
    "write_robustness",
]

#: The paper's Table I as printed: ``(method, max tracking error, convergence time)``.
PAPER_TABLE_I_ROWS: tuple[tuple[str, str, str], ...] = (
    ("[33] (as printed in the paper)", "1.25", "-"),
    ("Ours (as printed in the paper)", "0.3", "0.43"),
)

#: Definitions of the metrics of ``metrics.json`` and ``table1.md``.
METRIC_DEFINITIONS: dict[str, str] = {
    "t_c": (
        "t_c(thr): first sample time after which |z1| < thr holds until the fault onset T0 "
        "(end of the run without fault), for thr = 0.05, 0.02, 0.01; null: never"
    ),
    "max_abs_z1": "max |z1| = max |x1 - xd| over the whole run (includes the initial error)",
    "max_abs_z1_1s_to_fault": "max |z1| over 1 s <= t < T0 (steady error before the fault)",
    "max_abs_z1_after_fault": "max |z1| over t >= T0 (error after the fault)",
    "u_min": "min of the physical input over the run (Example A: u; EM: voltage V)",
    "u_max": "max of the physical input over the run",
    "state_margin": "kc_i - max_t |x_i| per state, physical units (> 0: constraint holds)",
    "barrier_margin": "min_t (kb_i - |z_i|) per stage, controller units (> 0: barrier holds)",
    "violation": "null, or the text of the error that stopped the run",
    "finite": "every recorded signal is finite",
}

#: The limit of the band diagnostic, written under its table in ``fixed_time_claims.md``.
BAND_CAVEAT = (
    "This diagnostic tests finite-time behaviour, not fixed time (uniformity in V(0)), and is "
    "no evidence of fixed time. A linear controller shows the same fall as its error nears a "
    "zero crossing, or from one start by the mix of its modes: only a monotone fall before "
    "the first zero crossing from every start, which the alpha -> 1 control flattens, counts."
)

#: The limits of the bound, written above its table in ``fixed_time_claims.md``.
BOUND_CAVEAT = (
    "Not established for alpha < 1: no finite Nbar exists (the derivative of |z|^alpha is "
    "unbounded at z = 0), so these figures assume one. Vacuous even then: Delta >= "
    "sum a_i^2/2 + varsigma/2 whatever eps and Theta are, and its conversion term "
    "(2n-1) lambda_1 (1-p) p^(p/(1-p)) is small (docs/law.md section 7)."
)

#: The limits of the tuning study, written at the top of ``pareto.md``.
PARETO_CAVEAT = (
    "Not a budget-fair comparison: every family gets the same number of configurations, but "
    "the law's search covers c1, c2, c3 only (not a, gamma or its other gains), and each "
    "family is tuned and evaluated on the same single scenario. It does not show which "
    "design is better."
)

#: Units of the signals.
UNITS: dict[str, dict[str, str]] = {
    "A": {"x1": "-", "x2": "-", "u": "-", "t": "s"},
    "electromechanical": {"x1": "rad", "x2": "rad/s", "x3": "A", "u": "V", "t": "s"},
}


def git_commit(root: str | Path | None = None) -> str | None:
    """Return the git commit of the source tree, when it is a git checkout.

    Parameters
    ----------
    root : path, optional
        A directory inside the tree (default: this package's directory).

    Returns
    -------
    str or None
        The full commit hash, ``None`` if git or the repository is unavailable.
    """
    where = Path(root) if root is not None else Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=where, capture_output=True, text=True,
            timeout=5, check=False,
        )  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return None
    text = out.stdout.strip()
    return text if out.returncode == 0 and text else None


def metrics_meta(cases: Sequence[Any]) -> dict[str, Any]:
    """Return the top-level ``"meta"`` of ``metrics.json``.

    Parameters
    ----------
    cases : sequence
        The study's cases (objects or mappings with ``name``, ``example`` and ``dt``).

    Returns
    -------
    dict
        ``package_version``, ``git_commit`` (``None`` when unknown), ``dt`` (per case name),
        ``units`` (per example), ``metrics`` (definitions), ``sampling`` (the sampled-data
        semantics in one sentence).
    """

    def get(c: Any, key: str) -> Any:
        return c.get(key) if isinstance(c, Mapping) else getattr(c, key, None)

    return {
        "package_version": fxtc.__version__,
        "git_commit": git_commit(),
        "dt": {str(get(c, "name")): get(c, "dt") for c in cases},
        "units": {str(get(c, "example")): UNITS.get(str(get(c, "example")), {}) for c in cases},
        "metrics": dict(METRIC_DEFINITIONS),
        "sampling": (
            "one controller call per sample, zero-order hold, one classical RK4 step of the "
            "plant per sample"
        ),
    }


def table1_header() -> str:
    """Return the head of ``table1.md``: title, column definitions, the paper's rows.

    Returns
    -------
    str
        Markdown ending with the paper's rows; the study appends its own rows
        (``| This reproduction: ... |``) to the same table.
    """
    lines = [
        "# Table I: tracking performance comparison",
        "",
        "Columns:",
        "",
        "* **Method**: the rows marked *as printed in the paper* are copied from the paper's",
        "  Table I; they were not computed here. The other rows are this reproduction.",
        "* **Max tracking error**: max |z1| = max |x1 - xd| over the whole run. For this",
        "  reproduction it is the initial error |x1(0) - xd(0)| = 0.2 (nothing overshoots it).",
        "* **Error convergence time [s]**: the paper gives no definition. This reproduction",
        "  reports t_c(thr), the first time after which |z1| < thr holds until the fault onset",
        "  T0, for thr = 0.05 / 0.02 / 0.01 (never = not reached before T0).",
        "",
        "| Method | Max tracking error | Error convergence time [s] |",
        "|---|---|---|",
    ]
    lines += [f"| {m} | {e} | {t} |" for m, e, t in PAPER_TABLE_I_ROWS]
    return "\n".join(lines)


def metrics_columns() -> str:
    """Return the definitions of the columns of the all-cases table of ``table1.md``.

    Returns
    -------
    str
        A Markdown bullet list, one item per column of the table
        ``| case | mode | t_c(0.05) | ... | violation | finite |``.
    """
    items = [
        ("case", "example (A or EM), fault profile and onset T0, initial state of EM"),
        ("mode", "the law's mode, paper or compensated (`docs/law.md` §9)"),
        (
            "t_c(0.05), t_c(0.02), t_c(0.01)",
            "first sample time [s] after which abs(z1) < thr holds until T0; never: not "
            "reached before T0",
        ),
        ("max abs z1", "max abs(x1 - xd) over the whole run (the initial error included)"),
        ("1 s..T0", "max abs(z1) over 1 s <= t < T0, the steady error before the fault"),
        ("after T0", "max abs(z1) over t >= T0, the error after the fault"),
        ("u range", "[min, max] of the physical input over the run (Example A: u; EM: V in V)"),
        (
            "state margin",
            "kc_i - max_t abs(x_i) per state, physical units (EM: rad, rad/s, A); > 0: the "
            "state constraint holds",
        ),
        ("barrier margin", "min_t (kb_i - abs(z_i)) per stage; > 0: no barrier was reached"),
        ("violation", "no, or the error that stopped the run"),
        ("finite", "every recorded signal is finite"),
    ]
    return "\n".join(f"* **{name}**: {text}." for name, text in items)


# ---------------------------------------------------------------------------- writers
def _clean(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_clean(x) for x in v]
    if isinstance(v, np.ndarray):
        return _clean(v.tolist())
    if isinstance(v, np.generic):
        return _clean(v.item())
    if isinstance(v, float) and not math.isfinite(v):
        return None if math.isnan(v) else ("inf" if v > 0 else "-inf")
    return v


def _dump(path: Path, data: Any) -> None:
    write_text(path, json.dumps(_clean(data), indent=2) + "\n")


def _f(v: Any, digits: int = 3) -> str:
    if v is None:
        return "-"
    if isinstance(v, str):
        return v
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    return f"{v:.{digits}g}"


def _table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> list[str]:
    """Return the lines of a Markdown table: the header, its rule and one line per row."""
    lines = ["| " + " | ".join(header) + " |", "|---" * len(header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines


_F = TypeVar("_F", bound=Callable[..., Any])


def _writer(**inputs: str) -> Callable[[_F], _F]:
    """Append the sections of a writer to its docstring: ``out``, its inputs, the document.

    Parameters
    ----------
    **inputs : str
        The description of each mapping the writer takes after ``out``, in order.

    Returns
    -------
    callable
        The decorator; it returns the writer itself, its ``__doc__`` completed.
    """
    lines = ["Parameters", "----------", "out : pathlib.Path", "    Output directory."]
    for name, text in inputs.items():
        lines += [f"{name} : mapping", f"    {text}"]
    lines += ["", "Returns", "-------", "dict", "    The JSON document."]
    sections = "\n".join(f"    {line}" if line else "" for line in lines)

    def decorate(fn: _F) -> _F:
        fn.__doc__ = (fn.__doc__ or "").rstrip() + "\n\n" + sections + "\n"
        return fn

    return decorate


@_writer(sets="Output of :func:`fxtc.claims.admissible.admissible_sets`.")
def write_admissible(out: Path, sets: Mapping[str, Any]) -> dict[str, Any]:
    """Write ``admissible.json`` and ``admissible.png``."""
    doc: dict[str, Any] = {"example_a": {}}
    virt = sets["virtual"]
    for mode, (summary, _) in virt.items():
        doc["example_a"][mode] = summary
    if "state" in sets:
        doc["example_a"]["filter_init_state"] = {m: s for m, (s, _) in sets["state"].items()}
    else:
        doc["example_a"]["filter_init_state"] = "not available in the installed core"
    rows = len(sets)
    fig = report_figure((10, 4.2 * rows), layout="constrained")
    axes = fig.subplots(rows, 2, squeeze=False)
    for r, init in enumerate(sets):
        for c, mode in enumerate(("paper", "compensated")):
            summary, aset = sets[init][mode]
            exc = summary["fraction_admissible_exceeding_x_bounds"]
            title = (
                f"{mode} mode, filter_init = {init}:\n"
                f"{100 * summary['fraction_admissible']:.0f} % admissible"
                + (f", {100 * exc:.0f} % of them leave the box" if exc is not None else "")
            )
            plot_admissible_set(aset, ax=axes[r][c], title=title)
    save_report_figure(fig, out / "admissible.png")
    _dump(out / "admissible.json", doc)
    return doc


@_writer(
    band="Output of :func:`fxtc.claims.band.band_diagnostic`.",
    sweep="Output of :func:`fxtc.claims.sweep.initial_error_sweep`.",
    bound="Per mode, output of :func:`fxtc.claims.bound.fixed_time_residual`.",
    settling="Output of :func:`fxtc.claims.settling.settling_sweep`.",
)
def write_fixed_time(
    out: Path,
    band: Mapping[str, Any],
    sweep: Mapping[str, Any],
    bound: Mapping[str, Any],
    settling: Mapping[str, Any],
) -> dict[str, Any]:
    """Add the fixed-time studies and the bound to ``fixed_time.json``.

    An existing ``fixed_time.json`` (written by ``fxtc reproduce``) keeps its keys; the
    keys ``band_diagnostic``, ``initial_error_sweep``, ``bound`` and ``settling_vs_v0`` are
    added or replaced.
    Also writes ``fixed_time_bands.png`` and ``fixed_time_claims.md``.
    """
    path = out / "fixed_time.json"
    doc: dict[str, Any] = {}
    if path.exists():
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            doc = {}
    doc["band_diagnostic"] = dict(band)
    doc["initial_error_sweep"] = dict(sweep)
    doc["bound"] = dict(bound)
    doc["settling_vs_v0"] = dict(settling)
    _dump(path, doc)

    fig = report_figure((10, 7.5), layout="constrained")
    axes = fig.subplots(2, 2)
    b = np.array(band["bands"])
    for row, (case, fams) in zip(axes, band["cases"].items(), strict=True):
        for name, d in fams.items():
            run = d["runs"][0]
            tc = np.array([np.nan if v is None else v for v in run["t_c"]])
            ef = np.array([np.nan if v is None else v for v in run["time_per_efold"]])
            row[0].semilogx(b, tc, "o-", ms=3, label=name)
            row[1].loglog(np.sqrt(b[:-1] * b[1:]), ef, "o-", ms=3, label=name)
        for ax in row:
            ax.invert_xaxis()
            ax.set_xlabel("band b (abs(z1) < b)")
            ax.grid(True, which="both", alpha=0.3)
        row[0].set_ylabel("settling time t_c(b) [s]")
        row[1].set_ylabel("time per e-fold [s]")
        row[0].set_title(f"{case}, x(0) = {band['starts'][0]}, dt = {band['dt']:g}", fontsize=9)
        row[1].set_title("constant: exponential; falling: finite time (not fixed time)", fontsize=9)
    axes[0][0].legend(fontsize=7)
    save_report_figure(fig, out / "fixed_time_bands.png")

    lines = ["# Fixed-time evidence", "", *band_markdown(band), "", BAND_CAVEAT, ""]
    lines += [
        "",
        "## Initial-error sweep from common plant states",
        "",
        f"Starts: x1(0) = +-rho 0.6, x2(0) in {{-0.5, 0, 0.5}}, all inside the box; "
        f"t_c({sweep['threshold']}), {sweep['t_end']} s at dt = {sweep['dt']:g}.",
        "",
    ]
    outcomes = ("refused", "stopped", "left the box", "settled")
    sweep_rows = []
    for name, d in sweep["controllers"].items():
        s = d["summary"]
        counts = [str(s["counts"].get(k, 0)) for k in outcomes]
        per = ", ".join(f"{k}: {_f(v)}" for k, v in s["t_c_max_per_level"].items())
        sweep_rows.append([name, *counts, _f(s["t_c_max"]), per])
    lines += _table(["controller", *outcomes, "max t_c [s]", "max t_c per rho"], sweep_rows)
    lines += ["", *settling_markdown(settling)]
    lines += ["", "## The bound of the analysis", "", BOUND_CAVEAT, ""]
    bound_rows = []
    for mode, b in bound.items():
        nbar = ", ".join(_f(v) for v in b["nbar"])
        bound_rows.append(
            [mode, nbar, _f(b["t_max"], 4), _f(b["t_max_paper"], 4)]
            + [_f(b[k]) for k in ("delta_mu_term", "v_inf_mu_term", "delta_floor", "v_inf_floor")]
            + [_f(b["z1_bound_over_kb1"], 6)]
        )
    lines += _table(
        [
            "mode",
            "Nbar",
            "T_max [s]",
            "T_max as printed (73) [s]",
            "Delta, conversion term alone",
            "V_inf from it",
            "Delta at eps = Theta = 0",
            "V_inf",
            "(72) bound / kb1",
        ],
        bound_rows,
    )
    write_text(out / "fixed_time_claims.md", "\n".join(lines) + "\n")
    return doc


@_writer(tuning="Output of :func:`fxtc.claims.tuning.tune_all`.")
def write_pareto(out: Path, tuning: Mapping[str, Any]) -> dict[str, Any]:
    """Write ``pareto.json``, ``pareto.md`` and ``pareto.png``."""
    ctrls = tuning["controllers"]
    doc = {
        "controllers": {
            name: {k: v for k, v in d.items() if k != "all"} for name, d in ctrls.items()
        },
        "u_limit": tuning["u_limit"],
        "budget": tuning["budget"],
        "setup": tuning["setup"],
        "constraints": "not stopped, every state and barrier margin > 0, peak |u| <= u_limit",
        "samples": {name: d["all"] for name, d in ctrls.items()},
    }
    _dump(out / "pareto.json", doc)
    fig = report_figure((11, 4.3), layout="constrained")
    a1, a2 = fig.subplots(1, 2)
    for name, d in ctrls.items():
        al = d["all"]
        ok = np.array(al["feasible"], dtype=bool)
        err = np.array([np.nan if v is None else v for v in al["error"]])
        tv = np.array(al["total_variation"])
        mg = np.array([np.nan if v is None else v for v in al["margin"]])
        (line,) = a1.plot(
            [e["total_variation"] for e in d["front"]], [e["error"] for e in d["front"]],
            "o-", ms=3, label=f"{name} ({d['feasible']}/{d['budget']} feasible)",
        )  # fmt: skip
        a1.scatter(tv[ok], err[ok], s=4, alpha=0.25, color=line.get_color())
        a2.plot(
            [e["margin"] for e in d["front_margin"]], [e["error"] for e in d["front_margin"]],
            "o-", ms=3, color=line.get_color(), label=name,
        )  # fmt: skip
        a2.scatter(mg[ok], err[ok], s=4, alpha=0.25, color=line.get_color())
    a1.set_xscale("log")
    a1.set_yscale("log")
    a2.set_yscale("log")
    a1.set_xlabel("total variation of u on [1 s, 20 s]")
    a2.set_xlabel("minimum state margin")
    for ax in (a1, a2):
        ax.set_ylabel("max |z1| after the fault")
        ax.grid(True, which="both", alpha=0.3)
    a1.legend(fontsize=7)
    a1.set_title(f"Pareto fronts, equal budget, |u| <= {tuning['u_limit']:g}", fontsize=9)
    save_report_figure(fig, out / "pareto.png")

    lines = [
        "# Baselines: equal-count tuning and Pareto fronts",
        "",
        PARETO_CAVEAT,
        "",
        f"Setup: {tuning['setup']}.",
        f"Constraints: {doc['constraints']} (u_limit = {tuning['u_limit']:g}).",
        "Effort three ways: peak |u| and RMS u over the whole run, total variation (TV) of u",
        "over t >= 1 s. Error: max |z1| after the fault onset.",
        "",
    ]
    effort = ("error", "total_variation", "peak_u", "rms_u", "margin")
    best_rows = []
    for name, d in ctrls.items():
        b = d["best"]
        if b is None:
            best_rows.append(
                [name, str(d["budget"]), "0", f"{d['wall_time']:.1f}", *["-"] * 6, "0, 0"]
            )
            continue
        low = min(d["front"], key=lambda e: e["total_variation"]) if d["front"] else None
        lowest = f"{_f(low['total_variation'])} ({_f(low['error'])})" if low else "- (-)"
        best_rows.append(
            [name, str(d["budget"]), str(d["feasible"]), f"{d['wall_time']:.1f}"]
            + [_f(b[k]) for k in effort]
            + [lowest, f"{len(d['front'])}, {len(d['front_margin'])}"]
        )
    lines += _table(
        [
            "controller",
            "budget",
            "feasible",
            "wall [s]",
            "best error",
            "its TV",
            "its peak abs u",
            "its RMS u",
            "its margin",
            "lowest TV on the front (its error)",
            "front sizes (TV, margin)",
        ],
        best_rows,
    )
    lines += ["", "## Fronts (error against total variation)", ""]
    for name, d in ctrls.items():
        front_rows = []
        for e in d["front"]:
            gains = "; ".join(
                f"{k} = [" + ", ".join(f"{x:.3g}" for x in v) + "]" for k, v in e["gains"].items()
            )
            front_rows.append([*(_f(e[k]) for k in effort), gains])
        lines += [f"### {name}", ""]
        lines += _table(["error", "TV", "peak abs u", "RMS u", "margin", "gains"], front_rows)
        lines.append("")
    write_text(out / "pareto.md", "\n".join(lines))
    return doc


@_writer(rob="Output of :func:`fxtc.claims.robustness.robustness_studies`.")
def write_robustness(out: Path, rob: Mapping[str, Any]) -> dict[str, Any]:
    """Write ``robustness.json`` and ``robustness.md``."""
    _dump(out / "robustness.json", rob)
    lines = [
        "# Robustness",
        "",
        "Per study and controller: violation rate (share of runs stopped by the controller or",
        "reaching a state bound) / median max abs(x1 - xd) after the onset, true state / median",
        "max abs(z1) on [1 s, onset) / median total variation of u over t >= 1 s (medians over",
        "the runs not stopped; - : none). Setup: " + json.dumps(_clean(rob["setup"])),
        "",
    ]
    for example, studies in (
        ("Example A", rob["example_a"]),
        ("Electromechanical", rob["electromechanical"]),
    ):
        lines += [f"## {example}", ""]
        for sname, st in studies.items():
            fams = list(st["controllers"])
            rows = []
            for j, val in enumerate(st["values"]):
                cells = []
                for fam in fams:
                    c = st["controllers"][fam]
                    cells.append(
                        f"{_f(c['violation_rate'][j], 2)} / "
                        f"{_f(c['tracking_error_after_fault'][j])} / "
                        f"{_f(c['error_before_fault'][j])} / {_f(c['total_variation'][j])}"
                    )
                shown = val if isinstance(val, list) else _f(float(val))
                rows.append([str(shown), *cells])
            lines += [f"### {sname}: {st.get('parameter', '')}", ""]
            lines += [*_table(["value", *fams], rows), ""]
    write_text(out / "robustness.md", "\n".join(lines))
    return dict(rob)
