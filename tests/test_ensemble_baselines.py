"""The baselines as compiled bank lanes: ``fxtc.simulate_many`` of a baseline equals
``fxtc.simulate`` of the scalar Python class run by run, overrides name the run, and a bad
baseline configuration is refused before anything runs."""

from __future__ import annotations

import warnings
from typing import Any

import fxtc
import numpy as np
import pytest
from fxtc import baselines, faults, plants
from fxtc.claims.integral import IntegralBaseline
from fxtc.simulation import Sine

REF = Sine(0.5, 1.0)
X0 = np.array([[0.2, -0.3], [0.1, 0.2], [-0.25, 0.4], [0.35, -0.6]])


def _controllers() -> list[tuple[str, Any]]:
    return [
        ("dsc", baselines.example_a_baseline("dsc")),
        ("dsc-noff", baselines.example_a_baseline("dsc", feedforward=False)),
        ("blf", baselines.example_a_baseline("blf")),
        ("blf-noff", baselines.example_a_baseline("blf", feedforward=False)),
        ("integral", IntegralBaseline(k=[5.0, 40.0], ki=[2.0, 0.0], tau=[0.01])),
    ]


@pytest.mark.parametrize(("name", "ctrl"), _controllers(), ids=[c[0] for c in _controllers()])
def test_each_run_equals_simulate_of_the_python_class(name: str, ctrl: Any) -> None:
    plant = plants.ExampleA(faults.AdditiveFault(faults.Abrupt(T0=1.0), faults.PaperChi()))
    many = fxtc.simulate_many(plant, ctrl, X0, 2.0, 1e-3, REF, T0=1.0, record_every=1)
    cfg = ctrl.to_config()
    for i, x0 in enumerate(X0):
        with warnings.catch_warnings():  # an inadmissible start warns; it is compared too
            warnings.simplefilter("ignore", fxtc.FxtcWarning)
            one = fxtc.simulate(
                plant, type(ctrl).from_config(cfg), x0, 2.0, 1e-3, REF, progress=False
            )
        k = len(one.u)
        assert many.u is not None and many.x is not None
        np.testing.assert_array_equal(many.u[i, :k], one.u, err_msg=f"{name} run {i}")
        np.testing.assert_array_equal(many.x[i, :k], one.x, err_msg=f"{name} run {i}")
        row = many.metrics.iloc[i]
        expected = one.metrics(T0=1.0)
        for col in ("max_abs_z1", "u_min", "u_max"):
            want, got = expected[col], row[col]
            assert np.isnan(got) if want is None else got == want, f"{name} run {i} {col}"
        stopped = isinstance(many.metrics["violation"][i], str)
        assert stopped == (one.violation is not None), f"{name} run {i}"


def test_a_blf_run_that_breaches_its_barrier_stops_alone() -> None:
    ctrl = baselines.example_a_baseline("blf")
    x0 = np.array([[0.2, -0.3], [0.75, 0.0]])  # |z_1(0)| = 0.75 >= kb_1 = 0.6
    r = fxtc.simulate_many(plants.ExampleA(), ctrl, x0, 0.5, 1e-3, REF)
    assert not isinstance(r.metrics["violation"][0], str)
    assert "stage 1" in r.metrics["violation"][1]
    assert r.metrics["violation_stage"][1] == 1 and r.metrics["violation_k"][1] == 0
    assert list(r.ok) == [True, False]


def test_overrides_of_baseline_gains() -> None:
    ctrl = baselines.example_a_baseline("dsc")
    k = np.array([[7.0, 40.0], [3.0, 20.0]])
    r = fxtc.simulate_many(
        plants.ExampleA(), ctrl, X0[:2], 1.0, 1e-3, REF, overrides={"k": k}, record_every=1
    )
    assert list(r.metrics.columns[3:5]) == ["k_1", "k_2"]
    for i in range(2):
        one = fxtc.simulate(
            plants.ExampleA(),
            baselines.DSCBaseline(k=list(k[i]), tau=[0.01]),
            X0[i],
            1.0,
            1e-3,
            REF,
            progress=False,
        )
        assert r.u is not None
        np.testing.assert_array_equal(r.u[i], one.u)
    with pytest.raises(fxtc.ConfigError, match=r"overrides\.k\[1, 0\] = -1: must be > 0"):
        fxtc.simulate_many(
            plants.ExampleA(), ctrl, X0[:2], 1.0, 1e-3, REF, overrides={"k": [[7, 40], [-1, 2]]}
        )
    with pytest.raises(fxtc.ConfigError, match=r"overrides\.c1: not a numeric"):
        fxtc.simulate_many(
            plants.ExampleA(), ctrl, X0[:2], 1.0, 1e-3, REF, overrides={"c1": [[1, 1], [1, 1]]}
        )


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"k": [7.0, -40.0]}, r"k\[1\] = -40(\.0)?: must be > 0"),
        ({"tau": []}, r"tau"),
        ({"bogus": 1}, r"bogus: unknown key of a dsc baseline"),
        ({"order": 3}, r"order: must equal the number of gains k \(2\)"),
        ({"k": list(range(20))}, r"k: 20 values: at most 8"),
        ({"feedforward": "yes"}, r"feedforward: must be a bool"),
    ],
)
def test_a_bad_baseline_configuration_is_refused(change: dict[str, Any], message: str) -> None:
    cfg = {**baselines.example_a_baseline("dsc").to_config(), **change}
    with pytest.raises(fxtc.ConfigError, match=message):
        fxtc.simulate_many(plants.ExampleA(), cfg, X0[:1], 0.1, 1e-3, REF)


def test_threads_do_not_change_a_bit() -> None:
    ctrl = baselines.example_a_baseline("blf")
    x0 = np.array([0.2, -0.3]) + np.random.default_rng(1).uniform(-0.05, 0.05, (300, 2))
    a = fxtc.simulate_many(plants.ExampleA(), ctrl, x0, 0.5, 1e-3, REF, threads=1)
    b = fxtc.simulate_many(plants.ExampleA(), ctrl, x0, 0.5, 1e-3, REF, threads=2)
    assert a.metrics.equals(b.metrics)


def test_the_compiled_baseline_cases_give_the_rows_of_simulate() -> None:
    from fxtc.study import cases as plan
    from fxtc.study import engine
    from fxtc.study.run import run_case

    for case in plan.baseline_cases(1.5):
        compiled = engine.baseline_case(case)
        assert compiled is not None, case.name
        assert compiled["row"] == run_case(case)["row"], case.name
