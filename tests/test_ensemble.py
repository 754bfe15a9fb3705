"""simulate_many: equality with simulate, independence of the split, isolation, bad input."""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import fxtc
import numpy as np
import pandas as pd
import pytest
from fxtc import _fxtc, faults, plants, presets
from fxtc.ensemble import METRIC_COLUMNS, EnsembleResult, simulate_many
from fxtc.errors import ConfigError, FxtcWarning
from fxtc.simulation import Sine, sample_count, simulate


@pytest.fixture(params=["compiled", "numpy"])
def engine(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Run a test through the compiled loop and through the NumPy loop (rhs_many)."""
    from fxtc import ensemble

    if request.param == "numpy":
        monkeypatch.setattr(ensemble, "_compiled_spec", lambda plant, reference: None)
    else:
        real = ensemble._compiled_spec
        monkeypatch.setattr(
            ensemble, "_compiled_spec", lambda p, r: real(p, r) or pytest.fail("not compiled")
        )
    return str(request.param)


@pytest.fixture(params=["best", "baseline"])
def cpu(request: pytest.FixtureRequest) -> Iterator[str]:
    """Run a test in the best copy of the hot loops for this CPU, and in the baseline copy.

    On a CPU without AVX2 and FMA both are the baseline copy.
    """
    on = request.param == "baseline"
    previous = _fxtc._baseline_cpu_only(on)
    assert not previous  # every test leaves the default
    try:
        yield str(request.param)
    finally:
        assert _fxtc._baseline_cpu_only(previous) is on


def _none(v: Any) -> Any:
    if v is None or v is pd.NA:
        return None
    if isinstance(v, float) and math.isnan(v):
        return None
    return v


def _min_or_none(values: list[float | None] | None) -> float | None:
    if values is None or any(v is None for v in values):
        return None
    return min(v for v in values if v is not None)


def _check_run(res: EnsembleResult, i: int, single: fxtc.SimulationResult) -> None:
    """Run i of the ensemble equals the single simulation, bit for bit."""
    k = len(single)
    assert res.x is not None and res.u is not None and res.z is not None
    np.testing.assert_array_equal(res.x[i, :k], single.x)
    np.testing.assert_array_equal(res.u[i, :k], single.v)
    np.testing.assert_array_equal(res.z[i, :k], single.z)
    assert np.isnan(res.x[i, k:]).all()
    m = single.metrics()
    row = res.metrics.iloc[i]
    expected = {
        "max_abs_z1": m["max_abs_z1"],
        "max_abs_z1_1s_to_fault": m["max_abs_z1_1s_to_fault"],
        "max_abs_z1_after_fault": m["max_abs_z1_after_fault"],
        "u_min": m["u_min"],
        "u_max": m["u_max"],
        "state_margin_min": _min_or_none(m["state_margin"]),
        "barrier_margin_min": _min_or_none(m["barrier_margin"]),
        "finite": m["finite"],
    }
    for thr, val in m["t_c"].items():
        expected[f"t_c_{thr}"] = val
    for key, val in expected.items():
        assert _none(row[key]) == val, (i, key, row[key], val)
    viol = single.violation
    assert _none(row["violation"]) == (None if viol is None else str(viol.error))
    assert _none(row["violation_k"]) == (None if viol is None else viol.k)
    assert _none(row["violation_stage"]) == (None if viol is None else viol.index)


def _single(plant: Any, cfg: dict[str, Any], x0: Any, t_end: float, dt: float, ref: Any) -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FxtcWarning)
        return simulate(plant, fxtc.Controller.from_config(cfg), x0, t_end, dt, ref)


def test_example_a_equals_simulate_with_fault_and_overrides(engine: str, cpu: str) -> None:
    cfg = presets.example_a_config()
    rng = np.random.default_rng(1)
    m = 6
    x0 = np.array([0.2, -0.3]) + rng.uniform(-0.05, 0.05, (m, 2))
    x0[3] = [0.9, 0.0]  # outside the barrier |z_1| < 0.6: stops at k = 0
    t0 = rng.uniform(0.5, 1.5, m)
    c1 = np.array(cfg["c1"])[None, :] * rng.uniform(0.8, 1.2, (m, 1))
    plant = plants.ExampleA(faults.AdditiveFault(faults.Abrupt(t0)))
    ref = Sine(0.5, 1.0)
    res = simulate_many(plant, cfg, x0, 2.0, 1e-3, ref, overrides={"c1": c1}, record_every=1)
    assert list(res.metrics.columns) == ["run", "x0_1", "x0_2", "c1_1", "c1_2", *METRIC_COLUMNS]
    assert METRIC_COLUMNS[3:6] == ("t_c_0.05", "t_c_0.02", "t_c_0.01")
    assert res.complete and res.ok.tolist() == [True, True, True, False, True, True]
    for i in range(m):
        ci = dict(cfg, c1=list(c1[i]))
        _check_run(res, i, _single(plant.select(i), ci, x0[i], 2.0, 1e-3, ref))
    assert res.metrics["violation_stage"][3] == 1


def test_groups_of_four_with_stops_equal_the_python_loop(
    monkeypatch: pytest.MonkeyPatch, cpu: str
) -> None:
    # Ten runs with their own gains: two groups of four that the compiled loop steps in
    # lockstep, and a tail of two. Runs stop inside their groups at different samples: plant
    # failures (sin(inf) of chi once the input is stuck at 1.7e308) and a barrier violation
    # at k = 0.
    from fxtc import simulation

    cfg = presets.example_a_config()
    m = 10
    rng = np.random.default_rng(7)
    x0 = np.array([0.2, -0.3]) + rng.uniform(-0.05, 0.05, (m, 2))
    x0[6] = [0.9, 0.0]
    t_fail = np.full(m, 5.0)
    t_fail[[1, 5, 9]] = [0.05, 0.3, 0.123]
    fault = faults.CompositeFault(
        faults.Stuck(t_fail, 1.7e308),
        faults.Bias(faults.Abrupt(t_fail), 1.7e308),
        faults.AdditiveFault(faults.Abrupt(rng.uniform(0.2, 0.6, m))),
    )
    plant = plants.ExampleA(fault)
    c1 = np.array(cfg["c1"])[None, :] * rng.uniform(0.8, 1.2, (m, 1))
    ref = Sine(0.5, 1.0)
    res = simulate_many(plant, cfg, x0, 1.0, 1e-3, ref, overrides={"c1": c1}, record_every=1)
    monkeypatch.setattr(simulation, "_COMPILED", False)
    stopped = []
    for i in range(m):
        single = _single(plant.select(i), dict(cfg, c1=list(c1[i])), x0[i], 1.0, 1e-3, ref)
        _check_run(res, i, single)
        if single.violation is not None:
            stopped.append((i, single.violation.k))
    assert stopped == [(1, 50), (5, 300), (6, 0), (9, 123)]


def test_electromechanical_equals_simulate_with_faults_and_overrides(engine: str, cpu: str) -> None:
    cfg = presets.electromechanical_config()
    m = 4
    x0 = np.array([[0.2, 0.0, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.0, 0.5], [0.3, -0.2, 0.0]])
    fault = faults.CompositeFault(
        faults.AdditiveFault(faults.Incipient(np.array([0.3, 0.5, 0.7, 0.9]), 8.0)),
        faults.LossOfEffectiveness(faults.Abrupt(0.4), np.array([0.0, 0.1, 0.2, 0.3])),
        faults.Bias(faults.Abrupt(0.6), np.array([0.5, -0.5, 0.0, 1.0])),
    )
    plant = plants.Electromechanical(fault)
    gamma = np.array(cfg["gamma"])[None, :] * np.array([[1.0], [0.5], [2.0], [1.5]])
    alpha = np.array([cfg["alpha"], 0.8, 0.9, cfg["alpha"]])
    ref = Sine(1.0, 1.0)
    over = {"gamma": gamma, "alpha": alpha}
    res = simulate_many(plant, cfg, x0, 1.0, 1e-3, ref, overrides=over, record_every=1)
    assert list(res.metrics.columns)[:10] == [
        "run",
        "x0_1",
        "x0_2",
        "x0_3",
        "gamma_1",
        "gamma_2",
        "gamma_3",
        "alpha",
        "max_abs_z1",
        "max_abs_z1_1s_to_fault",
    ]
    for i in range(m):
        ci = dict(cfg, gamma=list(gamma[i]), alpha=float(alpha[i]))
        _check_run(res, i, _single(plant.select(i), ci, x0[i], 1.0, 1e-3, ref))


def test_stuck_fault_and_substeps_equal_simulate(engine: str) -> None:
    cfg = presets.example_a_config()
    x0 = np.array([[0.2, -0.3], [0.15, -0.25]])
    plant = plants.ExampleA(faults.Stuck(np.array([0.05, 0.1]), np.array([0.0, 1.0])))
    ref = Sine(0.5, 1.0)
    res = simulate_many(plant, cfg, x0, 0.3, 1e-2, ref, substeps=3, record_every=1)
    for i in range(2):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FxtcWarning)
            single = simulate(
                plant.select(i), fxtc.Controller.from_config(cfg), x0[i], 0.3, 1e-2, ref, 3
            )
        _check_run(res, i, single)


def _big_case(m: int) -> tuple[Any, dict[str, Any], Any]:
    cfg = presets.example_a_config()
    rng = np.random.default_rng(7)
    x0 = np.array([0.2, -0.3]) + rng.uniform(-0.05, 0.05, (m, 2))
    x0[5] = [0.65, 0.0]
    plant = plants.ExampleA(faults.AdditiveFault(faults.Abrupt(rng.uniform(0.05, 0.2, m))))
    return plant, cfg, x0


def test_thread_count_does_not_change_a_bit(engine: str) -> None:
    plant, cfg, x0 = _big_case(600)
    ref = Sine(0.5, 1.0)
    one = simulate_many(plant, cfg, x0, 0.2, 1e-3, ref, threads=1, record_every=7)
    two = simulate_many(plant, cfg, x0, 0.2, 1e-3, ref, threads=2, record_every=7)
    three = simulate_many(plant, cfg, x0, 0.2, 1e-3, ref, threads=3, record_every=7)
    for other in (two, three):
        pd.testing.assert_frame_equal(one.metrics, other.metrics, check_exact=True)
        for a, b in ((one.x, other.x), (one.u, other.u), (one.z, other.z)):
            np.testing.assert_array_equal(a, b)
    assert one.metrics["violation_k"][5] == 0


def test_block_split_does_not_change_a_bit(engine: str) -> None:
    from fxtc import ensemble

    plant, cfg, x0 = _big_case(40)
    ref = Sine(0.5, 1.0)
    whole = simulate_many(plant, cfg, x0, 0.1, 1e-3, ref, threads=1)
    for split in ([0, 40], [0, 1, 17, 40], [0, 13, 26, 39, 40]):
        parts = []
        for lo, hi in itertools.pairwise(split):
            grid = sample_count(0.1, 1e-3, 1)
            options = {"overrides": None, "record_every": 0, "threads": None}
            spec, _, _ = ensemble._prepare(
                plant, cfg, ensemble._read_x0(x0), grid, ref, T0=None, **options
            )
            parts.append(ensemble._run_block(spec, lo, hi, None))
        frame = ensemble._assemble(spec, parts, {}, True, 0.1, None, plant, cfg, 1).metrics
        pd.testing.assert_frame_equal(whole.metrics, frame, check_exact=True)


def test_bank_threads_give_identical_bits(cpu: str) -> None:
    cfg = presets.example_a_config()
    m = 1000
    rng = np.random.default_rng(3)
    x = np.array([0.2, -0.3]) + rng.uniform(-0.1, 0.1, (m, 2))
    x[10] = [0.61, 0.0]
    outs = []
    for threads in (1, 2, 4):
        bank = _fxtc._ControllerBank(cfg, m, None, threads)
        u = np.zeros(m)
        z = np.zeros((m, 2))
        us = []
        counts = []
        for k in range(20):
            counts.append(bank.step(k, k * 1e-3, x, 0.0, 0.5, 0.0, 1e-3, np.inf, u, z))
            us.append(u.copy())
        status = bank.status()
        assert status["code"][10] == 1 and status["k"][10] == 0 and status["stage"][10] == 1
        assert counts[0] >= 1
        outs.append((np.array(us), z.copy(), bank.metrics()["barrier_min"], np.array(counts)))
    for other in outs[1:]:
        for a, b in zip(outs[0], other, strict=True):
            np.testing.assert_array_equal(a, b)
    for i in (0, 3, 999):  # lanes of the first group of four and of the last
        ctrl = fxtc.Controller.from_config(cfg)
        single = [ctrl.step(x[i], 0.0, 0.5, 0.0, 1e-3) for _ in range(20)]
        np.testing.assert_array_equal(outs[0][0][:, i], single)


class _Fragile:
    """Example A whose rhs_many fails after t = 0.01 for states with x_1 > 0.25."""

    order = 2
    state_bounds = (0.6, 1.0)

    def __init__(self, mode: str) -> None:
        self.mode = mode
        self.inner = plants.ExampleA()

    def rhs(self, t: float, x: Any, u: float) -> Any:
        return self.inner.rhs(t, x, u)

    def rhs_many(self, t: float, X: Any, U: Any) -> Any:
        if t > 0.01 and self.mode == "raise" and np.any(X[:, 0] > 0.25):
            raise RuntimeError("sensor model exploded")
        if t > 0.05 and self.mode == "shape":
            return np.zeros((len(X), 3))
        return self.inner.rhs_many(t, X, U)


def test_plant_error_stops_only_the_affected_runs() -> None:
    cfg = presets.example_a_config()
    x0 = np.array([[0.1, -0.3], [0.15, -0.3], [0.21, -0.3], [0.3, -0.3]])
    ref = Sine(0.0, 1.0)
    res = simulate_many(_Fragile("raise"), cfg, x0, 0.2, 1e-3, ref, threads=1)
    viol = res.metrics["violation"]
    assert res.ok.tolist() == [True, True, True, False]
    assert "RuntimeError: sensor model exploded" in viol[3]
    assert res.metrics["violation_k"][3] == 10
    assert res.metrics["max_abs_z1"][3] == 0.3
    healthy = simulate_many(plants.ExampleA(), cfg, x0, 0.2, 1e-3, ref, threads=1)
    for col in ("max_abs_z1", "u_min", "t_c_0.05"):
        for i in (0, 1, 2):
            assert _none(res.metrics[col][i]) == _none(healthy.metrics[col][i])


def test_wrong_shape_stops_every_run_and_keeps_the_metrics() -> None:
    cfg = presets.example_a_config()
    x0 = np.array([[0.1, -0.3], [0.15, -0.3]])
    with pytest.warns(fxtc.RunFailureWarning, match="2 of 2 runs failed with the same error"):
        res = simulate_many(_Fragile("shape"), cfg, x0, 0.2, 1e-3, Sine(0.0, 1.0))
    assert not res.ok.any()
    for text in res.metrics["violation"]:
        assert "rhs_many returned shape (2, 3), expected (2, 2)" in text
    assert (res.metrics["violation_k"] == 51).all()
    assert res.metrics["max_abs_z1"].notna().all()


def test_plant_without_rhs_many_warns_once_and_gives_the_same_result() -> None:
    cfg = presets.example_a_config()
    x0 = np.array([[0.2, -0.3], [0.15, -0.3]])
    inner = plants.ExampleA()

    def bare(t: float, x: Any, u: float) -> Any:
        return inner.rhs(t, x, u)

    with pytest.warns(FxtcWarning, match="no rhs_many") as rec:
        slow = simulate_many(bare, cfg, x0, 0.1, 1e-3, Sine(0.5, 1.0), record_every=1)
    assert len(rec) == 1
    fast = simulate_many(inner, cfg, x0, 0.1, 1e-3, Sine(0.5, 1.0), record_every=1)
    np.testing.assert_array_equal(slow.x, fast.x)


def test_interrupt_returns_the_partial_table_marked_incomplete() -> None:
    cfg = presets.example_a_config()
    x0 = np.array([[0.2, -0.3], [0.15, -0.3]])
    base = Sine(0.5, 1.0)

    def ref(t: float) -> tuple[float, float, float]:
        if t >= 0.05:
            raise KeyboardInterrupt
        return base(t)

    res = simulate_many(plants.ExampleA(), cfg, x0, 1.0, 1e-3, ref, threads=1)
    assert not res.complete
    assert not res.done.any()
    assert all(v.startswith("interrupted at sample 50") for v in res.metrics["violation"])
    assert res.metrics["max_abs_z1"].notna().all()


def test_sigint_in_the_compiled_loop_returns_the_partial_table() -> None:
    import os
    import signal
    import threading

    cfg = presets.example_a_config()
    x0 = np.tile([0.2, -0.3], (2000, 1))
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        res = simulate_many(plants.ExampleA(), cfg, x0, 20.0, 1e-3, Sine(0.5, 1.0))
    finally:
        timer.cancel()
    assert not res.complete
    viol = res.metrics["violation"]
    assert all(v.startswith("interrupted at sample") for v in viol)
    assert res.metrics["max_abs_z1"].notna().all()


def test_save_parquet_and_csv(tmp_path: Path) -> None:
    cfg = presets.example_a_config()
    x0 = np.array([[0.2, -0.3], [0.9, 0.0]])
    res = simulate_many(plants.ExampleA(), cfg, x0, 0.1, 1e-3, Sine(0.5, 1.0))
    pq = res.save(tmp_path / "m.parquet")
    back = pd.read_parquet(pq)
    # Parquet reads text as pandas' str dtype, whose missing value is NaN, not None.
    viol = back["violation"].astype(object)
    back["violation"] = viol.where(viol.notna(), None)
    pd.testing.assert_frame_equal(back, res.metrics, check_dtype=False)
    csv = res.save(tmp_path / "m.csv")
    assert pd.read_csv(csv).shape == res.metrics.shape
    with pytest.raises(ValueError, match="unknown suffix"):
        res.save(tmp_path / "m.txt")


def test_record_every_keeps_every_kth_sample(engine: str) -> None:
    cfg = presets.example_a_config()
    x0 = np.array([[0.2, -0.3]])
    every = simulate_many(plants.ExampleA(), cfg, x0, 0.1, 1e-3, Sine(0.5, 1.0), record_every=1)
    sparse = simulate_many(plants.ExampleA(), cfg, x0, 0.1, 1e-3, Sine(0.5, 1.0), record_every=7)
    assert sparse.x is not None and every.x is not None and sparse.t is not None
    assert sparse.x.shape == (1, 15, 2)
    np.testing.assert_array_equal(sparse.x, every.x[:, ::7])
    np.testing.assert_array_equal(sparse.t, np.arange(0, 101, 7) * 1e-3)
    none = simulate_many(plants.ExampleA(), cfg, x0, 0.1, 1e-3, Sine(0.5, 1.0))
    assert none.x is None and none.t is None


# ------------------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    ("x0", "match"),
    [
        (np.zeros(2), r"x0: expected shape \(M, n\), got \(2,\)"),
        (np.zeros((0, 2)), "M = 0"),
        (np.array([[0.2, np.nan]]), r"x0\[0, 1\] = nan: must be finite"),
    ],
)
def test_bad_x0(x0: Any, match: str) -> None:
    cfg = presets.example_a_config()
    with pytest.raises(ConfigError, match=match):
        simulate_many(plants.ExampleA(), cfg, x0, 0.1, 1e-3, Sine(0.5, 1.0))


def test_invalid_override_names_run_and_field_and_nothing_starts() -> None:
    cfg = presets.example_a_config()
    m = 20
    x0 = np.tile([0.2, -0.3], (m, 1))
    c1 = np.tile(np.array(cfg["c1"]), (m, 1))
    c1[17, 0] = -1.0
    calls = []

    def ref(t: float) -> tuple[float, float, float]:
        calls.append(t)
        return (0.0, 0.0, 0.0)

    with pytest.raises(ConfigError) as info:
        simulate_many(plants.ExampleA(), cfg, x0, 0.1, 1e-3, ref, overrides={"c1": c1})
    assert str(info.value) == "overrides.c1[17, 0] = -1: must be > 0"
    assert calls == []
    alpha = np.full(m, cfg["alpha"])
    alpha[3] = 2.0
    with pytest.raises(ConfigError, match=r"^overrides\.alpha\[3\] = 2: "):
        simulate_many(plants.ExampleA(), cfg, x0, 0.1, 1e-3, ref, overrides={"alpha": alpha})
    with pytest.raises(
        ConfigError, match=r"overrides\.c1: expected shape \(20, 2\), got \(19, 2\)"
    ):
        simulate_many(plants.ExampleA(), cfg, x0, 0.1, 1e-3, ref, overrides={"c1": c1[:19]})
    with pytest.raises(ConfigError, match=r"overrides\.rbf: not a numeric configuration field"):
        simulate_many(plants.ExampleA(), cfg, x0, 0.1, 1e-3, ref, overrides={"rbf": c1})
    assert calls == []


def test_record_every_beyond_memory_is_refused_with_the_estimate() -> None:
    cfg = presets.example_a_config()
    x0 = np.tile([0.2, -0.3], (2000, 1))
    with pytest.raises(ConfigError, match=r"record_every = 1: the results need about 1\.\d+ GiB"):
        simulate_many(
            plants.ExampleA(),
            cfg,
            x0,
            20.0,
            1e-3,
            Sine(0.5, 1.0),
            record_every=1,
            memory_limit=2**30,
        )


def test_per_run_fault_parameter_of_wrong_length_is_refused() -> None:
    cfg = presets.example_a_config()
    x0 = np.tile([0.2, -0.3], (3, 1))
    plant = plants.ExampleA(faults.AdditiveFault(faults.Abrupt(np.array([1.0, 2.0]))))
    with pytest.raises(ConfigError, match=r"T0: expected a number or shape \(3,\), got \(2,\)"):
        simulate_many(plant, cfg, x0, 0.1, 1e-3, Sine(0.5, 1.0))


def test_controller_object_is_used_from_its_initial_state() -> None:
    cfg = presets.example_a_config()
    ctrl = fxtc.Controller.from_config(cfg)
    ctrl.step([0.1, 0.0], 0.0, 0.0, 0.0, 1e-3)
    x0 = np.array([[0.2, -0.3]])
    a = simulate_many(plants.ExampleA(), ctrl, x0, 0.1, 1e-3, Sine(0.5, 1.0), record_every=1)
    b = simulate_many(plants.ExampleA(), cfg, x0, 0.1, 1e-3, Sine(0.5, 1.0), record_every=1)
    np.testing.assert_array_equal(a.x, b.x)


@pytest.mark.parametrize("compiled", [True, False])
def test_one_aggregate_progress_bar(
    compiled: bool, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from fxtc import ensemble

    if not compiled:
        monkeypatch.setattr(ensemble, "_compiled_spec", lambda plant, reference: None)
    cfg = presets.example_a_config()
    x0 = np.tile([0.2, -0.3], (3, 1))
    res = simulate_many(plants.ExampleA(), cfg, x0, 0.5, 1e-3, Sine(0.5, 1.0), progress=True)
    err = capsys.readouterr().err
    assert res.ok.all() and "run" in err and err.count("/3 ") >= 1


def test_a_client_records_no_trajectories_and_nothing_is_sent() -> None:
    class _Unreachable:
        def map(self, *args: Any, **kwargs: Any) -> Any:
            raise AssertionError("nothing may be sent")

    cfg = presets.example_a_config()
    x0 = np.tile([0.2, -0.3], (2, 1))
    with pytest.raises(ConfigError, match=r"^record_every = 1: trajectories are recorded"):
        simulate_many(
            plants.ExampleA(), cfg, x0, 0.1, 1e-3, Sine(0.5, 1.0), record_every=1,
            client=_Unreachable(),
        )  # fmt: skip
    with pytest.raises(ConfigError, match="dt"):
        simulate_many(plants.ExampleA(), cfg, x0, 0.1, -1e-3, Sine(0.5, 1.0), client=_Unreachable())


def test_the_one_sine_takes_the_compiled_loop(monkeypatch: pytest.MonkeyPatch) -> None:
    from fxtc import ensemble_loop, references
    from fxtc import simulation as sim

    assert fxtc.Sine is references.Sine is sim.Sine
    calls: list[int] = []
    real = ensemble_loop._run_compiled

    def counted(*args: Any, **kwargs: Any) -> Any:
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(ensemble_loop, "_run_compiled", counted)
    cfg = presets.example_a_config()
    x0 = np.tile([0.2, -0.3], (3, 1))
    res = simulate_many(plants.ExampleA(), cfg, x0, 0.2, 1e-3, references.Sine(0.5, 1.0))
    assert res.ok.all() and calls == [1]
    # Another reference type goes through the NumPy loop, with the same metrics shape.
    res2 = simulate_many(plants.ExampleA(), cfg, x0, 0.2, 1e-3, references.Constant(0.1))
    assert calls == [1] and res2.metrics.shape == res.metrics.shape


def test_compiled_runs_advance_where_they_stopped() -> None:
    from fxtc.ensemble_loop import compiled_spec

    cfg = presets.example_a_config()
    m, steps, dt = 9, 40, 1e-3
    plant = plants.ExampleA(faults.AdditiveFault(faults.Abrupt(0.01)))
    pspec, fspec, ref = compiled_spec(plant, Sine(0.5, 1.0)) or pytest.fail("not compiled")
    x0 = _x0_rows(m)
    outs = []
    for cuts in ([steps + 1], [3, 3, 10, 2, 30, steps + 5]):
        bank = _fxtc._ControllerBank(cfg, m, None, 1)
        end = np.full(m, 0.01)
        runs = _fxtc._CompiledRuns(bank, pspec, fspec, ref, x0, steps, dt, 1, end, 2)
        for k1 in cuts:
            runs.advance(k1)
        out = runs.finish(bank)
        outs.append((out, bank.metrics()))
    (one, m1), (many, m2) = outs
    for key in ("vmin", "vmax", "peak", "failed_at", "x", "v", "z"):
        np.testing.assert_array_equal(one[key], many[key])
    for key in m1:
        np.testing.assert_array_equal(m1[key], m2[key])
    assert int(m1["samples"][0]) == steps + 1


def _x0_rows(m: int) -> Any:
    return np.ascontiguousarray(np.array([0.2, -0.3]) + np.linspace(-0.05, 0.05, m)[:, None])
