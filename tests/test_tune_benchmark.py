"""fxtc.tune.benchmark: every family searched alike, its files and its command."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import fxtc
import pytest
from fxtc.cli import main
from fxtc.errors import ConfigError

pytest.importorskip("optuna")

from fxtc import tune
from fxtc.tune import benchmark as bench
from fxtc.tune import benchmark_spec

T_END = 3.0
DT = 1e-3
TRIALS = 6
TRAIN = tune.sample_scenarios(3, [0.2, -0.3], seed=1, T0=(1.5, 2.5))
TEST = tune.sample_scenarios(3, [0.2, -0.3], seed=2, T0=(1.5, 2.5))

SPEC = f"""
[plant]
name = "example_a"
[benchmark]
families = ["compensated", "integral"]
tv_bounds = [5.0, 100.0]
[search]
trials = {TRIALS}
batch = 3
seed = 0
requirements = {{ peak_u = 40.0 }}
[scenarios]
train = 3
test = 3
seed = 1
T0 = [1.5, 2.5]
t_end = {T_END}
"""


def _run(**kwargs: Any) -> bench.BenchmarkResult:
    args: dict[str, Any] = {
        "families": list(bench.FAMILIES),
        "train": TRAIN,
        "test": TEST,
        "trials": TRIALS,
        "batch": 3,
        "t_end": T_END,
        "dt": DT,
        "requirements": {"peak_u": 40.0},
        "tv_bounds": [5.0, 100.0],
        **kwargs,
    }
    return bench.benchmark(fxtc.plants.ExampleA(), **args)


@pytest.fixture(scope="module")
def result() -> bench.BenchmarkResult:
    return _run()


def test_every_family_is_searched_alike(result: bench.BenchmarkResult) -> None:
    assert list(result.results) == list(bench.FAMILIES)
    setups = [r.setup for r in result.results.values()]
    for key in ("sampler", "seed", "batch", "t_end", "dt", "t_from"):
        assert len({s[key] for s in setups}) == 1, key
    for family, res in result.results.items():
        assert res.budget == TRIALS and len(res.trials) == TRIALS, family
        assert res.n_train == len(TRAIN) and res.n_test == len(TEST)
        template = bench.family_template(family)
        assert [k.name for k in res.knobs] == [k.name for k in tune.default_knobs(template)]
    assert result.train == TRAIN and result.test == TEST


def test_pareto_json_holds_what_the_acceptance_names(
    result: bench.BenchmarkResult, tmp_path: Path
) -> None:
    paths = result.write(tmp_path / "out")
    names = {p.name for p in paths}
    assert {"pareto.json", "pareto.md", "pareto.png"} <= names
    assert {f"trials_{f}.csv" for f in bench.FAMILIES} <= names
    assert all(p.parent == tmp_path / "out" and p.stat().st_size > 0 for p in paths)
    doc = json.loads((tmp_path / "out" / "pareto.json").read_text(encoding="utf-8"))
    assert doc["setup"]["trials"] == TRIALS and doc["setup"]["tv_bounds"] == [5.0, 100.0]
    assert len(doc["scenarios"]["train"]) == 3 and len(doc["scenarios"]["test"]) == 3
    assert set(doc["families"]) == set(bench.FAMILIES)
    for family, fam in doc["families"].items():
        assert fam["budget"] == TRIALS and fam["n_train"] == 3 and fam["n_test"] == 3
        assert fam["knobs"] and all(
            {"name", "low", "high", "scale"} <= set(k) for k in fam["knobs"]
        )
        assert fam["setup"]["sampler"] == "tpe" and fam["setup"]["seed"] == 0
        for point in [*fam["front"], fam["compare"]]:
            assert "config" in point, family
            for metric in ("error_after_fault", "tv_u", "peak_u", "margin"):
                held = point["test"][metric]
                assert {"mean", "ci95", "worst"} <= set(held)
                lo, hi = held["ci95"]
                assert lo <= held["mean"] <= hi
    rows = doc["summary"]
    assert len(rows) == 2 * len(bench.FAMILIES)
    assert {(r["family"], r["tv_bound"]) for r in rows} == {
        (f, b) for f in bench.FAMILIES for b in (5.0, 100.0)
    }


def test_the_summary_chooses_on_training_data_within_the_bound(
    result: bench.BenchmarkResult,
) -> None:
    for family, res in result.results.items():
        for bound in result.tv_bounds:
            best = result.best(family, bound)
            within = [e for e in res.front if e["train"]["tv_u"] <= bound]
            if best is None:
                assert not within
                continue
            assert best["train"]["tv_u"] <= bound
            assert best["train"]["error_after_fault"] == min(
                e["train"]["error_after_fault"] for e in within
            )
    text = result.to_markdown()
    assert "## Summary" in text and all(f"## {f}" in text for f in bench.FAMILIES)
    assert "95 %" in text and "held-out" in text


def test_user_templates_are_searched_as_given() -> None:
    cfg = fxtc.presets.example_a_config("compensated")
    res = bench.benchmark(
        fxtc.plants.ExampleA(),
        {"mine": cfg},
        TRAIN[:1],
        TEST[:1],
        trials=2,
        batch=2,
        t_end=1.5,
        dt=DT,
    )
    assert list(res.results) == ["mine"]
    assert res.results["mine"].compare["config"] == cfg


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"families": ["paper", "lqr"]}, r"^families\[1\] = 'lqr'"),
        ({"families": ["dsc", "dsc"]}, r"families\[1\] = 'dsc': given twice"),
        ({"families": []}, "families"),
        ({"trials": 0}, "trials"),
        ({"batch": 0}, "batch"),
        ({"sampler": "grid"}, "sampler"),
        ({"seed": -1}, "seed = -1"),
        ({"objectives": ["error_after_fault"]}, "objectives"),
        ({"requirements": {"speed": 1.0}}, "requirements"),
        ({"requirements": {"peak_u": "30"}}, r"requirements\.peak_u = '30'"),
        ({"families": {"mine": 3}}, "families.mine: expected a configuration"),
        ({"families": {"../up": {}}}, r"families\[0\] = '\.\./up'"),
        ({"tv_bounds": [0.0]}, r"tv_bounds\[0\]"),
        ({"test": [TRAIN[1]]}, r"test\[0\]: equals train\[1\]"),
        ({"test": []}, "test"),
        ({"train": []}, "train"),
    ],
)
def test_bad_arguments_fail_before_any_search(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(ConfigError, match=match) as err:
        _run(**{**kwargs, "on_family": lambda r: pytest.fail("a search ran")})
    message = str(err.value)
    assert "\n" not in message and len(message) < 200


def test_baselines_have_gains_for_example_a_only() -> None:
    with pytest.raises(ConfigError, match="example_a only"):
        bench.family_template("dsc", "electromechanical")
    assert bench.family_template("paper", "electromechanical")["order"] == 3


def _write(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "bench.toml"
    path.write_text(body, encoding="utf-8")
    return path


def test_load_benchmark_reads_the_example_file() -> None:
    path = Path(__file__).resolve().parents[1] / "examples" / "benchmark_example_a.toml"
    args = benchmark_spec.load_benchmark(path)
    assert args["families"] == list(bench.FAMILIES) and args["trials"] == 500
    assert len(args["train"]) >= 20 and len(args["test"]) >= 20
    assert not set(args["train"]) & set(args["test"])
    assert len({s.fault for s in args["train"]}) == 4
    assert len({s.x0 for s in args["train"]}) == len(args["train"])
    assert args["requirements"] == {"peak_u": 30.0}


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("[benchmark]\nfamilies = ['paper', 'lqr']\n", r"benchmark\.families\[1\] = 'lqr'"),
        ("[search]\nknobs = { c1_1 = [1.0, 2.0] }\n", "search.knobs: .*full knob set"),
        ("[search]\nnope = 1\n", "search.nope: unknown key"),
        ("[scenarios]\nseed = 3\ntest_seed = 3\n", "scenarios.test_seed = 3: equals"),
        ("[plant]\nclass = 'a:B'\n", "plant.class: unknown key"),
        ("[plant]\nname = 'electromechanical'\n", r"benchmark\.families\[2\] = 'dsc'"),
        ("[extra]\n", "extra: unknown table"),
    ],
)
def test_load_benchmark_refuses_bad_files(tmp_path: Path, body: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        benchmark_spec.load_benchmark(_write(tmp_path, body))


def test_fxtc_benchmark_writes_the_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["benchmark", str(_write(tmp_path, SPEC)), "--out", str(out)]) == 0
    doc = json.loads((out / "pareto.json").read_text(encoding="utf-8"))
    assert list(doc["families"]) == ["compensated", "integral"]
    assert doc["setup"]["n_train"] == 3 and doc["setup"]["n_test"] == 3
    assert sorted(p.name for p in out.iterdir()) == [
        "pareto.json",
        "pareto.md",
        "pareto.png",
        "trials_compensated.csv",
        "trials_integral.csv",
    ]
    assert "## Summary" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("body", "extra"),
    [
        ("[search]\ntrials = 0\n", []),
        ("[benchmark]\nfamilies = ['x']\n", []),
        (SPEC, ["--trials", "0"]),
    ],
)
def test_fxtc_benchmark_exits_2_on_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], body: str, extra: list[str]
) -> None:
    path = _write(tmp_path, body)
    assert main(["benchmark", str(path), "--out", str(tmp_path / "o"), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("fxtc: error: ")
    assert not (tmp_path / "o" / "pareto.json").exists()


def test_every_search_starts_at_the_hand_tuned_gains(result: bench.BenchmarkResult) -> None:
    for family, res in result.results.items():
        first = res.trials.sort_values("number").iloc[0]
        template = bench.family_template(family)
        for knob in res.knobs:
            base = template[knob.field]
            v = float(base if knob.index is None else base[knob.index])
            if knob.low <= v <= knob.high:
                assert first[f"params_{knob.name}"] == pytest.approx(v, rel=1e-12), family
        assert res.setup["start_at_template"] is True
        # the first trial is the hand-tuned configuration: the same training worst case
        assert first["user_attrs_error_after_fault"] == pytest.approx(
            res.compare["train"]["error_after_fault"], rel=1e-12
        )


def test_help_lists_benchmark_and_an_unusable_out_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["--help"]) == 0
    assert "benchmark" in capsys.readouterr().out
    blocker = tmp_path / "file"
    blocker.write_text("x", encoding="utf-8")
    for out in (str(blocker), " "):
        assert main(["benchmark", str(_write(tmp_path, SPEC)), "--out", out]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("fxtc: error: ")


def test_the_summary_says_whether_the_held_out_runs_met_the_constraints(
    result: bench.BenchmarkResult,
) -> None:
    for row in result.summary():
        if row["index"] is None:
            assert row["held_out_ok"] is None
            continue
        point = result.results[row["family"]].front[row["index"]]["test"]
        expected = (
            point["failed"]["worst"] == 0.0
            and point["margin"]["worst"] > 0.0
            and point["peak_u"]["worst"] <= 40.0
        )
        assert row["held_out_ok"] is expected
