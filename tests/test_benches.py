"""The benchmark scripts still run (tiny sizes, in child processes): a benchmark that rots
silently gives no figure at all. No timing is asserted."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCHES = Path(__file__).resolve().parent.parent / "benches"

CASES = [
    ("montecarlo.py", ["--runs", "20", "--t-end", "0.2", "--no-cluster"]),
    ("ensemble.py", ["--skip-ensemble", "--skip-memory", "--bank-runs", "50"]),
    ("python_latency.py", ["--calls", "1000", "--warmup", "100", "--rounds", "1"]),
    ("paced_loop.py", ["--seconds", "0.2", "--warmup", "10"]),
    ("own_plant.py", ["--runs", "600", "--t-end", "0.1", "--no-cluster"]),
]


@pytest.mark.parametrize(("script", "argv"), CASES, ids=[c[0] for c in CASES])
def test_benchmark_script_runs(script: str, argv: list[str]) -> None:
    proc = subprocess.run(
        [sys.executable, str(BENCHES / script), *argv],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=BENCHES.parent,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip(), f"{script} printed nothing"
