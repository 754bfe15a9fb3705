"""Tests of fxtc.claims: bound, integral baseline, saturation, vectorised baselines, diagnostics."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fxtc import ConfigError, faults, plants, presets, simulate
from fxtc.baselines import example_a_baseline
from fxtc.claims import IntegralBaseline, Saturation, fixed_time_residual
from fxtc.claims.band import settling_times, time_per_efold
from fxtc.claims.batch import effort, run_batch
from fxtc.claims.controllers import run_family
from fxtc.claims.report import metrics_columns, metrics_meta, table1_header
from fxtc.claims.tuning import pareto_mask, sample_gains
from fxtc.simulation import Sine

REF = Sine(0.5, 1.0)


# ------------------------------------------------------------------------ the bound
def test_residual_bound_matches_the_documented_numbers() -> None:
    # docs/law.md section 7: conversion term (2n-1) lambda_1 (1-p) p^(p/(1-p)) = 0.0024576,
    # V_inf = 0.412 from it; Delta = 5.50, V_inf = 74.2 at eps = Theta = 0; 5.60, 74.8 at
    # eps = 0.1, Theta = 1.
    r = fixed_time_residual(presets.example_a("paper"), [30.0], eps=0.1, theta_ideal=1.0)
    assert r["delta_mu_term"] == pytest.approx(3 * 0.01 * 0.2 * 0.8**4, rel=1e-12)
    assert r["v_inf_mu_term"] == pytest.approx(0.4116, abs=1e-4)
    assert r["delta_floor"] == pytest.approx(1.0 + 4.5 + r["delta_mu_term"], rel=1e-12)
    assert r["v_inf_floor"] == pytest.approx(74.18, abs=0.01)
    assert r["delta"] == pytest.approx(5.60, abs=0.005)
    assert r["v_inf"] == pytest.approx(74.83, abs=0.01)
    assert r["z1_bound_over_kb1"] == 1.0  # vacuous: the barrier alone gives as much


def test_residual_bound_agrees_with_the_compiled_t_max() -> None:
    for mode in ("paper", "compensated"):
        ctrl = presets.example_a(mode)
        for nbar in (5.0, 30.0, 300.0):
            rust = ctrl.fixed_time_bound([nbar])
            py = fixed_time_residual(ctrl, [nbar])
            assert py["t_max"] == pytest.approx(rust["t_max"], rel=1e-12)
            assert py["t_max_paper"] == pytest.approx(rust["t_max_paper"], rel=1e-12)
            assert py["lambda1"] == pytest.approx(rust["lambda1"], rel=1e-12)
            assert py["mu"][0] == pytest.approx(float(np.asarray(rust["mu"])[0]), rel=1e-12)


def test_residual_bound_refuses_a_wrong_nbar() -> None:
    with pytest.raises(ValueError, match="nbar"):
        fixed_time_residual(presets.example_a("paper"), [1.0, 2.0])


# ------------------------------------------------------------------------ integral baseline
def test_integral_baseline_rejects_the_constant_offset_better_than_dsc() -> None:
    plant = plants.ExampleA(faults.Bias(faults.Abrupt(2.0), 20.0))
    dsc = simulate(plant, example_a_baseline("dsc"), [0.2, -0.3], 4.0, 1e-3, REF, progress=False)
    pi = IntegralBaseline([7.0, 40.0], [0.0, 200.0], [0.01])
    res = simulate(plant, pi, [0.2, -0.3], 4.0, 1e-3, REF, progress=False)
    e_dsc = dsc.metrics()["max_abs_z1_after_fault"]
    e_pi = res.metrics()["max_abs_z1_after_fault"]
    assert res.violation is None
    assert e_pi < 0.6 * e_dsc


def test_integral_baseline_with_zero_ki_is_dsc() -> None:
    plant = plants.ExampleA()
    a = simulate(plant, example_a_baseline("dsc"), [0.2, -0.3], 1.0, 1e-3, REF, progress=False)
    b = simulate(plant, IntegralBaseline([7.0, 40.0], [0.0, 0.0], [0.01]), [0.2, -0.3], 1.0,
                 1e-3, REF, progress=False)  # fmt: skip
    np.testing.assert_array_equal(a.u, b.u)


def test_integral_baseline_config_round_trip_and_errors() -> None:
    c = IntegralBaseline([1.0, 2.0], [0.5, 0.0], [0.02], feedforward=False)
    d = IntegralBaseline.from_config(c.to_config())
    assert d.to_config() == c.to_config()
    with pytest.raises(ConfigError, match=r"ki\[1\]"):
        IntegralBaseline([1.0, 2.0], [0.5, -1.0], [0.02])
    with pytest.raises(ConfigError, match="tau"):
        IntegralBaseline([1.0, 2.0], [0.5, 1.0], [])
    with pytest.raises(ValueError, match="x"):
        c.step([0.0], 0.0, 0.0, 0.0, 1e-3)


# ------------------------------------------------------------------------ saturation
def test_saturation_clips_and_composes() -> None:
    sat = Saturation(2.0)
    assert sat.apply(0.0, (0.0, 0.0), 5.0) == 2.0
    assert sat.apply(0.0, (0.0, 0.0), -5.0) == -2.0
    assert sat.apply(0.0, (0.0, 0.0), 1.5) == 1.5
    late = Saturation(1.0, T0=3.0)
    assert late.apply(2.0, (0.0, 0.0), 5.0) == 5.0 and late.onset == 3.0
    comp = faults.CompositeFault(faults.Bias(faults.Abrupt(0.0), 10.0), Saturation(3.0))
    assert comp.apply(1.0, (0.0, 0.0), 0.0) == 3.0
    many = Saturation(np.array([1.0, 2.0, np.inf]))
    out = many.apply_many(0.0, np.zeros((3, 2)), np.array([5.0, -5.0, 7.0]))
    np.testing.assert_array_equal(out, [1.0, -2.0, 7.0])
    assert many.select(1).limit == 2.0
    with pytest.raises(TypeError):
        many.apply(0.0, (0.0, 0.0), 1.0)
    with pytest.raises(ConfigError, match="limit"):
        Saturation(0.0)
    with pytest.raises(ConfigError, match=r"limit\[1\]"):
        Saturation([1.0, -1.0])


def test_saturation_limits_the_applied_input_in_a_closed_loop() -> None:
    seen: list[float] = []

    class Spy:
        onset = None

        def apply(self, t: float, x: object, u: float) -> float:
            seen.append(u)
            return u

    plant = plants.ExampleA(faults.CompositeFault(Saturation(5.0), Spy()))
    simulate(plant, presets.example_a("paper"), [0.2, -0.3], 0.05, 1e-3, REF, progress=False)
    assert max(abs(v) for v in seen) <= 5.0


# ------------------------------------------------------------------------ vectorised runs
@pytest.mark.parametrize("kind", ["dsc", "blf", "integral"])
def test_run_family_of_a_baseline_equals_the_scalar_controller(kind: str) -> None:
    plant = plants.ExampleA(faults.AdditiveFault(faults.Abrupt(0.5)))
    ctrl: Any
    if kind == "integral":
        ctrl = IntegralBaseline([7.0, 40.0], [3.0, 200.0], [0.01], kb=[0.6, 1.0])
        gains = {"k": [[7.0, 40.0]], "ki": [[3.0, 200.0]], "tau": [[0.01]], "kb": [[0.6, 1.0]]}
    else:
        ctrl = example_a_baseline(kind)
        cfg = ctrl.to_config()
        keys = ("k", "tau", "kb", "c") if kind == "blf" else ("k", "tau", "kb")
        gains = {k: [cfg[k]] for k in keys}
    res = simulate(plant, ctrl, [0.2, -0.3], 1.0, 1e-3, REF, progress=False)
    table = run_family(kind, plant, [0.2, -0.3], 1.0, 1e-3, REF, gains=gains, T0=0.5,
                       keep_z1=True)  # fmt: skip
    np.testing.assert_allclose(table.info["z1"][0], res.z[:, 0], rtol=0, atol=1e-12)
    m = res.metrics()
    assert table["error_after_fault"][0] == pytest.approx(m["max_abs_z1_after_fault"], abs=1e-12)
    peak, rms, tv = effort(res.t, res.u[None, :])
    assert table["peak_u"][0] == pytest.approx(peak[0], rel=1e-12)
    assert table["rms_u"][0] == pytest.approx(rms[0], rel=1e-12)
    assert table["total_variation"][0] == pytest.approx(tv[0], rel=1e-9)


def test_a_blf_batch_stops_only_the_violating_run() -> None:
    gains = {"k": [[5.0, 40.0], [5.0, 40.0]], "c": [[0.03, 0.2]] * 2,
             "kb": [[0.6, 1.0], [0.15, 1.0]], "tau": [[0.01]] * 2}  # fmt: skip
    table = run_family("blf", plants.ExampleA(), [0.2, -0.3], 0.2, 1e-3, REF, gains=gains,
                       T0=0.1)  # fmt: skip
    assert list(table["stopped"]) == [False, True]
    assert not table.feasible(100.0)[1] and table.feasible(100.0)[0]


def test_run_batch_matches_simulate_metrics() -> None:
    plant = plants.ExampleA(faults.AdditiveFault(faults.Abrupt(1.0)))
    ctrl = presets.example_a("compensated")
    res = simulate(plant, ctrl, [0.2, -0.3], 2.0, 1e-3, REF, progress=False)
    table = run_batch(plant, presets.example_a_config("compensated"), [0.2, -0.3], 2.0, 1e-3, REF,
                    overrides={"c1": [[2.0, 40.0], [4.0, 40.0]]})  # fmt: skip
    m = res.metrics()
    assert table["error_after_fault"][0] == pytest.approx(m["max_abs_z1_after_fault"], rel=1e-12)
    _, _, tv = effort(res.t, res.u[None, :])
    assert table["total_variation"][0] == pytest.approx(tv[0], rel=1e-9)
    assert table["error_after_fault"][1] != table["error_after_fault"][0]


def test_run_batch_keeps_z1_nan_from_the_stop_in_chunks() -> None:
    # The second start is refused at sample 4 (paper mode); chunks of one run each.
    x0 = [[0.2, -0.3], [0.5, -5.0]]
    cfg = presets.example_a_config("paper")
    table = run_batch(plants.ExampleA(), cfg, x0, 0.2, 1e-3, REF, chunk=1, keep_z1=True)
    res = simulate(plants.ExampleA(), presets.example_a("paper"), x0[0], 0.2, 1e-3, REF,
                   progress=False)  # fmt: skip
    z1, t = table.info["z1"], table.info["t"]
    assert z1.shape == (2, 201) and np.array_equal(t, res.t)
    np.testing.assert_array_equal(z1[0], res.z[:, 0])
    assert np.isfinite(z1[1, :4]).all() and np.isnan(z1[1, 4:]).all()
    assert list(table["stopped"]) == [False, True]


# ------------------------------------------------------------------------ diagnostics
def test_band_diagnostic_separates_exponential_from_finite_time() -> None:
    t = np.linspace(0.0, 5.0, 50001)
    expo = 0.2 * np.exp(-t / 0.5)
    # |z|^(1-a) falls linearly: finite time at t = 1
    fin = 0.2 * np.clip(1.0 - t, 0.0, None) ** (1.0 / 0.4)
    bands = list(np.geomspace(0.1, 1e-3, 9))
    e1 = time_per_efold(bands, settling_times(t, expo, bands))
    e2 = time_per_efold(bands, settling_times(t, fin, bands))
    assert all(v == pytest.approx(0.5, rel=0.01) for v in e1 if v is not None)
    assert e2[-1] is not None and e2[0] is not None and e2[-1] < 0.5 * e2[0]


def test_settling_times_never_and_nan() -> None:
    t = np.arange(5.0)
    assert settling_times(t, [0.5, 0.1, 0.01, 0.01, 0.2], [0.1]) == [None]
    assert settling_times(t, [0.5, 0.1, 0.01, 0.01, 0.01], [0.1]) == [2.0]
    assert settling_times(t, [0.0, np.nan, 0.0, 0.0, 0.0], [0.1]) == [2.0]
    assert time_per_efold([0.1, 0.01], [1.0, None]) == [None]


def test_pareto_mask() -> None:
    cost = np.array([[1.0, 5.0], [2.0, 2.0], [3.0, 3.0], [5.0, 1.0], [2.0, 2.0]])
    assert pareto_mask(cost).tolist() == [True, True, False, True, False]


def test_sample_gains_in_range_and_deterministic() -> None:
    g = sample_gains("blf", 16)
    assert g["k"].shape == (16, 2) and g["c"].shape == (16, 2)
    assert np.all(g["k"] >= np.array([1.0, 8.0]) - 1e-12)
    assert np.all(g["k"] <= np.array([25.0, 200.0]) + 1e-12)
    np.testing.assert_array_equal(g["k"], sample_gains("blf", 16)["k"])


def test_table1_header_labels_the_paper_rows_and_defines_columns() -> None:
    text = table1_header()
    rows = [ln for ln in text.splitlines() if ln.startswith("| [33]") or ln.startswith("| Ours")]
    assert len(rows) == 2 and all("as printed in the paper" in r for r in rows)
    for col in ("Max tracking error", "Error convergence time"):
        assert f"**{col}" in text
    cols = metrics_columns()
    for col in ("t_c(0.05)", "1 s..T0", "after T0", "u range", "state margin", "finite"):
        assert col in cols


def test_metrics_meta() -> None:
    cases = [
        {"name": "a", "example": "A", "dt": 1e-3},
        {"name": "em", "example": "electromechanical", "dt": 1e-4},
    ]
    meta = metrics_meta(cases)
    assert meta["dt"] == {"a": 1e-3, "em": 1e-4}
    assert meta["units"]["electromechanical"]["u"] == "V"
    assert "t_c" in meta["metrics"] and isinstance(meta["package_version"], str)
    json.dumps(meta)


@pytest.fixture(scope="module")
def quick_out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The files of ``fxtc claims --quick``, written once for the tests of this module."""
    from fxtc.claims.cli import add_subparser

    out = tmp_path_factory.mktemp("claims_quick")
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    add_subparser(sub)
    args = parser.parse_args(["claims", "--out", str(out), "--quick"])
    assert args.func(args) == 0
    return out


def _documented_sizes() -> dict[str, tuple[str, str]]:
    """The study-size table of docs/analysis.md: row name to (full, quick)."""
    text = (Path(__file__).resolve().parents[1] / "docs" / "analysis.md").read_text("utf-8")
    head = "| study | full | quick |"
    assert head in text
    rows: dict[str, tuple[str, str]] = {}
    for line in text.split(head, 1)[1].splitlines()[2:]:
        if not line.startswith("|"):
            break
        name, full, quick = (c.strip() for c in line.strip("|").split("|"))
        rows[name] = (full, quick)
    return rows


def test_quick_study_sizes_are_the_documented_ones(quick_out: Path) -> None:
    docs = {k: v[1] for k, v in _documented_sizes().items()}
    adm = json.loads((quick_out / "admissible.json").read_text())["example_a"]["paper"]
    ft = json.loads((quick_out / "fixed_time.json").read_text())
    band, sweep = ft["band_diagnostic"], ft["initial_error_sweep"]
    settling = ft["settling_vs_v0"]
    par = json.loads((quick_out / "pareto.json").read_text())
    rob = json.loads((quick_out / "robustness.json").read_text())
    ex, em, setup = rob["example_a"], rob["electromechanical"], rob["setup"]

    def n(v: float) -> str:
        return f"{v:g}"

    seen = {
        "admissible grid, horizon": f"{adm['grid'][0]} x {adm['grid'][1]}, {n(adm['horizon'])} s",
        "band diagnostic: controllers, starts, horizon": (
            f"{len(band['cases']['tracking'])}, {len(band['starts'])}, {n(band['t_end'])} s"
        ),
        "initial-error sweep: controllers, starts, horizon": (
            f"{len(sweep['controllers'])}, {len(sweep['starts'])}, {n(sweep['t_end'])} s"
        ),
        "settling against V(0): controllers, V(0) values": (
            f"{len(settling['controllers'])}, {len(settling['controllers']['paper']['v0'])}"
        ),
        "tuning: families, configurations each": f"{len(par['controllers'])}, {par['budget']}",
        "Example A robustness: noise levels, seeds": (
            f"{len(ex['noise']['values'])}, {ex['noise']['runs_per_value']}"
        ),
        "Example A robustness: sampling periods, saturation limits": (
            f"{len(ex['sampling']['values'])}, {len(ex['saturation']['values'])}"
        ),
        "Example A robustness: bias, loss, stuck values": ", ".join(
            str(len(ex[k]["values"])) for k in ("bias", "loss_of_effectiveness", "stuck")
        ),
        "Example A robustness: horizon": f"{n(setup['example_a']['t_end'])} s",
        "EM robustness: mismatch points, noise levels, periods, limits": ", ".join(
            str(len(em[k]["values"])) for k in ("mismatch", "noise", "sampling", "saturation")
        ),
        "EM robustness: horizon": f"{n(setup['electromechanical']['t_end'])} s",
    }
    assert seen == docs
    for name, d in par["controllers"].items():
        assert d["budget"] == par["budget"] == len(par["samples"][name]["error"]), name


def test_claims_command_quick(quick_out: Path) -> None:
    out = quick_out
    adm = json.loads((out / "admissible.json").read_text())
    for mode in ("paper", "compensated"):
        d = adm["example_a"][mode]
        assert 0.0 < d["fraction_admissible"] < 1.0 and d["grid"] == [9, 9]
        assert "fraction_admissible_exceeding_x_bounds" in d
    from fxtc.claims.admissible import filter_init_supported

    if filter_init_supported():  # s_i(0) = x_i(0): every start inside the box is accepted
        for mode in ("paper", "compensated"):
            assert adm["example_a"]["filter_init_state"][mode]["fraction_admissible"] == 1.0
    ft = json.loads((out / "fixed_time.json").read_text())
    band = ft["band_diagnostic"]
    assert set(band["cases"]) == {"tracking", "regulation"} and len(band["starts"]) >= 5
    for case, fams in band["cases"].items():
        assert not fams["integral"]["verdict"].startswith("finite-time"), case
        for name, d in fams.items():
            assert len(d["runs"]) == len(band["starts"]), name
            for r in d["runs"]:
                assert len(r["time_per_efold"]) == len(band["bands"]) - 1 == len(r["t_c"]) - 1
                kept = [v for v in r["time_per_efold_above_floor"] if v is not None]
                assert set(kept) <= set(r["time_per_efold"])
    settling = ft["settling_vs_v0"]["controllers"]
    assert set(settling) == {"paper", "compensated", "dsc", "blf", "integral"}
    for name, d in settling.items():
        assert d["decades"] > 3.0 and len(d["t_c"]) == len(d["v0"]) == 9, name
        assert d["classification"] in ft["settling_vs_v0"]["classes"], name
    assert settling["integral"]["classification"] == "exponential"
    par = json.loads((out / "pareto.json").read_text())
    for d in par["controllers"].values():
        assert d["budget"] == 8
        for e in d["front"]:
            assert {"error", "total_variation", "margin", "gains"} <= set(e)
            assert e["peak_u"] <= par["u_limit"] and e["margin"] > 0
    rob = json.loads((out / "robustness.json").read_text())
    assert set(rob["example_a"]) >= {"noise", "sampling", "saturation", "bias",
                                     "loss_of_effectiveness", "stuck"}  # fmt: skip
    assert set(rob["electromechanical"]) >= {"mismatch", "noise", "saturation", "sampling"}
    for f in ("admissible.png", "fixed_time_bands.png", "pareto.png", "pareto.md", "robustness.md"):
        assert (out / f).stat().st_size > 0
    # the verdict files state their limits (docs/results.md): no fixed-time or fairness claim
    from fxtc.claims.report import BAND_CAVEAT, BOUND_CAVEAT, PARETO_CAVEAT

    ft_md = (out / "fixed_time_claims.md").read_text(encoding="utf-8")
    assert BAND_CAVEAT in ft_md and "not fixed time" in BAND_CAVEAT
    assert BOUND_CAVEAT in ft_md and "Not established" in BOUND_CAVEAT
    assert "| integral | 3.6 |" in ft_md and "| exponential |" in ft_md
    pareto_md = (out / "pareto.md").read_text(encoding="utf-8")
    assert PARETO_CAVEAT in pareto_md and "Not a budget-fair" in PARETO_CAVEAT
    assert "fair" not in pareto_md.replace(PARETO_CAVEAT, "").lower()
    assert not math.isnan(json.loads((out / "claims.json").read_text())["wall_time"]["total"])


def test_noise_and_mismatch_wrappers_are_exact_at_zero() -> None:
    from fxtc.claims.robustness import MismatchedCoordinates, NoisyMeasurement

    cfg = presets.electromechanical_config("paper")
    em = plants.Electromechanical(faults.AdditiveFault(faults.Abrupt(0.02)))
    x0 = [0.2, 0.0, 0.0]
    base = run_batch(em, cfg, x0, 0.05, 1e-4, REF, m=2)
    same = run_batch(
        MismatchedCoordinates(em, [1.0, 0.8], [1.0, 1.2]), cfg, x0, 0.05, 1e-4, REF, m=2
    )
    noisy = run_batch(NoisyMeasurement(em, [0.0, 1e-3]), cfg, x0, 0.05, 1e-4, REF, m=2)
    for table in (same, noisy):
        assert table["error_after_fault"][0] == base["error_after_fault"][0]
        assert table["peak_u"][0] == base["peak_u"][0]
        assert table["peak_u"][1] != base["peak_u"][0]
    assert base["tracking_error_after_fault"][0] == pytest.approx(
        base["error_after_fault"][0], rel=1e-12
    )


def test_admissible_sets_agree_with_the_feasibility_module() -> None:
    from fxtc.claims.admissible import admissible_sets
    from fxtc.feasibility import example_a_admissible

    ours = admissible_sets((9, 7), horizon=0.3)["virtual"]
    ref = example_a_admissible((9, 7), horizon=0.3)
    for mode in ("paper", "compensated"):
        _, aset = ours[mode]
        np.testing.assert_array_equal(aset.admissible, ref[mode].admissible)
        np.testing.assert_array_equal(aset.exceeds, ref[mode].exceeds)
        np.testing.assert_array_equal(aset.violated, ref[mode].violated)


def test_integral_baseline_raises_what_every_controller_raises() -> None:
    from fxtc.errors import InputError
    from fxtc.protocol import PythonController, StepController

    pi = IntegralBaseline([7.0, 40.0], [0.0, 200.0], [0.01])
    assert isinstance(pi, PythonController) and isinstance(pi, StepController)
    ctrl = presets.example_a()
    for bad, error in (
        ((["a", 0.0], 0.0, 0.0, 0.0, 1e-3), TypeError),
        (([0.1, 0.0, 0.0], 0.0, 0.0, 0.0, 1e-3), InputError),
        (([0.1, 0.0], math.nan, 0.0, 0.0, 1e-3), InputError),
        (([0.1, 0.0], 0.0, 0.0, 0.0, 0.0), InputError),
    ):
        with pytest.raises(error):
            ctrl.step(*bad)
        with pytest.raises(error):
            pi.step(*bad)
    assert not pi.initialized and pi.z.tolist() == [0.0, 0.0]
