"""The examples gallery: every script runs with a short horizon."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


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


def test_python_control() -> None:
    pytest.importorskip("control")
    out = _run(str(EXAMPLES / "python_control.py"), "--t-end", "0.4")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "401 samples" in out.stdout
