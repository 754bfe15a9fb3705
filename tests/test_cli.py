"""End-to-end command line: ``fxtc reproduce``, ``simulate``, ``montecarlo`` and ``claims``."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import fxtc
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
    assert list(doc) == ["meta", "cases"]
    meta = doc["meta"]
    assert meta["package_version"] == fxtc.__version__
    assert meta["dt"] == {c.name: c.dt for c in default_cases(0.5)}
    assert set(meta["units"]) == {"A", "electromechanical"} and "t_c" in meta["metrics"]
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
    assert a_paper["t_c"]["0.05"] == pytest.approx(0.119)  # docs/law.md §14
    assert a_comp["t_c"]["0.01"] == pytest.approx(0.259)
    assert a_paper["u_min"] == pytest.approx(-23.29, abs=0.01)
    table = (out / "table1.md").read_text()
    assert "| [33] (as printed in the paper) | 1.25 | - |" in table
    assert "| Ours (as printed in the paper) | 0.3 | 0.43 |" in table
    assert "0.119 / never / never" in table and "0.152 / 0.218 / 0.259" in table
    assert "## All cases" in table and "* **barrier margin**:" in table
    assert "* **Max tracking error**:" in table
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert len(pngs) == 10 * 5 + 1 and "fixed_time.png" in pngs
    assert "EM_abrupt_T0-10_paper_states.png" in pngs
    printed = capsys.readouterr().out
    assert "Table I" in printed and "EM, abrupt, T0=10" in printed
    assert f"one more command: fxtc claims --out {out}" in printed
    assert f"fxtc claims --out {out}" in (out / "README.md").read_text()
    for name in EXTRA_OUTPUTS:
        assert (out / name).exists(), name
        assert str(out / name) in printed
    _check_extras(out, horizon=0.5, mc_samples=20)


def _check_extras(out: Path, horizon: float, mc_samples: int) -> None:
    """Schema and known values of baselines.json/md and fixed_time.json/md."""
    base = json.loads((out / "baselines.json").read_text())["cases"]
    assert len(base) == 2 * len(BASELINE_VARIANTS)
    assert {(b["fault"], b["controller"]) for b in base} == {
        (f, label) for f in ("incipient", "abrupt") for _, label in BASELINE_VARIANTS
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
        assert s["n_samples"] == mc_samples and s["t_end"] == pytest.approx(horizon)
        assert s["n_inadmissible"] + s["n_violated"] + s["n_admissible"] == mc_samples
    assert list(doc["fixed_time"]) == list(FT_CONTROLLERS)
    for name, ft in doc["fixed_time"].items():
        assert len(ft["starts"]) == 2 * len(FT_LEVELS)
        assert ft["summary"]["t_end"] == pytest.approx(horizon) and ft["summary"]["dt"] == 1e-4
        if name == "blf":
            assert ft["bound"] is None
        else:
            assert ft["bound"]["t_max"] == pytest.approx(2000.0)
            assert ft["bound"]["t_max_paper"] == pytest.approx(1400.0)
    paper = {r["level"]: r for r in doc["fixed_time"]["paper"]["starts"] if r["sign"] > 0}
    assert paper[0.99]["status"] == "violated" and paper[0.99]["violation_index"] == 2
    md = (out / "fixed_time.md").read_text()
    assert "## Monte Carlo over initial states" in md and "| 0.99 |" in md
    assert "T_max = 2000 s" in md and "fxtc claims" in md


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
            "--rest-start",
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


def test_reproduce_with_claims_runs_them_into_the_same_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[tuple[str, bool]] = []

    def fake_run(args: Any) -> int:
        calls.append((args.out, args.quick))
        return 0 if len(calls) == 1 else 1

    monkeypatch.setattr(cli.claims_cli, "run", fake_run)
    out = str(tmp_path / "rep4")
    argv = ["reproduce", "--out", out, "--t-end", "0.05", "--jobs", "1", "--no-figures"]
    assert cli.main([*argv, "--no-extras", "--claims"]) == 0
    assert calls == [(out, False)] and (tmp_path / "rep4" / "metrics.json").exists()
    assert cli.main([*argv, "--no-extras", "--claims"]) == 1  # a failed study: exit code 1
    assert cli.main([*argv, "--no-extras"]) == 0 and len(calls) == 2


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
    out = tmp_path / "o"
    rc = cli.main(["simulate", str(scn), "--out", str(out)])
    captured = capsys.readouterr()
    assert rc == 1 and re.search("barrier violated at stage 2", captured.err)
    assert "no sample was recorded: no figure written" in captured.err
    assert "never, never" not in captured.out and "| - |" in captured.out
    assert not list(out.glob("*.png")) and (out / "metrics.json").exists()


def test_invalid_scenario_exits_with_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scn = tmp_path / "typo.toml"
    scn.write_text("[controller]\nkb = [0.6, 0.0]\n")
    assert cli.main(["simulate", str(scn)]) == 2
    err = capsys.readouterr().err
    assert "typo.toml" in err and "controller.kb[1]" in err
    assert cli.main(["reproduce", "--t-end", "-1", "--out", str(tmp_path / "r")]) == 2


# ------------------------------------------------------------------ user errors


def _one_error_line(capsys: pytest.CaptureFixture[str]) -> str:
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("fxtc: error: ") and "Traceback" not in captured.err
    return lines[0]


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    import fxtc

    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"fxtc {fxtc.__version__}"


@pytest.mark.parametrize(
    "argv",
    [
        ["reproduce", "--bogus"],
        ["reproduce", "--extra"],  # no abbreviation of --extras
        ["reproduce", "--jobs", "two"],
        ["reproduce", "--controller", "fast"],
        ["simulate"],
        [],
    ],
)
def test_usage_errors_are_one_line_and_exit_2(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main(argv) == 2
    _one_error_line(capsys)


def test_extras_flags_are_one_pair() -> None:
    args = cli.build_parser().parse_args(["reproduce", "--no-extras"])
    assert args.extras is False and args.rest_start is False
    args = cli.build_parser().parse_args(["reproduce", "--extras", "--rest-start"])
    assert args.extras is True and args.rest_start is True


@pytest.mark.parametrize(
    ("argv", "pattern"),
    [
        (["--t-end", "1e7"], "t_end = 10000000.0: must be <= 86400 s"),
        (["--t-end", "nan"], "t_end = nan: must be finite"),
        (["--jobs", "0"], "jobs = 0: must be >= 1"),
        (["--mc-samples", "-1"], "mc_samples = -1: must be >= 0"),
    ],
)
def test_reproduce_refuses_bad_values(
    tmp_path: Path, argv: list[str], pattern: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main(["reproduce", "--out", str(tmp_path / "r"), *argv]) == 2
    assert pattern in _one_error_line(capsys)


def test_out_naming_a_file_or_an_unwritable_place(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x", encoding="utf-8")
    scn = tmp_path / "s.toml"
    scn.write_text("[simulation]\nt_end = 0.01\n", encoding="utf-8")
    for out in (blocker, blocker / "sub", Path("/proc/fxtc-cannot-be-here")):
        assert cli.main(["reproduce", "--out", str(out), "--t-end", "0.01"]) == 2
        assert "output directory" in _one_error_line(capsys)
        assert cli.main(["simulate", str(scn), "--out", str(out)]) == 2
        assert "output directory" in _one_error_line(capsys)


@pytest.mark.parametrize(
    ("name", "content", "pattern"),
    [
        ("latin1.toml", "name = 'caf\xe9'\n".encode("latin-1"), "not UTF-8"),
        ("big.json", b'{"simulation": {"dt": 1' + b"0" * 400 + b"}}", "digits"),
        ("huge.json", b'{"simulation": {"t_end": ' + b"9" * 5000 + b"}}", "digits"),
        ("float.json", b'{"simulation": {"dt": 1e999}}', "simulation.dt = inf"),
        ("dup.json", b'{"name": "a", "name": "b"}', "duplicate key 'name'"),
        ("deep.json", b'{"plant": ' + b"[" * 100000 + b"]" * 100000 + b"}", "cannot parse"),
        ("x0.toml", b"[plant]\nx0 = [1" + b"0" * 400 + b", 0]\n", "digits"),
    ],
)
def test_hostile_scenario_files(
    tmp_path: Path, name: str, content: bytes, pattern: str, capsys: pytest.CaptureFixture[str]
) -> None:
    scn = tmp_path / name
    scn.write_bytes(content)
    assert cli.main(["simulate", str(scn), "--out", str(tmp_path / "o")]) == 2
    line = _one_error_line(capsys)
    assert pattern in line and len(line) < 200 + len(str(scn))


def test_run_too_large_for_the_memory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scn = tmp_path / "tiny_dt.toml"
    scn.write_text("[simulation]\ndt = 1e-12\n", encoding="utf-8")
    assert cli.main(["simulate", str(scn), "--out", str(tmp_path / "o")]) == 2
    _one_error_line(capsys)


def test_internal_errors_are_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def boom(*args: object, **kwargs: object) -> None:
        raise RuntimeError("unexpected")

    monkeypatch.setattr(cli, "reproduce", boom)
    assert cli.main(["reproduce"]) == 3
    err = capsys.readouterr().err
    assert (
        err.startswith("fxtc: internal error: RuntimeError: unexpected") and "Traceback" not in err
    )


def test_ctrl_c_saves_the_partial_result(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    real_simulate = cli.simulate

    def interrupted(*args: object, **kwargs: object) -> None:
        partial = real_simulate(*args, **kwargs)  # type: ignore[arg-type]
        exc = KeyboardInterrupt()
        exc.partial = partial  # type: ignore[attr-defined]
        raise exc

    monkeypatch.setattr(cli, "simulate", interrupted)
    scn = tmp_path / "s.toml"
    scn.write_text('name = "cut"\n[simulation]\nt_end = 0.05\n', encoding="utf-8")
    out = tmp_path / "o"
    assert cli.main(["simulate", str(scn), "--out", str(out), "--no-figures"]) == 130
    assert "interrupted: 51 samples written" in capsys.readouterr().err
    assert (out / "cut.npz").exists() and (out / "metrics.json").exists()


def test_ctrl_c_in_a_real_process_exits_130(tmp_path: Path) -> None:
    scn = tmp_path / "long.toml"
    # 1.3 GiB: below the limit. 200 RK4 steps per sample keep the compiled loop slow enough
    # that the samples written by the interrupt stay small.
    scn.write_text("[simulation]\nt_end = 10000.0\nsubsteps = 200\n", encoding="utf-8")
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [
        sys.executable,
        "-c",
        "import sys; from fxtc.cli import main; print('ready', flush=True); "
        "sys.exit(main(sys.argv[1:]))",
    ]
    proc = subprocess.Popen(
        [*cmd, "simulate", str(scn), "--out", str(tmp_path / "o"), "--no-figures"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
    )
    assert proc.stdout is not None and proc.stdout.readline().strip() == b"ready"
    time.sleep(1.5)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert b"Traceback" not in err and b"fxtc: interrupted" in err


def test_ctrl_c_during_reproduce_with_workers_exits_130(tmp_path: Path) -> None:
    cmd = [
        sys.executable,
        "-c",
        "import sys; from fxtc.cli import main; print('ready', flush=True); "
        "sys.exit(main(sys.argv[1:]))",
        "reproduce",
        "--out",
        str(tmp_path / "r"),
        "--jobs",
        "2",
        "--no-figures",
        "--t-end",
        "60",
    ]
    # Its own process group, signalled as a whole: what Ctrl-C in a terminal does.
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True
    )
    assert proc.stdout is not None and proc.stdout.readline().strip() == b"ready"
    # The first case's progress line: the workers are spawned and busy with the other 22
    # cases (seconds of work at t_end = 60 s, so the study cannot finish first).
    assert proc.stderr is not None
    first = proc.stderr.readline()
    assert first.startswith(b"[1/"), first
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-2000:]
    assert b"Traceback" not in err and b"fxtc: interrupted" in err


# ------------------------------------------------------------------ montecarlo and claims


def test_help_lists_every_command(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["--help"]) == 0
    text = capsys.readouterr().out
    for command in ("reproduce", "simulate", "montecarlo", "claims"):
        assert command in text
    assert cli.main(["montecarlo", "--help"]) == 0
    assert "--scheduler" in capsys.readouterr().out
    assert cli.main(["claims", "--help"]) == 0
    assert "--quick" in capsys.readouterr().out


def _small_sweep(tmp_path: Path, n: int = 8) -> Path:
    text = (EXAMPLES / "montecarlo_example_a.toml").read_text(encoding="utf-8")
    text = text.replace("t_end = 20.0", "t_end = 0.2").replace("T0 = 10.0", "T0 = 0.1")
    text = text.replace("n = 1024", f"n = {n}")
    spec = tmp_path / "sweep.toml"
    spec.write_text(text, encoding="utf-8")
    return spec


def test_montecarlo_end_to_end(tmp_path: Path) -> None:
    spec = _small_sweep(tmp_path)
    out = tmp_path / "mc"
    argv = ["montecarlo", str(spec), "--out", str(out), "--threads", "2", "--no-progress"]
    assert cli.main(argv) == 0
    for name in ("runs.parquet", "runs.csv", "summary.md", "manifest.json", "starts.png"):
        assert (out / name).exists(), name
    rows = (out / "runs.csv").read_text(encoding="utf-8").splitlines()
    assert len(rows) == 1 + 8
    # The same --out holds this sweep: refused without --resume or --overwrite.
    assert cli.main(argv) == 2
    assert cli.main([*argv, "--overwrite", "--no-figures"]) == 0
    assert (out / "runs.csv").read_text(encoding="utf-8").splitlines() == rows


@pytest.mark.parametrize(
    ("change", "pattern"),
    [(("n = 8", "n = 0"), "sweep.n"), (("half_width = 0.05", "half_width = -1.0"), "half_width")],
)
def test_montecarlo_bad_sweep_exits_2(
    tmp_path: Path, change: tuple[str, str], pattern: str, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = _small_sweep(tmp_path)
    spec.write_text(spec.read_text(encoding="utf-8").replace(*change), encoding="utf-8")
    assert cli.main(["montecarlo", str(spec), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and pattern in err[0], err


def test_montecarlo_unreachable_scheduler_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("distributed")
    spec = _small_sweep(tmp_path)
    argv = ["montecarlo", str(spec), "--out", str(tmp_path / "o"), "--no-progress"]
    rc = cli.main([*argv, "--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "2"])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("fxtc montecarlo: error: "), err
    assert "cannot reach the dask scheduler at 'tcp://127.0.0.1:9' within 2 s" in err[0]
    assert not (tmp_path / "o").exists()


def test_claims_quick(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "claims"
    assert cli.main(["claims", "--quick", "--out", str(out)]) == 0
    doc = json.loads((out / "claims.json").read_text(encoding="utf-8"))
    assert doc["quick"] is True and "admissible_fraction" in doc["headline"]
    for name in ("admissible.json", "pareto.json", "robustness.json", "fixed_time.json"):
        assert (out / name).exists(), name
    assert f"wrote {out}" in capsys.readouterr().out


def test_claims_unusable_out_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x", encoding="utf-8")
    assert cli.main(["claims", "--quick", "--out", str(blocker)]) == 2
    assert "output directory" in _one_error_line(capsys)
