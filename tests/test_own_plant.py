"""A user plant with per-run parameters: declared in ``per_run``, sliced in every block.

Issue 20, point 1: a plant declares ``per_run = ("gain", "a")``; simulate_many gives every
block (threads, dask tasks) its rows, so 1, 2 and 8 threads and any block split give one
table, and run ``i`` equals :func:`fxtc.simulate` of the plant of run ``i`` to the last bit.
Undeclared per-run arrays, and declared ones of the wrong kind, are refused up front.
"""

from __future__ import annotations

import warnings
from typing import Any

import fxtc
import numpy as np
import pandas as pd
import pytest
from fxtc import faults, presets
from fxtc.ensemble import simulate_many
from fxtc.errors import ConfigError, FxtcWarning
from fxtc.simulation import Sine, simulate
from test_ensemble import _check_run

REF = Sine(0.5, 1.0)
M = 600  # above the 512 runs from which the local threads split the runs into blocks
T_END, DT = 0.2, 1e-3


class Spread:
    """Example A with a spread input gain and quadratic coefficient, one value per run."""

    per_run: tuple[str, ...] = ("gain", "a")
    state_bounds = (0.6, 1.0)

    def __init__(self, gain: Any, a: Any) -> None:
        self.gain = gain
        self.a = a

    def rhs(self, t: float, x: Any, u: float) -> tuple[float, float]:
        x1, x2 = x
        return (x2 + self.a * x1 * x1, 0.1 * x1 * x2 - 0.2 * x1 + self.gain * u)

    def rhs_many(self, t: float, X: Any, U: Any) -> Any:
        x1, x2 = X[:, 0], X[:, 1]
        out = np.empty_like(X)
        out[:, 0] = x2 + self.a * x1 * x1
        out[:, 1] = 0.1 * x1 * x2 - 0.2 * x1 + self.gain * U
        return out


class RowsOnly:
    """The same plant with ``rhs`` only (simulate_many calls it row by row)."""

    per_run = ("gain", "a")
    state_bounds = Spread.state_bounds

    def __init__(self, gain: Any, a: Any) -> None:
        self.gain = gain
        self.a = a

    def rhs(self, t: float, x: Any, u: float) -> tuple[float, float]:
        return Spread.rhs(self, t, x, u)  # type: ignore[arg-type]


def _params(m: int) -> tuple[Any, Any]:
    rng = np.random.default_rng(20)
    return rng.uniform(0.8, 1.25, m), rng.uniform(0.05, 0.15, m)


def _x0(m: int) -> Any:
    return np.array([0.2, -0.3]) + np.random.default_rng(2).uniform(-0.05, 0.05, (m, 2))


def _single(plant: Any, x0: Any) -> fxtc.SimulationResult:
    cfg = presets.example_a_config()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FxtcWarning)
        return simulate(plant, fxtc.Controller.from_config(cfg), x0, T_END, DT, REF)


def test_threads_give_one_table_and_each_run_is_its_simulate() -> None:
    gain, a = _params(M)
    x0 = _x0(M)
    cfg = presets.example_a_config()
    results = [
        simulate_many(Spread(gain, a), cfg, x0, T_END, DT, REF, threads=t, record_every=1)
        for t in (1, 2, 8)
    ]
    for res in results[1:]:
        pd.testing.assert_frame_equal(res.metrics, results[0].metrics, check_exact=True)
        assert res.x is not None and results[0].x is not None
        np.testing.assert_array_equal(res.x, results[0].x)
    res = results[2]
    assert res.ok.all()
    for i in (0, 1, 74, 75, 299, 300, 301, 525, M - 1):  # both sides of the block edges
        _check_run(res, i, _single(Spread(float(gain[i]), float(a[i])), x0[i]))
        _check_run(res, i, _single(faults.select(Spread(gain, a), i), x0[i]))


def test_a_fault_around_a_declared_plant_is_sliced_too() -> None:
    gain, a = _params(M)
    x0 = _x0(M)
    t0 = np.linspace(0.05, 0.15, M)
    cfg = presets.example_a_config()

    def plant() -> Any:
        return faults.with_fault(Spread(gain, a), faults.AdditiveFault(faults.Abrupt(t0)))

    one = simulate_many(plant(), cfg, x0, T_END, DT, REF, threads=1, record_every=1)
    many = simulate_many(plant(), cfg, x0, T_END, DT, REF, threads=8, record_every=1)
    pd.testing.assert_frame_equal(one.metrics, many.metrics, check_exact=True)
    for i in (0, 150, 451, M - 1):
        _check_run(many, i, _single(faults.select(plant(), i), x0[i]))


def test_a_plant_with_rhs_only_calls_each_row_with_its_parameters() -> None:
    m = 5
    gain, a = _params(m)
    x0 = _x0(m)
    cfg = presets.example_a_config()
    with pytest.warns(FxtcWarning, match="row by row"):
        slow = simulate_many(RowsOnly(gain, a), cfg, x0, T_END, DT, REF, record_every=1)
    fast = simulate_many(Spread(gain, a), cfg, x0, T_END, DT, REF, record_every=1)
    pd.testing.assert_frame_equal(slow.metrics, fast.metrics, check_exact=True)


def test_a_local_cluster_and_any_block_split_give_the_local_table() -> None:
    distributed = pytest.importorskip("distributed")
    gain, a = _params(M)
    x0 = _x0(M)
    cfg = presets.example_a_config()
    local = simulate_many(Spread(gain, a), cfg, x0, T_END, DT, REF, threads=1)
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None,
            silence_logs=50,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):  # fmt: skip
        for size in (97, 250):
            res = simulate_many(Spread(gain, a), cfg, x0, T_END, DT, REF, client=client,
                                block_size=size)  # fmt: skip
            assert res.complete
            pd.testing.assert_frame_equal(res.metrics, local.metrics, check_exact=True)


def test_an_undeclared_per_run_array_is_refused_saying_how_to_declare_it() -> None:
    gain, a = _params(M)

    class Undeclared(Spread):
        per_run = ("a",)

    match = r"^plant\.gain: per-run array of shape \(600,\) that"
    with pytest.raises(ConfigError, match=match) as e:
        simulate_many(Undeclared(gain, a), presets.example_a_config(), _x0(M), T_END, DT, REF)
    assert "per_run = ('gain',)" in str(e.value) and len(str(e.value)) < 200
    assert e.value.field == "plant.gain"


@pytest.mark.parametrize(
    ("gain", "per_run", "match"),
    [
        (np.ones(7), ("gain", "a"),
         r"^plant\.gain: per-run attribute, expected a number or shape \(600,\), got \(7"),
        (np.float64(2.0), ("gain", "a"), None),
        ([1.0] * 600, ("gain", "a"),
         r"^plant\.gain: per-run attribute, expected a number or a NumPy array"),
        (1.0, ("gain", "mass"), r"^plant\.mass: declared in per_run but the plant has no such"),
        (1.0, "gain", r"^plant\.per_run: expected a tuple of attribute names, got 'gain'"),
    ],
)  # fmt: skip
def test_declared_attributes_are_checked_before_the_first_run(
    gain: Any, per_run: Any, match: str | None
) -> None:
    calls: list[float] = []

    def ref(t: float) -> Any:
        calls.append(t)
        return REF(t)

    plant = Spread(gain, 0.1)
    plant.per_run = per_run
    cfg = presets.example_a_config()
    if match is None:
        res = simulate_many(plant, cfg, _x0(M), 0.01, DT, ref)
        assert res.ok.all()
        return
    with pytest.raises(ConfigError, match=match):
        simulate_many(plant, cfg, _x0(M), 0.01, DT, ref)
    assert calls == []
    assert plant.gain is gain  # the plant is left as it was


def test_simulate_refuses_per_run_values_and_names_select() -> None:
    gain, a = _params(4)
    with pytest.raises(TypeError, match=r"^plant\.gain holds per-run values: simulate"):
        _single(Spread(gain, 0.1), [0.2, -0.3])
    with pytest.raises(TypeError, match=r"^plant\.a holds per-run values"):
        biased = faults.with_fault(Spread(1.0, a), faults.Bias(faults.Abrupt(0.1), 0.1))
        _single(biased, [0.2, -0.3])


class OwnFault(Spread):
    """A plant that applies its fault itself; the fault is declared per-run as a whole."""

    per_run: tuple[str, ...] = ("gain", "a", "fault")

    def __init__(self, gain: Any, a: Any, fault: Any) -> None:
        super().__init__(gain, a)
        self.fault = fault

    def rhs(self, t: float, x: Any, u: float) -> tuple[float, float]:
        return super().rhs(t, x, self.fault.apply(t, x, u))

    def rhs_many(self, t: float, X: Any, U: Any) -> Any:
        return super().rhs_many(t, X, faults.apply_many(self.fault, t, X, U))


def test_a_declared_fxtc_fault_held_by_the_plant_is_sliced_as_a_model() -> None:
    gain, a = _params(M)
    x0 = _x0(M)
    cfg = presets.example_a_config()

    def plant() -> OwnFault:
        return OwnFault(gain, a, faults.AdditiveFault(faults.Abrupt(np.linspace(0.05, 0.15, M))))

    one = simulate_many(plant(), cfg, x0, T_END, DT, REF, threads=1, record_every=1)
    many = simulate_many(plant(), cfg, x0, T_END, DT, REF, threads=8, record_every=1)
    pd.testing.assert_frame_equal(one.metrics, many.metrics, check_exact=True)
    for i in (0, 74, 75, 599):
        _check_run(many, i, _single(faults.select(plant(), i), x0[i]))
    short = OwnFault(gain, a, faults.AdditiveFault(faults.Abrupt(np.ones(3))))
    with pytest.raises(ConfigError, match=r"^plant\.fault\.profile\.T0: expected a number or"):
        simulate_many(short, cfg, x0, T_END, DT, REF)


def test_an_undeclared_model_with_per_run_values_names_the_plant_attribute() -> None:
    gain, a = _params(M)
    plant = OwnFault(gain, a, faults.AdditiveFault(faults.Abrupt(np.linspace(0.05, 0.15, M))))
    plant.per_run = ("gain", "a")
    match = r"^plant\.fault\.profile\.T0: per-run array .* add per_run = \('fault',\)"
    with pytest.raises(ConfigError, match=match):
        simulate_many(plant, presets.example_a_config(), _x0(M), T_END, DT, REF)
