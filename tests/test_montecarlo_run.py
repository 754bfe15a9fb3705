"""Running sweeps locally and the ``fxtc montecarlo`` sub-command end to end."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import fxtc
import numpy as np
import pandas as pd
import pytest
from conftest import sweep_doc
from fxtc import montecarlo as mc
from fxtc.montecarlo.cli import main
from fxtc.montecarlo.store import read_table

ROOT = Path(__file__).resolve().parents[1]


def doc(**sweep: Any) -> dict[str, Any]:
    defaults = {"method": "random", "n": 12, "seed": 3, "block_size": 5}
    return sweep_doc("mc_test", **{**defaults, **sweep})


def write_spec(path: Path, d: dict[str, Any]) -> Path:
    p = path / "sweep.json"
    p.write_text(json.dumps(d), encoding="utf-8")
    return p


def test_table_layout_and_run_order() -> None:
    res = mc.run(doc(), progress=False)
    t = res.table
    assert res.complete and res.status == "complete"
    assert list(t["run"]) == list(range(12))
    assert list(t.columns[:2]) == ["run", "seed"]
    for col in ("x0_1", "x0_2", *mc.METRIC_COLUMNS):
        assert col in t.columns
    assert list(t["seed"]) == [mc.run_seed(i, 3) for i in range(12)]
    design = mc.sample_design(res.spec)
    np.testing.assert_array_equal(t["x0_1"], design["x0_1"])
    # A start far from the reference is refused at its first sample.
    classes = mc.classify(t)
    assert set(classes) <= {"admissible", "inadmissible", "violated"}


@pytest.mark.filterwarnings("ignore:x0 = .* is not admissible")
def test_run_i_equals_simulate_of_run_i() -> None:
    spec = mc.spec_from_dict(
        doc(
            n=4,
            variables={"c1_1": {"min": 1.5, "max": 2.5}, "fault.T0": {"min": 0.1, "max": 0.2}},
        )
    )
    t = mc.run(spec, progress=False).table
    for i in range(4):
        scn = spec.scenario_for({c: float(t.loc[i, c]) for c in spec.columns})
        r = fxtc.simulate(
            scn.make_plant(),
            fxtc.Controller.from_config(scn.controller_config()),
            scn.x0,
            scn.t_end,
            scn.dt,
            scn.make_reference(),
            progress=False,
        )
        m = r.metrics()
        assert t.loc[i, "c1_1"] == scn.controller_config()["c1"][0]
        for key in ("max_abs_z1", "u_min", "max_abs_z1_after_fault"):
            got, want = t.loc[i, key], m[key]
            assert (want is None and math.isnan(got)) or got == want, key
        assert t.loc[i, "t_c_0.02"] == m["t_c"]["0.02"] or m["t_c"]["0.02"] is None
        assert t.loc[i, "finite"] == m["finite"]


def test_same_seed_same_table_whatever_the_split() -> None:
    a = mc.run(doc(), threads=1, progress=False).table
    b = mc.run(doc(block_size=12), threads=2, progress=False).table
    c = mc.run(doc(block_size=1), progress=False).table
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    pd.testing.assert_frame_equal(a, c, check_exact=True)
    d = mc.run(doc(seed=4), progress=False).table
    assert not np.array_equal(a["x0_1"], d["x0_1"])


def test_fault_times_and_gains_are_swept() -> None:
    spec = mc.spec_from_dict(
        doc(
            n=4,
            block_size=4,
            variables={"fault.T0": {"min": 0.05, "max": 0.25}, "gamma_1": {"min": 50, "max": 200}},
        )
    )
    t = mc.run(spec, progress=False).table
    assert t["fault.T0"].between(0.05, 0.25).all()
    assert t["gamma_1"].between(50, 200).all()
    assert "gamma_2" in t.columns  # the whole overridden field is reported


def test_stop_when_keeps_a_prefix_of_blocks() -> None:
    calls: list[int] = []

    def stop(table: pd.DataFrame) -> bool:
        calls.append(len(table))
        return len(table) >= 10

    res = mc.run(doc(), stop_when=stop, progress=False)
    assert res.stopped and res.status == "stopped" and not res.complete
    assert list(res.table["run"]) == list(range(10))
    assert calls == [5, 10]
    rule = mc.StopWhen("max_abs_z1", stderr=1e9, min_runs=2)
    assert rule(res.table)
    assert not mc.StopWhen("max_abs_z1", stderr=1e-12, min_runs=2)(res.table)


def test_block_timeout_with_continue_on_error() -> None:
    res = mc.run(doc(timeout=1e-9, continue_on_error=True), progress=False)
    assert not res.complete and res.status == "incomplete"
    assert sorted(res.failed) == [0, 1, 2]
    assert "timeout" in res.failed[0]
    with pytest.raises(mc.SweepFailed) as info:
        mc.run(doc(timeout=1e-9), threads=2, progress=False)
    failed = info.value.result.failed
    assert len(failed) == 1 and set(failed) <= {0, 1}  # the first to fail of the running two
    with pytest.raises(mc.SweepFailed) as info:
        mc.run(doc(timeout=1e-9), threads=1, progress=False)
    assert sorted(info.value.result.failed) == [0]


@pytest.mark.filterwarnings("ignore:x0 = .* is not admissible")
def test_study_function_matches_the_analysis() -> None:
    import functools

    from fxtc import analysis, plants, presets

    starts = [[0.2, -0.3], [0.59, 0.99], [0.1, 0.2]]
    res = mc.monte_carlo_starts(starts, t_end=0.5, info={"seed": 0})
    assert isinstance(res, analysis.MonteCarloResult)
    assert res.t_end == 0.5
    factory = functools.partial(presets.example_a, "paper")
    for i, x0 in enumerate(starts):
        want = analysis.simulate_start(factory, plants.ExampleA, x0, 0.5, 1e-3, 0.05)
        assert res.status[i] == want.status
        assert res.violation_index[i] == (want.violation_index or 0)
        if want.settling_time is not None:
            assert res.settling_time[i] == want.settling_time
        if want.max_abs_x is not None:
            np.testing.assert_array_equal(res.max_abs_x[i], want.max_abs_x)
    s = res.summary()
    assert s["seed"] == 0 and s["n_samples"] == 3


# ---------------------------------------------------------------------------- the CLI
def test_cli_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = write_spec(tmp_path, doc())
    out = tmp_path / "out"
    assert main([str(spec), "--out", str(out), "--threads", "2"]) == 0
    for name in ("runs.parquet", "runs.csv", "summary.md", "manifest.json"):
        assert (out / name).is_file(), name
    for name in ("settling_times.png", "starts.png", "margins.png"):
        assert (out / name).stat().st_size > 1000, name
    table, meta = read_table(out / "runs.parquet")
    assert meta["status"] == "complete"
    assert list(table["run"]) == list(range(12))
    csv = pd.read_csv(out / "runs.csv")
    np.testing.assert_array_equal(csv["x0_2"].to_numpy(), table["x0_2"].to_numpy())
    summary = (out / "summary.md").read_text(encoding="utf-8")
    assert "Status: **complete**, 12 runs." in summary
    assert "admissible" in summary and "Worst cases" in summary
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    assert manifest["status"] == "complete" and manifest["n_blocks"] == 3
    assert "complete: 12 of 12 runs" in capsys.readouterr().err
    # Same seed -> same table.
    out2 = tmp_path / "out2"
    assert main([str(spec), "--out", str(out2), "--no-figures"]) == 0
    pd.testing.assert_frame_equal(table, read_table(out2 / "runs.parquet")[0], check_exact=True)


def test_cli_bad_input_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = doc()
    bad["sweep"]["x0"] = {"domain": "ball", "radius": -0.1}
    spec = write_spec(tmp_path, bad)
    assert main([str(spec), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "sweep.x0.radius = -0.1: must be > 0" in err
    assert not (tmp_path / "o").exists()
    good = write_spec(tmp_path, doc())
    assert main([str(good), "--threads", "0", "--out", str(tmp_path / "o")]) == 2
    assert "--threads" in capsys.readouterr().err
    assert main([str(tmp_path / "missing.toml")]) == 2


def test_cli_never_mixes_old_and_new_rows(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = write_spec(tmp_path, doc())
    out = tmp_path / "out"
    assert main([str(spec), "--out", str(out), "--no-figures"]) == 0
    first = read_table(out / "runs.parquet")[0]
    # Same --out again: refused without --resume/--overwrite.
    assert main([str(spec), "--out", str(out), "--no-figures"]) == 2
    assert "--resume" in capsys.readouterr().err
    # Another seed with --resume: refused (another sweep).
    other = write_spec(tmp_path, doc(seed=9))
    assert main([str(other), "--out", str(out), "--resume", "--no-figures"]) == 2
    assert "another sweep" in capsys.readouterr().err
    pd.testing.assert_frame_equal(first, read_table(out / "runs.parquet")[0])
    # --overwrite replaces it entirely.
    assert main([str(other), "--out", str(out), "--overwrite", "--no-figures"]) == 0
    second = read_table(out / "runs.parquet")[0]
    assert list(second["run"]) == list(range(12))
    assert not np.array_equal(first["x0_1"], second["x0_1"])


def test_cli_resume_skips_finished_blocks(tmp_path: Path) -> None:
    spec_path = write_spec(tmp_path, doc())
    out = tmp_path / "out"
    spec = mc.load_spec(spec_path)
    # A sweep that stopped after block 1 (e.g. killed): blocks 0 and 1 on disk.
    res = mc.run(spec, out=out, stop_when=lambda t: len(t) >= 10, figures=False)
    assert res.status == "stopped"
    stamp = (out / "blocks" / "block_000000.parquet").stat().st_mtime_ns
    assert main([str(spec_path), "--out", str(out), "--resume", "--no-figures"]) == 0
    assert (out / "blocks" / "block_000000.parquet").stat().st_mtime_ns == stamp
    table, meta = read_table(out / "runs.parquet")
    assert meta["status"] == "complete"
    pd.testing.assert_frame_equal(table, mc.run(spec).table, check_exact=True)


@pytest.mark.timeout(120)
def test_cli_ctrl_c_saves_partial_table(tmp_path: Path) -> None:
    # Seconds of work after the first block (400 runs of 20 s in blocks of 2), so the run
    # cannot finish before the signal arrives.
    d = doc(n=400, block_size=2)
    d["simulation"]["t_end"] = 20.0
    spec = write_spec(tmp_path, d)
    out = tmp_path / "out"
    # The child imports the package the tests run against (installed or editable), never
    # the bare source tree, which has no compiled extension.
    proc = subprocess.Popen(
        [sys.executable, "-m", "fxtc.montecarlo.cli", str(spec), "--out", str(out), "--no-figures"],
        stderr=subprocess.PIPE,
        text=True,
    )
    err = ""
    try:
        first = out / "blocks" / "block_000000.parquet"
        deadline = time.monotonic() + 90
        while not first.exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        if not first.exists():
            proc.kill()
            _, err = proc.communicate(timeout=60)
            pytest.fail(f"no block was written (exit {proc.returncode}): {err[-2000:]}")
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    table, meta = read_table(out / "runs.parquet")
    assert meta["status"] == "incomplete"
    assert 0 < len(table) < 400
    # The finished blocks, sorted by run (blocks run in threads, so not always a prefix).
    runs = list(table["run"])
    assert runs == sorted(set(runs)) and set(runs) <= set(range(400))
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    assert manifest["status"] == "incomplete" and manifest["interrupted"] is True
    assert "INCOMPLETE" in (out / "summary.md").read_text(encoding="utf-8")
    assert "interrupted" in err
    assert math.isfinite(float(table["x0_1"].iloc[0]))


def test_one_aggregate_progress_bar(capsys: pytest.CaptureFixture[str]) -> None:
    res = mc.run(doc(n=20, block_size=5), progress=True)
    assert res.complete
    err = capsys.readouterr().err
    assert "20/20 runs" in err
    assert "fxtc montecarlo:" in err
    assert "/5 runs" not in err  # no bar per block, nor per run
    mc.run(doc(n=4), progress=False)
    assert capsys.readouterr().err == ""
