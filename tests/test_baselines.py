"""Baseline controllers: laws against closed forms, interface, errors, and Example A."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from fxtc import baselines, plants, presets
from fxtc.baselines import BLFBaseline, DSCBaseline, baseline_from_config, example_a_baseline
from fxtc.errors import BarrierViolation, ConfigError, InputError
from fxtc.simulation import Sine, max_abs_in_window, simulate

REF = Sine(0.5, 1.0)


def integrator(t: float, x: list[float], u: float) -> list[float]:
    return [u]


# ---------------------------------------------------------------------------- laws
def test_dsc_first_order_matches_the_closed_form() -> None:
    # x' = u, u = -k (x - 0): RK4 of a constant input is exact, so x_k = x0 (1 - k dt)^k.
    ctrl = DSCBaseline([3.0], [])
    res = simulate(integrator, ctrl, [0.4], 1.0, 1e-3, Sine(0.0, 1.0), progress=False)
    k = np.arange(len(res))
    np.testing.assert_allclose(res.x[:, 0], 0.4 * (1.0 - 3e-3) ** k, rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(res.u, -3.0 * res.x[:, 0], rtol=1e-12)


def test_dsc_second_order_step_by_hand() -> None:
    ctrl = DSCBaseline([2.0, 5.0], [0.01])
    x, xd, xd_dot, dt = [0.3, -0.2], 0.1, 0.5, 1e-3
    u = ctrl.step(x, xd, xd_dot, 0.0, dt)
    z1 = 0.3 - 0.1
    v1 = -2.0 * z1 + xd_dot  # s_2(0) = varrho_1(0), so s_2_dot(0) = 0
    z2 = -0.2 - v1
    assert ctrl.z.tolist() == pytest.approx([z1, z2], abs=1e-15)
    assert u == pytest.approx(-5.0 * z2 - z1 + 0.0, abs=1e-15)
    assert ctrl.filter_state.tolist() == pytest.approx([v1], abs=1e-15)
    # Second call: the filter moved toward the new varrho_1 by the exact ZOH update.
    x2 = [0.25, -0.1]
    ctrl.step(x2, xd, xd_dot, 0.0, dt)
    v1b = -2.0 * (0.25 - 0.1) + xd_dot
    s_dot = (v1b - v1) / 0.01
    assert ctrl.z[1] == pytest.approx(-0.1 - v1, abs=1e-15)
    assert ctrl.varrho[1] == pytest.approx(-5.0 * (-0.1 - v1) - (0.25 - 0.1) + s_dot, abs=1e-12)
    assert ctrl.filter_state[0] == pytest.approx(v1b + (v1 - v1b) * math.exp(-0.1), abs=1e-15)


def test_blf_step_by_hand_and_without_feedforward() -> None:
    kb, k, c = [0.6, 1.0], [5.0, 40.0], [0.03, 0.2]
    x, xd, xd_dot = [0.2, -0.3], 0.0, 0.5
    z1 = 0.2
    d1 = 0.36 - z1 * z1
    xi1 = z1 / d1
    for ff in (True, False):
        ctrl = BLFBaseline(k, c, kb, [0.01], feedforward=ff)
        u = ctrl.step(x, xd, xd_dot, 0.0, 1e-3)
        v1 = -5.0 * z1 - 0.03 * xi1 + ((xd_dot - 0.5 * xi1) if ff else 0.0)
        z2 = -0.3 - v1
        d2 = 1.0 - z2 * z2
        xi2 = z2 / d2
        expected = -40.0 * z2 - 0.2 * xi2 - (d2 / d1) * z1  # ydot_2 = 0 at the first call
        assert ctrl.varrho[0] == pytest.approx(v1, abs=1e-14)
        assert u == pytest.approx(expected, abs=1e-12)


def test_blf_refuses_a_start_outside_the_barrier_and_keeps_its_state() -> None:
    ctrl = example_a_baseline("blf")
    with pytest.raises(BarrierViolation) as info:
        ctrl.step([0.7, 0.0], 0.0, 0.5, 0.0, 1e-3)
    assert info.value.index == 1 and info.value.kb == 0.6
    assert not ctrl.initialized
    ctrl.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
    before = (ctrl.z, ctrl.varrho, ctrl.filter_state)
    with pytest.raises(BarrierViolation) as info:
        ctrl.step([0.2, 5.0], 0.0, 0.5, 0.0, 1e-3)  # z_2 far outside kb_2 = 1
    assert info.value.index == 2
    for a, b in zip(before, (ctrl.z, ctrl.varrho, ctrl.filter_state), strict=True):
        np.testing.assert_array_equal(a, b)


def test_dsc_has_no_barrier() -> None:
    ctrl = example_a_baseline("dsc")
    u = ctrl.step([5.0, -7.0], 0.0, 0.5, 0.0, 1e-3)
    assert math.isfinite(u) and ctrl.z[0] == 5.0


# ---------------------------------------------------------------------------- interface
@pytest.mark.parametrize("kind", ["dsc", "blf"])
def test_interface_used_by_simulate(kind: str) -> None:
    ctrl = example_a_baseline(kind)
    cfg = ctrl.to_config()
    assert cfg["kind"] == kind and cfg["order"] == 2 and cfg["kb"] == [0.6, 1.0]
    assert ctrl.order == 2 and ctrl.mode == kind and ctrl.feedforward
    assert ctrl.z.shape == (2,) and ctrl.varrho.shape == (2,)
    assert ctrl.theta_hat.tolist() == [0.0, 0.0] and ctrl.filter_state.shape == (1,)
    res = simulate(plants.ExampleA(), ctrl, [0.2, -0.3], 0.5, 1e-3, REF, progress=False)
    assert res.completed and res.info["mode"] == kind
    assert res.kb.tolist() == [0.6, 1.0]
    # reset() and a rebuilt controller replay the same trajectory exactly.
    ctrl.reset()
    assert not ctrl.initialized and ctrl.z.tolist() == [0.0, 0.0]
    again = simulate(plants.ExampleA(), ctrl, [0.2, -0.3], 0.5, 1e-3, REF, progress=False)
    rebuilt = baseline_from_config(copy.deepcopy(cfg))
    third = simulate(plants.ExampleA(), rebuilt, [0.2, -0.3], 0.5, 1e-3, REF, progress=False)
    np.testing.assert_array_equal(res.u, again.u)
    np.testing.assert_array_equal(res.u, third.u)


def test_dsc_without_kb_reports_infinite_bounds_and_round_trips() -> None:
    ctrl = DSCBaseline([1.0, 2.0], [0.02], feedforward=False)
    cfg = ctrl.to_config()
    assert cfg["kb"] == [math.inf, math.inf] and cfg["feedforward"] is False
    again = DSCBaseline.from_config(cfg)
    assert again.to_config() == cfg


@pytest.mark.parametrize(
    ("build", "field"),
    [
        (lambda: DSCBaseline([1.0, 2.0], []), "tau"),
        (lambda: DSCBaseline([1.0, -2.0], [0.01]), "k"),
        (lambda: DSCBaseline([1.0, math.nan], [0.01]), "k"),
        (lambda: DSCBaseline([], []), "k"),
        (lambda: DSCBaseline([1.0], [], kb=[0.0]), "kb"),
        (lambda: BLFBaseline([1.0, 2.0], [0.1], [0.6, 1.0], [0.01]), "c"),
        (lambda: baseline_from_config({"kind": "pid"}), "kind"),
        (lambda: baseline_from_config({"kind": "dsc", "k": [1.0], "tau": [], "x": 1}), "x"),
        (lambda: baseline_from_config({"kind": "blf", "k": [1.0], "c": [1.0], "tau": []}), "kb"),
        (lambda: example_a_baseline("pid"), "kind"),
    ],
)
def test_invalid_configuration(build: object, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        build()  # type: ignore[operator]
    assert info.value.field == field


@pytest.mark.parametrize(
    ("args", "argument"),
    [
        (([0.1], 0.0, 0.0, 0.0, 1e-3), "x"),
        (([0.1, math.nan], 0.0, 0.0, 0.0, 1e-3), "x"),
        (([0.1, 0.0], math.inf, 0.0, 0.0, 1e-3), "xd"),
        (([0.1, 0.0], 0.0, 0.0, math.nan, 1e-3), "xd_ddot"),
        (([0.1, 0.0], 0.0, 0.0, 0.0, 0.0), "dt"),
        (([0.1, 0.0], 0.0, 0.0, 0.0, -1e-3), "dt"),
    ],
)
@pytest.mark.parametrize("kind", ["dsc", "blf"])
def test_invalid_step_input(kind: str, args: tuple, argument: str) -> None:
    ctrl = example_a_baseline(kind)
    with pytest.raises(InputError) as info:
        ctrl.step(*args)
    assert info.value.argument == argument
    assert not ctrl.initialized


# ---------------------------------------------------------------------------- Example A
def _run(ctrl: object, t_end: float = 5.0) -> dict:
    res = simulate(plants.ExampleA(), ctrl, [0.2, -0.3], t_end, 1e-3, REF, progress=False)
    assert res.completed
    m = res.metrics(T0=math.inf)
    m["after_2s"] = max_abs_in_window(res.t, res.z[:, 0], 2.0)
    return m


@pytest.fixture(scope="module")
def example_a_runs() -> dict[str, dict]:
    runs = {mode: _run(presets.example_a(mode)) for mode in ("paper", "compensated")}
    for kind in ("dsc", "blf"):
        runs[kind] = _run(example_a_baseline(kind))
        runs[f"{kind}-noff"] = _run(example_a_baseline(kind, feedforward=False))
    return runs


def test_baselines_track_example_a(example_a_runs: dict[str, dict]) -> None:
    for kind in ("dsc", "blf"):
        m = example_a_runs[kind]
        assert m["after_2s"] < 0.01, kind
        assert not m["violation"] and m["finite"]
        assert m["t_c"]["0.01"] is not None and m["t_c"]["0.01"] < 1.0


def test_comparison_with_the_fixed_time_law(example_a_runs: dict[str, dict]) -> None:
    r = example_a_runs
    # With the same information (feedforward of xd_dot, s_dot), compensated mode tracks at
    # least 3x tighter and reaches the 0.05 band sooner than either baseline.
    for kind in ("dsc", "blf"):
        assert r["compensated"]["after_2s"] * 3.0 < r[kind]["after_2s"]
        assert r["compensated"]["t_c"]["0.05"] < r[kind]["t_c"]["0.05"]
        assert r["paper"]["t_c"]["0.05"] < r[kind]["t_c"]["0.05"]
    # Without the feedforward (paper mode's information), the linear baselines are worse
    # than paper mode: larger tracking ripple, and they stay in the 0.05 band much later.
    for kind in ("dsc-noff", "blf-noff"):
        assert r[kind]["after_2s"] > r["paper"]["after_2s"] > 0.03
        tc = r[kind]["t_c"]["0.05"]
        assert tc is None or tc > r["paper"]["t_c"]["0.05"] + 1.0
    # The gains were matched on the peak control effort of paper mode (within 15 %).
    peak_paper = max(abs(r["paper"]["u_min"]), abs(r["paper"]["u_max"]))
    for kind in ("dsc", "blf"):
        peak = max(abs(r[kind]["u_min"]), abs(r[kind]["u_max"]))
        assert abs(peak / peak_paper - 1.0) < 0.15, (kind, peak, peak_paper)


def test_wrong_types_are_type_errors() -> None:
    with pytest.raises(TypeError, match="feedforward"):
        BLFBaseline([1.0], [0.1], [0.6], [], feedforward=1)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"k\[1\]: expected a real number, got str"):
        DSCBaseline([1.0, "2"], [0.01])  # type: ignore[list-item]
    for kind in ("dsc", "blf"):
        ctrl = example_a_baseline(kind)
        with pytest.raises(TypeError, match=r"x\[0\]: expected a real number, got str"):
            ctrl.step(["a", 0], 0.0, 0.0, 0.0, 1e-3)  # type: ignore[list-item]
        with pytest.raises(TypeError, match="x: expected a sequence"):
            ctrl.step("ab", 0.0, 0.0, 0.0, 1e-3)  # type: ignore[arg-type]
        with pytest.raises(TypeError, match="dt: expected a real number"):
            ctrl.step([0.1, 0.0], 0.0, 0.0, 0.0, "1e-3")  # type: ignore[arg-type]
        assert not ctrl.initialized


@pytest.mark.parametrize("kind", sorted(baselines.BASELINES))
def test_twenty_second_run_records_every_sample(kind: str) -> None:
    ctrl = example_a_baseline(kind)
    res = simulate(plants.ExampleA(), ctrl, [0.2, -0.3], 20.0, 1e-3, REF, progress=False)
    assert res.completed and len(res) == 20001
    assert np.isfinite(res.u).all() and res.violation is None
