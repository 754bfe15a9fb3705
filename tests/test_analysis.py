"""Monte Carlo over initial states and the fixed-time check."""

from __future__ import annotations

import functools
import json
import math

import numpy as np
import pytest
from fxtc import analysis, plants, presets
from fxtc.analysis import (
    ADMISSIBLE,
    INADMISSIBLE,
    VIOLATED,
    estimate_nbar,
    fixed_time_check,
    fixed_time_starts,
    monte_carlo_settling,
    sample_box,
    simulate_start,
)
from fxtc.baselines import example_a_baseline
from fxtc.errors import BarrierViolation, ConfigError
from fxtc.simulation import Sine

BOX = [(-0.6, 0.6), (-1.0, 1.0)]
PAPER = functools.partial(presets.example_a, "paper")
COMPENSATED = functools.partial(presets.example_a, "compensated")
REF = Sine(0.5, 1.0)


# ---------------------------------------------------------------------------- helpers
def test_sample_box_is_uniform_in_the_box_and_reproducible() -> None:
    a = sample_box(500, BOX, seed=3)
    assert a.shape == (500, 2)
    assert (np.abs(a[:, 0]) < 0.6).all() and (np.abs(a[:, 1]) < 1.0).all()
    assert np.abs(a.mean(axis=0)).max() < 0.1 and a[:, 1].std() > 0.5
    np.testing.assert_array_equal(a, sample_box(500, BOX, seed=3))
    assert not np.array_equal(a, sample_box(500, BOX, seed=4))


@pytest.mark.parametrize(
    ("n", "box"),
    [(0, BOX), (5, [(1.0, -1.0)]), (5, []), (5, [(0.0, math.inf)]), (5, "ab")],
)
def test_sample_box_rejects_bad_arguments(n: int, box: object) -> None:
    with pytest.raises(ConfigError):
        sample_box(n, box)  # type: ignore[arg-type]


def test_estimate_nbar_of_known_ramps() -> None:
    t = np.arange(0.0, 1.0, 1e-3)
    varrho = np.column_stack([3.0 * t, np.sin(t), 100.0 * t])
    np.testing.assert_allclose(estimate_nbar(varrho, 1e-3), [3.0, 1.0], rtol=1e-6)
    assert estimate_nbar(varrho[:1], 1e-3).tolist() == [0.0, 0.0]


# ---------------------------------------------------------------------------- one start
def test_a_start_outside_the_first_barrier_is_inadmissible() -> None:
    o = simulate_start(PAPER, plants.ExampleA, [0.7, 0.0], 1.0, 1e-3)
    assert o.status == INADMISSIBLE and o.error_kind == "BarrierViolation"
    assert o.violation_index == 1 and o.violation_time == 0.0
    assert o.settling_time is None and o.max_abs_x is None and o.z1_0 == pytest.approx(0.7)


def test_a_start_inadmissible_through_the_filter_initialisation() -> None:
    # |z1(0)| = 0.59 < kb1, but varrho_1(0) is about -46, so |z2(0)| = |x2 - varrho_1| >= 1.
    o = simulate_start(PAPER, plants.ExampleA, [0.59, 0.0], 1.0, 1e-3)
    assert o.status == INADMISSIBLE and o.violation_index == 2


def test_a_start_at_the_reference_settles_immediately() -> None:
    o = simulate_start(PAPER, plants.ExampleA, [0.0, 0.0], 1.0, 1e-3, reference=Sine(0.0, 1.0))
    assert o.status == ADMISSIBLE and o.error_kind is None
    assert o.settling_time == 0.0
    assert o.max_abs_x == (0.0, 0.0) and not o.state_exceeded
    assert o.nbar == (0.0,)


def test_the_paper_start_settles_as_in_the_reproduction() -> None:
    o = simulate_start(PAPER, plants.ExampleA, [0.2, -0.3], 2.0, 1e-3, reference=REF)
    assert o.status == ADMISSIBLE and o.settling_time == pytest.approx(0.119)
    json.dumps(o.to_dict(), allow_nan=False)


def test_a_start_that_jumps_the_second_barrier_is_violated() -> None:
    # z1(0) = 0.9 kb1 on the surface z2(0) = 0: at dt = 1e-3 paper mode jumps the z2
    # barrier within a few samples.
    start = fixed_time_starts(PAPER, levels=(0.9,), signs=(1.0,), dt=1e-3)[0]
    o = simulate_start(PAPER, plants.ExampleA, start["x0"], 0.5, 1e-3)
    assert o.status == VIOLATED and o.violation_index == 2
    assert 0.0 < o.violation_time <= 0.01
    assert o.settling_time is None and o.max_abs_x is not None


# ---------------------------------------------------------------------------- Monte Carlo
def _first_step_refused(factory: object, x0: np.ndarray) -> bool:
    ctrl = factory()  # type: ignore[operator]
    xd, xd_dot, xd_ddot = REF(0.0)
    try:
        ctrl.step(list(x0), xd, xd_dot, xd_ddot, 1e-3)
    except BarrierViolation:
        return True
    return False


@pytest.fixture(scope="module")
def mc_compensated() -> analysis.MonteCarloResult:
    return monte_carlo_settling(COMPENSATED, plants.ExampleA, 60, BOX, 1.0, 1e-3, seed=1)


def test_monte_carlo_classification_agrees_with_the_first_step(
    mc_compensated: analysis.MonteCarloResult,
) -> None:
    r = mc_compensated
    assert len(r) == 60
    np.testing.assert_array_equal(r.x0, sample_box(60, BOX, seed=1))
    refused = np.array([_first_step_refused(COMPENSATED, x) for x in r.x0])
    np.testing.assert_array_equal(refused, r.mask(INADMISSIBLE))
    ok = r.mask(ADMISSIBLE)
    assert np.isfinite(r.settling_time[ok]).all() and np.isnan(r.settling_time[~ok]).all()
    assert (r.settling_time[ok] < 0.3).all()
    np.testing.assert_allclose(r.z1_0, r.x0[:, 0])  # xd(0) = 0
    np.testing.assert_array_equal(r.state_exceeded[ok], r.max_abs_x[ok, 1] >= 1.0)


def test_monte_carlo_summary(mc_compensated: analysis.MonteCarloResult) -> None:
    s = mc_compensated.summary()
    json.dumps(s, allow_nan=False)
    total = s["fraction_inadmissible"] + s["fraction_violated"] + s["fraction_admissible"]
    assert total == pytest.approx(1.0)
    assert s["n_inadmissible"] + s["n_violated"] + s["n_admissible"] == 60
    assert 0.5 < s["fraction_inadmissible"] < 0.9  # about 70 % for compensated mode
    assert s["n_settled"] == s["n_admissible"]
    assert s["settling_time_max"] == pytest.approx(float(np.nanmax(mc_compensated.settling_time)))
    assert s["settling_time_median"] <= s["settling_time_p95"] <= s["settling_time_max"]
    assert s["state_bounds"] == [0.6, 1.0] and s["box"] == [[-0.6, 0.6], [-1.0, 1.0]]
    assert s["fraction_state_exceeded_by_state"][0] == 0.0
    with pytest.raises(ConfigError):
        mc_compensated.mask("maybe")


def test_monte_carlo_without_a_barrier_has_no_inadmissible_start() -> None:
    factory = functools.partial(example_a_baseline, "dsc")
    r = monte_carlo_settling(factory, plants.ExampleA, 10, BOX, 0.5, 1e-3, seed=2)
    s = r.summary()
    assert s["n_inadmissible"] == 0 and s["n_violated"] == 0 and s["n_admissible"] == 10


def test_monte_carlo_in_worker_processes_equals_the_serial_run() -> None:
    args = (PAPER, plants.ExampleA, 12, BOX, 0.3, 1e-3)
    serial = monte_carlo_settling(*args, seed=5)
    parallel = monte_carlo_settling(*args, seed=5, jobs=2)
    np.testing.assert_array_equal(serial.status, parallel.status)
    np.testing.assert_array_equal(serial.settling_time, parallel.settling_time)
    np.testing.assert_array_equal(serial.violation_time, parallel.violation_time)


@pytest.mark.parametrize(
    "kwargs",
    [{"threshold": 0.0}, {"t_end": -1.0}, {"jobs": 0}, {"n_samples": 0}],
)
def test_monte_carlo_rejects_bad_arguments(kwargs: dict) -> None:
    args = {"n_samples": 2, "box": BOX, "t_end": 0.1, "dt": 1e-3, **kwargs}
    with pytest.raises(ConfigError):
        monte_carlo_settling(PAPER, plants.ExampleA, **args)


# ---------------------------------------------------------------------------- fixed time
@pytest.fixture(scope="module")
def ft_compensated() -> analysis.FixedTimeResult:
    return fixed_time_check(
        COMPENSATED, plants.ExampleA, levels=(0.2, 0.5, 0.9, 0.99), t_end=1.0, dt=1e-4
    )


def test_fixed_time_check_compensated_is_bounded(ft_compensated: analysis.FixedTimeResult) -> None:
    r = ft_compensated
    s = r.summary()
    json.dumps(r.to_dict(), allow_nan=False)
    assert s["label"] == "compensated" and s["n_starts"] == 8
    assert s["n_admissible"] == 8 and s["n_settled"] == 8 and s["bounded"]
    assert 0.05 < s["settling_time_max"] < 0.3
    assert s["largest_settled_level"] == 0.99
    np.testing.assert_allclose(np.sort(np.unique(r.abs_z1_0)), [0.12, 0.3, 0.54, 0.594])
    # Settling does not grow toward the barrier: the outermost start is not the slowest.
    by_level = s["settling_time_by_level"]
    assert by_level["0.99"] < by_level["0.5"]
    # The guaranteed bound is that of the analysis: 2000 s (paper's printed form 1400 s).
    assert s["t_max"] == pytest.approx(2000.0, rel=1e-9)
    assert s["t_max_paper"] == pytest.approx(1400.0, rel=1e-9)
    assert s["within_t_max"] and s["t_max_over_observed"] > 1000.0
    assert r.bound is not None and r.bound["nbar"][0] > 1000.0  # steep start near kb1
    ctrl = presets.example_a("compensated")
    assert r.bound["t_max"] == ctrl.fixed_time_bound(r.bound["nbar"])["t_max"]


def test_fixed_time_check_reports_barrier_hits() -> None:
    r = fixed_time_check(PAPER, plants.ExampleA, levels=(0.3, 0.95), t_end=1.0, dt=1e-4)
    s = r.summary()
    assert s["n_violated"] == 2 and s["n_admissible"] == 2
    assert set(s["violation_times"]) == {"0.95"} and s["violation_times"]["0.95"] < 0.01
    assert s["settling_time_by_level"]["0.95"] is None
    assert s["settling_time_by_level"]["0.3"] is not None


def test_fixed_time_check_of_a_baseline_has_no_bound() -> None:
    factory = functools.partial(example_a_baseline, "blf")
    r = fixed_time_check(factory, plants.ExampleA, levels=(0.5,), t_end=0.5, dt=1e-3)
    s = r.summary()
    assert r.bound is None and s["t_max"] is None and s["within_t_max"] is None
    assert s["label"] == "blf" and s["n_settled"] == 2


def test_fixed_time_check_needs_identity_coordinates() -> None:
    factory = functools.partial(presets.electromechanical, "paper")
    with pytest.raises(ConfigError) as info:
        fixed_time_check(factory, plants.Electromechanical, levels=(0.5,), t_end=0.01)
    assert info.value.field == "plant"


@pytest.mark.parametrize("kwargs", [{"levels": (1.0,)}, {"levels": (0.0,)}, {"offsets": (1.0,)}])
def test_fixed_time_check_rejects_bad_levels(kwargs: dict) -> None:
    with pytest.raises(ConfigError):
        fixed_time_check(PAPER, plants.ExampleA, t_end=0.01, **kwargs)


def test_plot_fixed_time(ft_compensated: analysis.FixedTimeResult) -> None:
    fig = analysis.plot_fixed_time({"compensated": ft_compensated}, title="t")
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    hlines = sorted(line.get_ydata()[0] for line in ax.lines if line.get_linestyle() in ("--", ":"))
    assert hlines == pytest.approx([1400.0, 2000.0])
    assert any("T_max" in t.get_text() for t in ax.texts)


def test_package_exports_the_modules() -> None:
    from fxtc.analysis import fixed_time, monte_carlo, plot, runs

    parts = (runs, monte_carlo, fixed_time, plot)
    for name in analysis.__all__:
        obj = getattr(analysis, name)
        homes = [m.__name__ for m in parts if name in m.__all__ and getattr(m, name) is obj]
        assert len(homes) == 1, (name, homes)
    assert {"monte_carlo_settling", "sample_box", "fixed_time_check"} <= set(analysis.__all__)
    assert analysis.fixed_time_check is fixed_time_check is fixed_time.fixed_time_check
