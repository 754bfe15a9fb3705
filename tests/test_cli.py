"""End-to-end command line: ``fxtc reproduce`` and ``fxtc simulate``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from fxtc import cli
from fxtc.reproduce import (
    BASELINE_VARIANTS,
    EXTRA_OUTPUTS,
    FT_CONTROLLERS,
    FT_LEVELS,
    METRIC_KEYS,
    default_cases,
)

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _check_case_schema(case: dict) -> None:
    assert list(case) == list(METRIC_KEYS)
    assert case["example"] in ("A", "electromechanical")
    assert case["fault"] in ("incipient", "abrupt")
    assert case["mode"] in ("paper", "compensated")
    assert isinstance(case["dt"], float) and isinstance(case["T0"], float)
    assert list(case["t_c"]) == ["0.05", "0.02", "0.01"]
    assert all(v is None or isinstance(v, float) for v in case["t_c"].values())
    for key in ("max_abs_z1", "u_min", "u_max"):
        assert isinstance(case[key], float)
    for key in ("max_abs_z1_1s_to_fault", "max_abs_z1_after_fault"):
        assert case[key] is None or isinstance(case[key], float)
    n = 2 if case["example"] == "A" else 3
    assert len(case["state_margin"]) == n and len(case["barrier_margin"]) == n
    assert isinstance(case["violation"], bool) and isinstance(case["finite"], bool)


def test_reproduce_short_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "rep"
    rc = cli.main(
        ["reproduce", "--out", str(out), "--t-end", "0.5", "--jobs", "1", "--mc-samples", "20"]
    )
    assert rc == 0
    doc = json.loads((out / "metrics.json").read_text())
    assert list(doc) == ["cases"]
    cases = doc["cases"]
    assert [c["name"] for c in cases] == [c.name for c in default_cases(0.5)]
    assert len(cases) == 10
    assert sum(c["example"] == "A" for c in cases) == 8
    assert {(c["fault"], c["T0"], c["mode"]) for c in cases if c["example"] == "A"} == {
        (f, t0, m)
        for f in ("incipient", "abrupt")
        for t0 in (10.0, 4.0)
        for m in ("paper", "compensated")
    }
    for c in cases:
        _check_case_schema(c)
        assert c["violation"] is False and c["finite"] is True
        assert c["max_abs_z1"] == pytest.approx(0.2)
        assert c["max_abs_z1_after_fault"] is None  # the faults start after 0.5 s
        assert c["dt"] == (1e-3 if c["example"] == "A" else 1e-4)
    a_paper = next(c for c in cases if c["name"] == "A_incipient_T0-10_paper")
    a_comp = next(c for c in cases if c["name"] == "A_incipient_T0-10_compensated")
    assert a_paper["t_c"]["0.05"] == pytest.approx(0.119)  # spec section 14
    assert a_comp["t_c"]["0.01"] == pytest.approx(0.259)
    assert a_paper["u_min"] == pytest.approx(-23.29, abs=0.01)
    table = (out / "table1.md").read_text()
    assert "| [33] | 1.25 | — |" in table and "| Ours (paper) | 0.3 | 0.43 |" in table
    assert "0.119 / never / never" in table and "0.152 / 0.218 / 0.259" in table
    assert "## All cases" in table
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert len(pngs) == 10 * 5 + 1 and "fixed_time.png" in pngs
    assert "EM_abrupt_T0-10_paper_states.png" in pngs
    printed = capsys.readouterr().out
    assert "Table I" in printed and "EM, abrupt, T0=10" in printed
    for name in EXTRA_OUTPUTS:
        assert (out / name).exists(), name
        assert str(out / name) in printed
    _check_extras(out, horizon=0.5, mc_samples=20)


def _check_extras(out: Path, horizon: float, mc_samples: int) -> None:
    """Schema and known values of baselines.json/md and fixed_time.json/md."""
    base = json.loads((out / "baselines.json").read_text())["cases"]
    assert len(base) == 2 * len(BASELINE_VARIANTS)
    assert {(b["fault"], b["controller"]) for b in base} == {
        (f, label) for f in ("incipient", "abrupt") for _, _, label in BASELINE_VARIANTS
    }
    for b in base:
        assert b["example"] == "A" and b["T0"] == 10.0 and b["finite"] is True
        assert b["max_abs_z1"] == pytest.approx(0.2)  # the initial error, as for our law
        assert list(b)[1:] == list(METRIC_KEYS)
    md = (out / "baselines.md").read_text()
    assert "| incipient | ours, compensated |" in md and "| abrupt | BLF, no feedforward |" in md
    doc = json.loads((out / "fixed_time.json").read_text())
    assert list(doc) == ["monte_carlo", "fixed_time"]
    assert list(doc["monte_carlo"]) == ["paper", "compensated"]
    for s in doc["monte_carlo"].values():
        assert s["n_samples"] == mc_samples and s["t_end"] == min(horizon, 2.0)
        assert s["n_inadmissible"] + s["n_violated"] + s["n_admissible"] == mc_samples
    assert list(doc["fixed_time"]) == list(FT_CONTROLLERS)
    for name, ft in doc["fixed_time"].items():
        assert len(ft["starts"]) == 2 * len(FT_LEVELS)
        assert ft["summary"]["t_end"] == min(horizon, 2.0) and ft["summary"]["dt"] == 1e-4
        if name == "blf":
            assert ft["bound"] is None
        else:
            assert ft["bound"]["t_max"] == pytest.approx(2000.0)
            assert ft["bound"]["t_max_paper"] == pytest.approx(1400.0)
    paper = {r["level"]: r for r in doc["fixed_time"]["paper"]["starts"] if r["sign"] > 0}
    assert paper[0.99]["status"] == "violated" and paper[0.99]["violation_index"] == 2
    md = (out / "fixed_time.md").read_text()
    assert "## Monte Carlo over initial states" in md and "| 0.99 |" in md
    assert "T_max = 2000 s" in md


def test_reproduce_in_worker_processes(tmp_path: Path) -> None:
    out = tmp_path / "rep2"
    rc = cli.main(
        [
            "reproduce",
            "--out",
            str(out),
            "--t-end",
            "0.05",
            "--jobs",
            "2",
            "--no-figures",
            "--save-data",
            "--controller",
            "reference",
            "--extra",
            "--mc-samples",
            "8",
        ]
    )
    assert rc == 0
    cases = json.loads((out / "metrics.json").read_text())["cases"]
    assert len(cases) == 12 and not list(out.glob("*.png"))
    assert len(list(out.glob("*.npz"))) == 12
    assert any(c["name"] == "EM_abrupt_T0-10_rest_compensated" for c in cases)
    _check_extras(out, horizon=0.05, mc_samples=8)


def test_reproduce_without_extras(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "rep3"
    argv = ["reproduce", "--out", str(out), "--t-end", "0.05", "--jobs", "1", "--no-figures"]
    assert cli.main([*argv, "--no-extras"]) == 0
    assert (out / "metrics.json").exists()
    assert not any((out / name).exists() for name in EXTRA_OUTPUTS)
    assert "Also written" not in capsys.readouterr().out
    assert cli.main([*argv, "--mc-samples", "-1"]) == 2


def test_simulate_scenario(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = (EXAMPLES / "scenario_example_a.toml").read_text()
    text = text.replace("t_end = 20.0", "t_end = 0.4").replace("T0 = 10.0", "T0 = 0.2")
    scn = tmp_path / "scn.toml"
    scn.write_text(text)
    out = tmp_path / "sim"
    assert cli.main(["simulate", str(scn), "--out", str(out), "--csv"]) == 0
    case = json.loads((out / "metrics.json").read_text())["cases"][0]
    _check_case_schema(case)
    assert case["name"] == "example_a_incipient" and case["T0"] == 0.2
    assert case["max_abs_z1_after_fault"] is not None
    assert (out / "example_a_incipient.npz").exists()
    assert (out / "example_a_incipient.csv").exists()
    assert len(list(out.glob("*.png"))) == 5
    assert "A, incipient nu=8, T0=0.2" in capsys.readouterr().out


@pytest.mark.filterwarnings("ignore::fxtc.errors.FxtcWarning")
def test_simulate_reports_a_stopped_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scn = tmp_path / "bad_start.toml"
    scn.write_text('name = "bad"\n[plant]\nx0 = [0.59, 0.0]\n[simulation]\nt_end = 0.1\n')
    rc = cli.main(["simulate", str(scn), "--out", str(tmp_path / "o"), "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 1 and "barrier violated at stage 2" in err


def test_invalid_scenario_exits_with_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scn = tmp_path / "typo.toml"
    scn.write_text("[controller]\nkb = [0.6, 0.0]\n")
    assert cli.main(["simulate", str(scn)]) == 2
    err = capsys.readouterr().err
    assert "typo.toml" in err and "controller.kb[1]" in err
    assert cli.main(["reproduce", "--t-end", "-1", "--out", str(tmp_path / "r")]) == 2
    with pytest.raises(SystemExit):
        cli.main(["reproduce", "--bogus"])
