"""fxtc.tune: knobs, scenarios, the search and its command."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import fxtc
import numpy as np
import pytest
from fxtc import presets
from fxtc.cli import main
from fxtc.errors import ConfigError

pytest.importorskip("optuna")

from fxtc import tune
from fxtc.tune import spec as tune_spec

T_END = 3.0
DT = 1e-3


def _dominates(a: Sequence[float], b: Sequence[float]) -> bool:
    pairs = list(zip(a, b, strict=True))
    return all(x <= y for x, y in pairs) and any(x < y for x, y in pairs)


class UserPlant:
    """Example A's equations written as a user would, with ``rhs`` only."""

    order = 2
    state_names = ("x1", "x2")

    def rhs(self, t: float, x: Sequence[float], u: float) -> tuple[float, float]:
        """Return ``dx/dt``.

        Parameters
        ----------
        t : float
            Time [s].
        x : sequence of float
            State.
        u : float
            Input.

        Returns
        -------
        tuple of float
            The derivative.
        """
        x1, x2 = x
        return (x2 + 0.1 * x1 * math.sin(x1), u + 0.1 * x1 * x2)

    def rhs_many(self, t: float, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """Return ``dX/dt`` of many runs.

        Parameters
        ----------
        t : float
            Time [s].
        X : numpy.ndarray
            States, ``(M, 2)``.
        U : numpy.ndarray
            Inputs, ``(M,)``.

        Returns
        -------
        numpy.ndarray
            The derivatives, ``(M, 2)``.
        """
        x1, x2 = X[:, 0], X[:, 1]
        return np.stack([x2 + 0.1 * x1 * np.sin(x1), U + 0.1 * x1 * x2], axis=1)


def test_default_knobs_cover_every_gain_of_the_law() -> None:
    cfg = presets.example_a_config("compensated")
    names = [k.name for k in tune.default_knobs(cfg)]
    for field in ("c1", "c2", "c3", "a", "gamma", "r", "theta0"):
        for j in range(len(cfg[field])):
            assert f"{field}_{j + 1}" in names
    assert "tau_1" in names and "alpha" in names and "beta" in names
    c1 = next(k for k in tune.default_knobs(cfg) if k.name == "c1_1")
    assert c1.log and math.isclose(c1.low * tune.knobs.SPAN, cfg["c1"][0])


def test_default_knobs_of_a_baseline_leave_out_the_barriers() -> None:
    cfg = {"kind": "dsc", "k": [2.0, 5.0], "tau": [0.02], "kb": [0.6, 1.0]}
    names = [k.name for k in tune.default_knobs(cfg)]
    assert names == ["k_1", "k_2", "tau_1"]


@pytest.mark.parametrize(
    ("ranges", "match"),
    [
        ({"c1_01": [1.0, 2.0]}, "c1_01"),
        ({"c1_9": [1.0, 2.0]}, "2 entries"),
        ({"nope": [1.0, 2.0]}, "nope"),
        ({"c1_1": [2.0, 1.0]}, "low < high"),
        ({"c1_1": [1.0, float("nan")]}, "finite"),
        ({"c1_1": [1.0, "x"]}, "two numbers"),
        ({"c1_1": [1.0]}, r"\[low, high\]"),
        ({}, "at least one"),
    ],
)
def test_knobs_from_ranges_refuses_bad_names_and_ranges(ranges: dict[str, Any], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        tune.knobs_from_ranges(presets.example_a_config("paper"), ranges)


def test_knobs_from_ranges_take_log_scale_for_positive_ranges() -> None:
    knobs = tune.knobs_from_ranges(
        presets.example_a_config("paper"), {"c1_2": [1.0, 10.0], "theta0_1": [0.0, 1.0]}
    )
    assert [(k.field, k.index, k.log) for k in knobs] == [("c1", 1, True), ("theta0", 0, False)]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"fault": "nope"}, "scenario.fault"),
        ({"T0": float("nan")}, "scenario.T0"),
        ({"size": "5"}, "scenario.size"),
        ({"x0": (0.1, float("inf"))}, "scenario.x0"),
    ],
)
def test_scenario_refuses_bad_values(kwargs: dict[str, Any], match: str) -> None:
    args: dict[str, Any] = {"x0": (0.2, -0.3), **kwargs}
    with pytest.raises(ConfigError, match=match):
        tune.Scenario(**args)


def test_sample_scenarios_is_seeded_and_cycles_the_fault_kinds() -> None:
    a = tune.sample_scenarios(8, [0.2, -0.3], seed=3)
    assert a == tune.sample_scenarios(8, [0.2, -0.3], seed=3)
    assert a != tune.sample_scenarios(8, [0.2, -0.3], seed=4)
    assert [s.fault for s in a[:4]] == ["additive", "loss", "bias", "none"]


def test_evaluate_agrees_with_simulate_run_by_run() -> None:
    cfg = presets.example_a_config("compensated")
    scenarios = [
        tune.Scenario((0.2, -0.3), "additive", T0=1.5, size=4.0),
        tune.Scenario((0.1, -0.2), "bias", T0=2.0, size=1.0, amplitude=0.4),
    ]
    c1 = np.array([cfg["c1"], [2 * cfg["c1"][0], cfg["c1"][1]]])
    out = tune.evaluate(
        fxtc.plants.ExampleA(), cfg, {"c1": c1}, scenarios, t_end=T_END, dt=DT, t_from=1.0
    )
    assert out["tv_u"].shape == (2, 2)
    for p in range(2):
        for s, sc in enumerate(scenarios):
            one = dict(cfg, c1=list(c1[p]))
            plant = fxtc.plants.ExampleA()
            plant.fault = tune.scenarios._fault(sc.fault, np.array([sc.T0]), np.array([sc.size]))
            res = fxtc.simulate_many(
                plant,
                one,
                np.array([sc.x0]),
                T_END,
                DT,
                fxtc.references.Sine(sc.amplitude, sc.omega),
                T0=sc.T0,
                record_every=1,
                progress=False,
            )
            u = np.asarray(res.u)[0]
            k0 = int(np.searchsorted(np.asarray(res.t), 1.0 - 1e-12))
            tv = np.sum(np.abs(np.diff(u[k0:]))) / (T_END - 1.0)
            assert out["tv_u"][p, s] == pytest.approx(tv, rel=1e-12)
            err = res.metrics["max_abs_z1_after_fault"].iloc[0]
            assert out["error_after_fault"][p, s] == pytest.approx(err, rel=1e-12)
    assert np.all(out["failed"] == 0.0)


def test_a_failed_run_never_looks_good() -> None:
    cfg = presets.example_a_config("compensated")
    sc = [tune.Scenario((0.59, 0.0), "none")]
    out = tune.evaluate(
        fxtc.plants.ExampleA(), cfg, {"kb": np.array([[0.05, 1.0]])}, sc, t_end=1.0, dt=DT
    )
    assert out["failed"][0, 0] == 1.0
    assert out["error_after_fault"][0, 0] == math.inf and out["margin"][0, 0] == -math.inf


def _small_tune(**kwargs: Any) -> tune.TuneResult:
    cfg = presets.example_a_config("compensated")
    knobs = tune.knobs_from_ranges(cfg, {"c1_1": [0.5, 20.0], "a_1": [0.05, 2.0]})
    args: dict[str, Any] = {
        "train": tune.sample_scenarios(3, [0.2, -0.3], seed=1, T0=(1.5, 2.5)),
        "test": tune.sample_scenarios(3, [0.2, -0.3], seed=2, T0=(1.5, 2.5)),
        "knobs": knobs,
        "trials": 12,
        "batch": 6,
        "t_end": T_END,
        "dt": DT,
        "seed": 0,
        **kwargs,
    }
    return tune.tune(fxtc.plants.ExampleA(), cfg, **args)


def test_tune_returns_a_feasible_non_dominated_front_with_held_out_intervals() -> None:
    res = _small_tune()
    assert res.front and res.budget == 12 and len(res.trials) == 12
    points = [[e["train"][o] for o in res.objectives] for e in res.front]
    for i, a in enumerate(points):
        assert not any(_dominates(b, a) for j, b in enumerate(points) if j != i)
    for e in res.front:
        assert e["train"]["failed"] == 0.0 and e["train"]["margin"] > 0.0
        lo, hi = e["test"]["tv_u"]["ci95"]
        assert lo <= e["test"]["tv_u"]["mean"] <= hi
        assert e["test"]["tv_u"]["worst"] >= e["test"]["tv_u"]["mean"]
        assert 0.5 <= e["config"]["c1"][0] <= 20.0
    # the front is the best the trials saw: no feasible trial dominates a front point
    feasible = res.trials[[all(c <= 0 for c in v) for v in res.trials["user_attrs_constraints"]]]
    seen = feasible[[f"values_{i}" for i in range(len(res.objectives))]].to_numpy()
    for a in points:
        assert not any(_dominates(list(b), a) for b in seen)
    d = res.to_dict()
    assert d["n_train"] == 3 and d["n_test"] == 3 and d["budget"] == 12
    assert [k["name"] for k in d["knobs"]] == ["c1_1", "a_1"]


def test_an_impossible_requirement_leaves_the_front_empty() -> None:
    res = _small_tune(requirements={"peak_u": 1e-9}, test=())
    assert res.front == [] and res.to_dict()["feasible"] == 0
    assert "0 front points" in res.to_markdown()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"objectives": ["nope"]}, "objectives"),
        ({"objectives": []}, "at least one"),
        ({"requirements": {"speed": 1.0}}, "requirements"),
        ({"sampler": "grid"}, "sampler"),
        ({"trials": 0}, "trials"),
        ({"train": []}, "train"),
    ],
)
def test_tune_refuses_bad_arguments(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        _small_tune(**kwargs)


def test_tune_works_for_a_user_plant() -> None:
    cfg = presets.example_a_config("compensated")
    knobs = tune.knobs_from_ranges(cfg, {"c1_1": [0.5, 20.0]})
    res = tune.tune(
        UserPlant(),
        cfg,
        tune.sample_scenarios(2, [0.2, -0.3], seed=1, T0=(1.0, 1.5)),
        test=tune.sample_scenarios(2, [0.2, -0.3], seed=2, T0=(1.0, 1.5)),
        knobs=knobs,
        trials=4,
        batch=4,
        t_end=2.0,
        dt=DT,
    )
    assert res.front
    for e in res.front:
        assert e["test"]["failed"]["worst"] == 0.0 and e["test"]["margin"]["worst"] > 0.0


def _write_spec(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "search.toml"
    path.write_text(body, encoding="utf-8")
    return path


SPEC = """
[plant]
name = "example_a"
[controller]
preset = "compensated"
[search]
trials = 6
batch = 6
knobs = { c1_1 = [0.5, 20.0] }
[scenarios]
train = 2
test = 2
T0 = [1.5, 2.0]
t_end = 3.0
"""


def test_load_spec_reads_every_table(tmp_path: Path) -> None:
    args = tune_spec.load_spec(_write_spec(tmp_path, SPEC))
    assert len(args["train"]) == 2 and len(args["test"]) == 2
    assert args["trials"] == 6 and args["t_end"] == 3.0 and args["dt"] == 1e-3
    assert [k.name for k in args["knobs"]] == ["c1_1"]
    assert {s.x0 for s in args["train"]}.isdisjoint({s.x0 for s in args["test"]})


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("[plant]\nnam = 'example_a'\n", "plant.nam: unknown key"),
        ("[plants]\n", "plants: unknown table"),
        ("[plant]\nname = 'other'\n", "plant.name"),
        ("[controller]\npreset = 'fast'\n", "controller.preset"),
        ("[scenarios]\ntrain = -1\n", "scenarios.train"),
        ("[scenarios]\nT0 = [3.0, 1.0]\n", "scenarios.T0"),
        ("[search]\nknobs = { c1_01 = [1.0, 2.0] }\n", "c1_01"),
        ("plant = [", "not TOML"),
    ],
)
def test_load_spec_refuses_bad_files(tmp_path: Path, body: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        tune_spec.load_spec(_write_spec(tmp_path, body))


def test_a_plant_class_is_imported_only_with_consent(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    marker = tmp_path / "imported"
    (tmp_path / "tune_user_plant.py").write_text(
        f"import pathlib\npathlib.Path({str(marker)!r}).write_text('x')\n"
        "class UserPlant:\n    order = 2\n"
        "    def rhs(self, t, x, u):\n        return (x[1], u)\n",
        encoding="utf-8",
    )
    cfg = tmp_path / "law.json"
    cfg.write_text(json.dumps(presets.example_a_config("compensated")), encoding="utf-8")
    body = "[plant]\nclass = 'tune_user_plant:UserPlant'\n[controller]\nconfig = 'law.json'\n"
    body += "[scenarios]\nx0 = [0.2, -0.3]\ntrain = 1\ntest = 1\n"
    path = _write_spec(tmp_path, body)
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ConfigError, match="allow-code"):
        tune_spec.load_spec(path)
    assert not marker.exists()
    args = tune_spec.load_spec(path, allow_code=True)
    assert marker.exists() and type(args["plant"]).__name__ == "UserPlant"
    monkeypatch.delitem(sys.modules, "tune_user_plant")


def test_fxtc_tune_writes_the_front_files(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main(["tune", str(_write_spec(tmp_path, SPEC)), "--out", str(out)]) == 0
    for name in ("pareto.json", "pareto.md", "pareto.png", "trials.csv"):
        assert (out / name).stat().st_size > 0
    doc = json.loads((out / "pareto.json").read_text(encoding="utf-8"))
    assert doc["budget"] == 6 and doc["front"]


def test_fxtc_tune_exits_2_on_a_bad_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _write_spec(tmp_path, "[search]\nsampler = 'grid'\n")
    assert main(["tune", str(path), "--out", str(tmp_path / "o"), "--trials", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sampler" in err[0]


def test_fxtc_tune_refuses_an_empty_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _write_spec(tmp_path, "[search]\ntrials = 1\n")
    assert main(["tune", str(path), "--out", "", "--trials", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0]


def test_write_leaves_no_temporary_file(tmp_path: Path) -> None:
    cfg = presets.example_a_config("paper")
    train = [tune.Scenario((0.2, -0.3), T0=0.3)]
    res = tune.tune(
        fxtc.plants.ExampleA(), cfg, train, trials=2, batch=2, t_end=0.5, t_from=0.1,
        knobs=tune.knobs_from_ranges(cfg, {"c1_1": [1.0, 4.0]}),
    )  # fmt: skip
    paths = res.write(tmp_path / "o")
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == sorted(p.name for p in paths)
    assert all(p.stat().st_size > 0 for p in paths)


def test_the_compared_configuration_is_scored_on_the_same_scenarios() -> None:
    cfg = presets.example_a_config("compensated")
    res = _small_tune(compare=cfg)
    sc = tune.sample_scenarios(3, [0.2, -0.3], seed=2, T0=(1.5, 2.5))
    direct = tune.evaluate(fxtc.plants.ExampleA(), cfg, {}, sc, t_end=T_END, dt=DT)
    worst = float(direct["error_after_fault"].max())
    assert res.compare["test"]["error_after_fault"]["worst"] == pytest.approx(worst, rel=1e-12)
    assert res.compare["config"] == cfg
    assert "| compared |" in res.to_markdown()


def test_a_start_replaces_entries_and_the_preset_is_compared(tmp_path: Path) -> None:
    body = SPEC.replace(
        'preset = "compensated"', 'preset = "compensated"\nstart = { c1 = [0.5, 1.0] }'
    )
    args = tune_spec.load_spec(_write_spec(tmp_path, body))
    assert args["template"]["c1"] == [0.5, 1.0]
    assert args["compare"] == presets.example_a_config("compensated")
    for bad, match in (("{ nope = 1.0 }", "start.nope"), ("{ c1 = [1.0] }", "shape")):
        body = SPEC.replace('preset = "compensated"', f'preset = "compensated"\nstart = {bad}')
        with pytest.raises(ConfigError, match=match):
            tune_spec.load_spec(_write_spec(tmp_path, body))
