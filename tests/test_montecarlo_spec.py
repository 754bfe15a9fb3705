"""Sweep files and designs: validation, seeds per run index, determinism."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from fxtc.errors import ConfigError, FxtcWarning
from fxtc.montecarlo import load_spec, run_seed, sample_design, spec_from_dict

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "montecarlo_example_a.toml"


def doc(**sweep: Any) -> dict[str, Any]:
    base: dict[str, Any] = {
        "simulation": {"t_end": 0.2},
        "fault": {"type": "abrupt", "T0": 0.1},
        "sweep": {"method": "random", "n": 8, "seed": 1, "x0": {"half_width": 0.05}},
    }
    base["sweep"].update(sweep)
    return base


def test_example_file_is_valid() -> None:
    spec = load_spec(EXAMPLE)
    assert spec.method == "sobol"
    assert spec.n_runs == 1024
    assert spec.columns == ("x0_1", "x0_2")


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (lambda d: d["sweep"].update(colour=1), "sweep.colour"),
        (lambda d: d["sweep"].update(n=0), "sweep.n"),
        (lambda d: d["sweep"].update(n=-3), "sweep.n"),
        (lambda d: d["sweep"].pop("n"), "sweep.n"),
        (lambda d: d["sweep"].update(method="halton"), "sweep.method"),
        (lambda d: d["sweep"].update(seed=-1), "sweep.seed"),
        (lambda d: d["sweep"]["x0"].update(half_width=0.0), "sweep.x0.half_width"),
        (lambda d: d["sweep"]["x0"].update(half_width=[0.1, -0.1]), "sweep.x0.half_width"),
        (lambda d: d["sweep"].update(x0={"min": [0, 0], "max": [0, 1]}), "sweep.x0.min"),
        (lambda d: d["sweep"].update(x0={"domain": "ball", "radius": -1.0}), "sweep.x0.radius"),
        (lambda d: d["sweep"].update(x0={"domain": "ball"}), "sweep.x0.radius"),
        (lambda d: d["sweep"]["x0"].update(shape="box"), "sweep.x0.shape"),
        (lambda d: d["sweep"].update(variables={"c9_1": {"min": 1, "max": 2}}), "c9_1"),
        (lambda d: d["sweep"].update(variables={"c1_3": {"min": 1, "max": 2}}), "c1_3"),
        (lambda d: d["sweep"].update(variables={"c1": {"min": 1, "max": 2}}), "c1"),
        (lambda d: d["sweep"].update(variables={"fault.nu": {"min": 1, "max": 2}}), "fault.nu"),
        (lambda d: d["sweep"].update(variables={"fault.zz": {"min": 1, "max": 2}}), "fault.zz"),
        (lambda d: d["sweep"].update(variables={"x0_1": {"min": 1, "max": 2}}), "x0_1"),
        (lambda d: d["sweep"].update(variables={"c1_1": {"min": 2, "max": 1}}), "c1_1"),
        (lambda d: d["sweep"].update(variables={"c1_1": {"min": -1, "max": 1}}), "c1_1.min"),
        (lambda d: d["sweep"].update(variables={"c1_1": {"min": 1, "max": 2, "x": 1}}), "c1_1.x"),
        (lambda d: d["sweep"].update(variables={"c1_1": {"dist": "beta"}}), "c1_1.dist"),
        (lambda d: d["sweep"].update(variables={"c1_1": {"dist": "normal", "mean": 1}}), "std"),
        (lambda d: d["sweep"].update(timeout=0), "sweep.timeout"),
        (lambda d: d["sweep"].update(block_size=0), "sweep.block_size"),
        (lambda d: d["sweep"].update(continue_on_error="yes"), "sweep.continue_on_error"),
        (lambda d: d["sweep"].update(stop_when={"metric": "t_c_0.02"}), "sweep.stop_when.stderr"),
        (lambda d: d.pop("sweep"), "sweep"),
        (lambda d: d["sweep"].pop("x0"), "sweep.variables"),
        (lambda d: d.update(plant={"colour": 1}), "plant.colour"),
    ],
)
def test_bad_input_is_one_line_naming_the_key(edit: Any, key: str) -> None:
    d = doc()
    edit(d)
    with pytest.raises(ConfigError) as info:
        spec_from_dict(d, source="s.toml")
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith("s.toml: ")
    assert key in msg
    assert len(msg) < 200


def test_grid_rejects_ball_and_normal() -> None:
    with pytest.raises(ConfigError, match=r"sweep\.x0\.domain"):
        spec_from_dict(doc(method="grid", x0={"domain": "ball", "radius": 0.1}))
    with pytest.raises(ConfigError, match=r"c1_1\.dist"):
        spec_from_dict(
            doc(method="grid", variables={"c1_1": {"dist": "normal", "mean": 1, "std": 1}})
        )


def test_grid_is_the_cartesian_product() -> None:
    spec = spec_from_dict(
        doc(
            method="grid",
            n=3,
            x0={"min": [0.0, -0.2], "max": [0.2, 0.0], "points": 2},
            variables={"c1_1": {"dist": "loguniform", "min": 1.0, "max": 4.0}},
        )
    )
    assert spec.n_runs == 2 * 2 * 3
    d = sample_design(spec)
    assert sorted(set(d["x0_1"])) == [0.0, 0.2]
    np.testing.assert_allclose(sorted(set(d["c1_1"])), [1.0, 2.0, 4.0])
    assert list(d["c1_1"][:3]) == pytest.approx([1.0, 2.0, 4.0])  # last varies fastest


def test_seed_per_run_index() -> None:
    seeds = {run_seed(i, 7) for i in range(1000)}
    assert len(seeds) == 1000
    assert run_seed(3, 7) == run_seed(3, 7)
    assert run_seed(3, 7) != run_seed(3, 8)
    assert run_seed(3, 7) != run_seed(4, 6)  # never root + i
    d = sample_design(spec_from_dict(doc(n=5, seed=7)))
    assert list(d["seed"]) == [run_seed(i, 7) for i in range(5)]
    # The row's seed regenerates the run's unit coordinates.
    u = np.random.default_rng(int(d["seed"][2])).random(2)
    np.testing.assert_allclose(d.loc[2, ["x0_1", "x0_2"]], [0.2, -0.3] + (2 * u - 1) * 0.05)


def test_random_design_extends_with_n() -> None:
    short = sample_design(spec_from_dict(doc(n=10)))
    long = sample_design(spec_from_dict(doc(n=30)))
    pd.testing.assert_frame_equal(short, long.iloc[:10])


@pytest.mark.parametrize("method", ["random", "lhs", "sobol"])
def test_same_seed_same_design_other_seed_other_design(method: str) -> None:
    a = sample_design(spec_from_dict(doc(method=method, n=16, seed=1)))
    b = sample_design(spec_from_dict(doc(method=method, n=16, seed=1)))
    c = sample_design(spec_from_dict(doc(method=method, n=16, seed=2)))
    pd.testing.assert_frame_equal(a, b)
    assert not np.allclose(a["x0_1"], c["x0_1"])
    assert not np.array_equal(a["seed"], c["seed"])


def test_sobol_warns_when_n_is_not_a_power_of_two() -> None:
    spec = spec_from_dict(doc(method="sobol", n=12))
    with pytest.warns(FxtcWarning, match="power of 2"):
        d = sample_design(spec)
    assert len(d) == 12
    spec16 = spec_from_dict(doc(method="sobol", n=16))
    full = sample_design(spec16)  # no warning (filterwarnings = error)
    np.testing.assert_array_equal(d["x0_1"], full["x0_1"][:12])


def test_ball_samples_stay_in_the_ball() -> None:
    spec = spec_from_dict(doc(n=400, x0={"domain": "ball", "radius": 0.1, "center": [0.1, 0.2]}))
    d = sample_design(spec)
    r = np.hypot(d["x0_1"] - 0.1, d["x0_2"] - 0.2)
    assert (r <= 0.1 + 1e-12).all()
    assert r.max() > 0.09  # reaches the rim
    assert abs(float(np.mean(r**2)) / 0.01 - 0.5) < 0.1  # uniform in area: E r^2 = R^2 / 2


def test_lhs_is_stratified_and_ranges_are_honoured() -> None:
    spec = spec_from_dict(
        doc(
            method="lhs",
            n=10,
            variables={
                "fault.T0": {"min": 0.05, "max": 0.15},
                "gamma_2": {"dist": "loguniform", "min": 1.0, "max": 100.0},
            },
        )
    )
    d = sample_design(spec)
    bins = np.floor((d["fault.T0"] - 0.05) / 0.01).astype(int)
    assert sorted(bins.clip(0, 9)) == list(range(10))
    assert d["gamma_2"].between(1.0, 100.0).all()
    assert spec.columns == ("x0_1", "x0_2", "fault.T0", "gamma_2")


def test_dotted_toml_keys(tmp_path: Path) -> None:
    p = tmp_path / "s.toml"
    p.write_text(
        '[fault]\ntype = "abrupt"\nT0 = 10.0\n[sweep]\nn = 4\n[sweep.variables]\n'
        'fault.T0 = {dist = "uniform", min = 5.0, max = 15.0}\n'
        '"c1_1" = {min = 1.0, max = 3.0}\n',
        encoding="utf-8",
    )
    spec = load_spec(p)
    assert spec.columns == ("fault.T0", "c1_1")


def test_hash_follows_the_document() -> None:
    a = spec_from_dict(doc())
    b = spec_from_dict(copy.deepcopy(doc()))
    c = spec_from_dict(doc(seed=2))
    assert a.hash == b.hash != c.hash


def test_too_many_grid_runs_refused_before_allocating() -> None:
    variables = {f"c1_{i}": {"min": 1.0, "max": 2.0} for i in (1, 2)}
    variables.update({f"c2_{i}": {"min": 1.0, "max": 2.0} for i in (1, 2)})
    with pytest.raises(ConfigError, match=r"sweep\.n.*at most"):
        spec_from_dict(doc(method="grid", n=100, variables=variables))
