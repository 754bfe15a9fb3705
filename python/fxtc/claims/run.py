"""One entry point for every study of :mod:`fxtc.claims`: :func:`run_claims`."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from fxtc import presets
from fxtc._atomic import write_text
from fxtc.claims import report
from fxtc.claims.admissible import admissible_sets
from fxtc.claims.band import band_diagnostic
from fxtc.claims.bound import fixed_time_residual
from fxtc.claims.robustness import robustness_studies
from fxtc.claims.settling import DEFAULT_V0, settling_sweep
from fxtc.claims.sweep import initial_error_sweep
from fxtc.claims.tuning import tune_all

__all__ = ["BUDGET", "run_claims"]

#: Configurations per controller family in the tuning study (``quick``: 8).
BUDGET = 256


def run_claims(out_dir: str | Path, *, quick: bool = False) -> dict[str, Any]:
    """Run every study and write its files into `out_dir`.

    Files: ``admissible.json``/``.png``, ``fixed_time.json`` (keys ``band_diagnostic``,
    ``initial_error_sweep``, ``bound``, ``settling_vs_v0`` added to an existing file),
    ``fixed_time_bands.png``, ``fixed_time_claims.md``, ``pareto.json``/``.md``/``.png``,
    ``robustness.json``/``.md`` and ``claims.json`` (the headline numbers and the wall time
    of each study).

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Output directory (created if needed).
    quick : bool, optional
        Small grids, budgets and horizons (seconds instead of minutes), for tests; the
        numbers are then not the documented ones.

    Returns
    -------
    dict
        The content of ``claims.json``: ``headline`` and ``wall_time`` (seconds per study
        and ``total``), ``quick``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    wall: dict[str, float] = {}
    t_all = time.perf_counter()

    t = time.perf_counter()
    grid = (9, 9) if quick else (41, 41)
    sets = admissible_sets(grid, horizon=0.2 if quick else 2.0)
    adm = report.write_admissible(out, sets)
    wall["admissible"] = time.perf_counter() - t

    t = time.perf_counter()
    if quick:
        band = band_diagnostic(
            ("compensated", "integral", "compensated, alpha = 0.999"), t_end=1.0, dt=1e-3
        )
        sweep = initial_error_sweep(
            ("paper", "dsc"), levels=(0.3, 0.9), x2_values=(0.0,), t_end=0.5, dt=1e-3
        )
        settling = settling_sweep(v0=DEFAULT_V0[::2], t_end=2.0, dt=1e-3)
    else:
        band = band_diagnostic()
        sweep = initial_error_sweep()
        settling = settling_sweep()
    bound = {
        mode: fixed_time_residual(presets.example_a_config(mode), [30.0], eps=0.1, theta_ideal=1.0)
        for mode in ("paper", "compensated")
    }
    report.write_fixed_time(out, band, sweep, bound, settling)
    wall["fixed_time"] = time.perf_counter() - t

    t = time.perf_counter()
    if quick:
        tuning = tune_all(8, ("compensated", "integral"), t_end=2.0, T0=1.0)
    else:
        tuning = tune_all(BUDGET)
    report.write_pareto(out, tuning)
    wall["tuning"] = time.perf_counter() - t

    t = time.perf_counter()
    rob = robustness_studies(quick=quick)
    report.write_robustness(out, rob)
    wall["robustness"] = time.perf_counter() - t
    wall["total"] = time.perf_counter() - t_all

    headline: dict[str, Any] = {
        "admissible_fraction": {
            k: v["fraction_admissible"]
            for k, v in adm["example_a"].items()
            if isinstance(v, dict) and "fraction_admissible" in v
        },
        "admissible_fraction_filter_init_state": (
            {m: s["fraction_admissible"] for m, s in adm["example_a"]["filter_init_state"].items()}
            if isinstance(adm["example_a"]["filter_init_state"], dict)
            else None
        ),
        "settling_vs_v0": {
            name: [d["slope_lower"], d["slope_upper"], d["classification"]]
            for name, d in settling["controllers"].items()
        },
        "band_diagnostic": {
            case: {name: d["verdict"] for name, d in fams.items()}
            for case, fams in band["cases"].items()
        },
        "pareto_best": {
            name: (
                None
                if d["best"] is None
                else {
                    "error": d["best"]["error"],
                    "total_variation": d["best"]["total_variation"],
                    "peak_u": d["best"]["peak_u"],
                    "feasible": d["feasible"],
                    "budget": d["budget"],
                }
            )
            for name, d in tuning["controllers"].items()
        },
        "noise_violation_rate": {
            "sigma": rob["example_a"]["noise"]["values"],
            **{
                name: c["violation_rate"]
                for name, c in rob["example_a"]["noise"]["controllers"].items()
            },
        },
    }
    doc = {"headline": headline, "wall_time": wall, "quick": quick}
    write_text(out / "claims.json", json.dumps(report._clean(doc), indent=2) + "\n")
    return doc
