"""The examples gallery and the README: every script and Python block runs (short horizons)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def _run(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    full_env = {**os.environ, "MPLBACKEND": "Agg", **(env or {})}
    return subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, env=full_env, timeout=300
    )


def test_own_plant(tmp_path: Path) -> None:
    plot = tmp_path / "own.png"
    out = _run(str(EXAMPLES / "own_plant.py"), "--t-end", "0.3", "--plot", str(plot))
    assert out.returncode == 0, out.stdout + out.stderr
    assert "x = [0.1, 0.0, 0.0]: admissible" in out.stdout
    assert "301 samples, completed = True" in out.stdout
    assert plot.stat().st_size > 0


def test_own_plant_horizon_from_the_environment() -> None:
    out = _run(str(EXAMPLES / "own_plant.py"), env={"FXTC_EXAMPLE_T_END": "0.1"})
    assert out.returncode == 0, out.stdout + out.stderr
    assert "101 samples" in out.stdout


def test_own_plant_explains_a_refused_start(tmp_path: Path) -> None:
    text = (EXAMPLES / "own_plant.toml").read_text(encoding="utf-8")
    lines = [
        "c1 = [5.0, 20.0, 40.0]" if line.startswith("c1 =") else line for line in text.splitlines()
    ]
    cfg = tmp_path / "stiff.toml"
    cfg.write_text("\n".join(lines), encoding="utf-8")
    out = _run(str(EXAMPLES / "own_plant.py"), "--config", str(cfg), "--t-end", "0.1")
    assert "not admissible: |z_3(0)|" in out.stdout, out.stdout + out.stderr
    assert "starting from the suggested admissible state" in out.stdout


def test_tune_own_plant(tmp_path: Path) -> None:
    pytest.importorskip("optuna")
    out_dir = tmp_path / "tune3"
    out = _run(
        str(EXAMPLES / "tune_own_plant.py"),
        *("--trials", "8", "--scenarios", "2", "--t-end", "2", "--out", str(out_dir)),
    )
    assert out.returncode in (0, 1), out.stdout + out.stderr
    assert re.search(r"\d+ of \d+ front points keep every constraint on 2 training", out.stdout)
    assert (out_dir / "pareto.json").exists()


def test_own_plant_with_a_per_run_coefficient() -> None:
    out = _run(str(EXAMPLES / "own_plant.py"), "--t-end", "0.3", "--runs", "600")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "600 runs with a3 in [0.4, 0.6]: 600 completed" in out.stdout


def test_own_plant_sweep_file(monkeypatch: pytest.MonkeyPatch) -> None:
    from fxtc import montecarlo as mc
    from fxtc.errors import ConfigError

    path = EXAMPLES / "montecarlo_own_plant.toml"
    with pytest.raises(ConfigError, match=r"plant\.class: names code to import"):
        mc.load_spec(path)
    monkeypatch.syspath_prepend(str(EXAMPLES))
    spec = mc.load_spec(path, allow_code=True)
    assert spec.columns == ("plant.a3", "c1_1") and spec.n_runs == 256
    doc = {**spec.doc, "simulation": {"dt": 1e-3, "t_end": 0.3}}
    doc["sweep"] = {**doc["sweep"], "n": 8}
    res = mc.run(doc, allow_code=True, progress=False)
    assert res.complete and res.table["plant.a3"].between(0.4, 0.6).all()
    assert res.table["plant.a3"].nunique() == 8


def test_own_plant_rhs_many_is_rhs_per_row() -> None:
    sys.path.insert(0, str(EXAMPLES))
    try:
        import own_plant
    finally:
        sys.path.remove(str(EXAMPLES))
    import numpy as np

    plant = own_plant.ThirdOrderPlant(0.2, 0.3, 0.5, [1.0, 3.0, 20.0])
    X = np.random.default_rng(0).normal(size=(5, 3))
    U = np.linspace(-1.0, 1.0, 5)
    rows = [plant.rhs(0.0, list(x), float(u)) for x, u in zip(X, U, strict=True)]
    assert np.array_equal(plant.rhs_many(0.0, X, U), np.asarray(rows))


def test_python_control() -> None:
    pytest.importorskip("control")
    out = _run(str(EXAMPLES / "python_control.py"), "--t-end", "0.4")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "401 samples" in out.stdout


def test_hil_loop() -> None:
    out = _run(str(EXAMPLES / "hil_loop.py"), "--t-end", "0.2", "--warmup", "20")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "200 ticks at 1000 Hz" in out.stdout
    assert re.search(r"step\(\): median [0-9.]+ us, p99 [0-9.]+ us", out.stdout)
    assert "tick lateness: median" in out.stdout


def test_hil_loop_horizon_from_the_environment() -> None:
    out = _run(str(EXAMPLES / "hil_loop.py"), "--rate", "500", env={"FXTC_EXAMPLE_T_END": "0.1"})
    assert out.returncode == 0, out.stdout + out.stderr
    assert "50 ticks at 500 Hz" in out.stdout


def test_monte_carlo(tmp_path: Path) -> None:
    out_dir = tmp_path / "mc"
    out = _run(
        str(EXAMPLES / "monte_carlo.py"), "--t-end", "0.3", "--n", "40", "--out", str(out_dir)
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "simulate_many: 40 runs of 0.3 s" in out.stdout
    assert "fxtc.montecarlo: 64 runs (complete)" in out.stdout
    assert (out_dir / "runs.parquet").exists() and (out_dir / "summary.md").exists()


def readme_python_blocks() -> list[str]:
    """Return the README's fenced Python blocks, in order."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def test_readme_python_blocks_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocks = readme_python_blocks()
    assert len(blocks) >= 3 and any("simulate_many" in b for b in blocks)
    monkeypatch.chdir(tmp_path)  # the blocks may write files
    namespace: dict[str, object] = {"__name__": "readme"}
    for i, block in enumerate(blocks):
        exec(compile(block, f"README.md python block {i + 1}", "exec"), namespace)
    assert (tmp_path / "runs.parquet").exists()
