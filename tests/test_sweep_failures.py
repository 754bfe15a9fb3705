"""A sweep's failures are its runs' (issue 23, item 4), over every block of the sweep.

Reproducers: when many runs of a sweep failed with the same plant error, ``fxtc montecarlo``
printed one warning per block and exited 0; one negative draw of a ``normal`` variable
failed its whole block. Now the sweep gives one line with the count over all its blocks and
exits 1, and an out-of-range draw is that run's refusal, the other runs of its block running.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from conftest import sweep_doc
from fxtc import cli, plants
from fxtc import montecarlo as mc
from fxtc.case import Case
from fxtc.errors import RunFailureWarning
from fxtc.montecarlo.blocks import run_block


class _Saturating:
    """Example A whose scalar ``actuate`` raises for ``|u| > limit`` (a user plant)."""

    order = plants.ExampleA.order
    state_bounds = plants.ExampleA.state_bounds
    state_names = plants.ExampleA.state_names
    state_units = plants.ExampleA.state_units
    input_name = plants.ExampleA.input_name
    input_unit = plants.ExampleA.input_unit
    x0 = plants.ExampleA.x0

    def __init__(self, inner: Any, limit: float) -> None:
        self.inner = inner
        self.fault = inner.fault
        self.limit = limit

    def rhs(self, t: float, x: Any, u: float) -> Any:
        return self.inner.rhs(t, x, u)

    def rhs_many(self, t: float, X: Any, U: Any) -> Any:
        return self.inner.rhs_many(t, X, U)

    def actuate(self, u: float) -> float:
        if abs(u) > self.limit:
            raise RuntimeError("actuator saturated")
        return u


def _write(tmp_path: Path, d: dict[str, Any]) -> Path:
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(d), encoding="utf-8")
    return path


@pytest.fixture
def saturating(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every plant a sweep builds saturates at |u| = 0.6 (every run's actuate fails)."""
    monkeypatch.setattr(Case, "make_plant", lambda self: _Saturating(plants.ExampleA(), 0.6))


def _doc() -> dict[str, Any]:
    return sweep_doc("alike", method="random", n=8, seed=1, block_size=2)


@pytest.mark.usefixtures("saturating")
def test_runs_failing_alike_give_one_line_over_the_blocks_and_exit_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _write(tmp_path, _doc())
    out = tmp_path / "out"
    argv = ["montecarlo", str(path), "--out", str(out), "--no-progress", "--no-figures"]
    assert cli.main([*argv, "--threads", "2"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "Traceback" not in "".join(err), err
    assert err[0].startswith("fxtc montecarlo: complete: 8 of 8 runs")
    table = pd.read_parquet(out / "runs.parquet")
    count = int(table["violation"].str.contains("actuator saturated", na=False).sum())
    assert count >= 2 and len({b // 2 for b in np.flatnonzero(table["violation"].notna())}) > 1
    line = f"fxtc montecarlo: {count} of 8 runs failed with the same error: RuntimeError: "
    assert err[1] == line + "actuator saturated"
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    assert manifest["status"] == "complete"  # the table is whole; its runs failed
    # --resume counts the blocks read back too: still one line and exit 1.
    assert cli.main([*argv, "--resume"]) == 1
    assert capsys.readouterr().err.count(f"{count} of 8 runs failed with the same error") == 1


@pytest.mark.usefixtures("saturating")
def test_run_sweep_warns_once_per_sweep_not_per_block() -> None:
    spec = mc.spec_from_dict(_doc())
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        result = mc.run_sweep(spec, threads=2, progress=False)
    found = [w for w in rec if issubclass(w.category, RunFailureWarning)]
    assert len(found) == 1, [str(w.message) for w in rec]
    count = int(result.table["violation"].str.contains("saturated", na=False).sum())
    assert str(found[0].message).startswith(f"fxtc.montecarlo: {count} of 8 runs failed")
    assert result.run_failure is not None and result.complete
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        quiet = mc.run_sweep(spec, threads=1, progress=False, warn=False)
    pd.testing.assert_frame_equal(quiet.table, result.table, check_exact=True)


def test_barrier_violations_are_outcomes_not_a_run_failure(tmp_path: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = mc.run_sweep(mc.spec_from_dict(_doc()), threads=1, progress=False)
    barrier = result.table["violation"].str.startswith("barrier violated", na=False)
    assert barrier.sum() >= 2 and result.run_failure is None
    path = _write(tmp_path, _doc())
    argv = ["montecarlo", str(path), "--out", str(tmp_path / "o"), "--no-progress"]
    assert cli.main([*argv, "--no-figures", "--threads", "1"]) == 0


def test_a_negative_draw_of_a_normal_variable_is_that_runs_refusal(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = sweep_doc("normal", method="random", n=16, seed=3, block_size=16)
    d["sweep"]["variables"] = {"c1_1": {"dist": "normal", "mean": 0.5, "std": 1.0}}
    spec = mc.spec_from_dict(d)
    result = mc.run_sweep(spec, threads=1, progress=False)
    assert result.complete and not result.failed
    table = result.table
    negative = table["c1_1"].to_numpy() <= 0.0
    assert 0 < negative.sum() < len(table)  # the seed draws both signs in the one block
    refused = table["violation"][negative].tolist()
    assert all(
        v.startswith("refused: c1_1 = -") or v.startswith("refused: c1_1 = 0") for v in refused
    )
    assert not table["finite"][negative].any() and table["t_c_0.02"][negative].isna().all()
    # The other runs ran, each as it runs alone.
    assert not table["violation"][~negative].str.startswith("refused", na=False).any()
    rows = mc.sample_design(spec)
    for i in np.flatnonzero(~negative)[:4].tolist():
        alone = run_block(spec, rows.iloc[[i]])
        pd.testing.assert_frame_equal(
            alone, table.iloc[[i]].reset_index(drop=True), check_exact=True
        )
    path = _write(tmp_path, d)
    argv = ["montecarlo", str(path), "--out", str(tmp_path / "o"), "--no-progress"]
    assert cli.main([*argv, "--no-figures", "--threads", "1"]) == 0
    assert "block" not in capsys.readouterr().err
