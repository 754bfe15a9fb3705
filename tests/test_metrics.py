"""Metrics (docs/law.md §14, §11 item 25) on synthetic signals with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fxtc.errors import BarrierViolation, NumericalError
from fxtc.simulation import (
    SimulationResult,
    Violation,
    convergence_time,
    max_abs_in_window,
)


def synthetic(
    t: np.ndarray,
    z1: np.ndarray,
    x: np.ndarray | None = None,
    v: np.ndarray | None = None,
    T0: float | None = None,
    bounds: tuple[float, ...] | None = (1.0, 1.0),
    violation: Violation | None = None,
) -> SimulationResult:
    k = t.shape[0]
    z = np.column_stack([z1, 0.5 * z1])
    return SimulationResult(
        t=t,
        x=np.zeros((k, 2)) if x is None else x,
        x_ctrl=np.zeros((k, 2)),
        xd=np.zeros((k, 3)),
        u=np.zeros(k) if v is None else v / 2.0,
        v=np.zeros(k) if v is None else v,
        z=z,
        varrho=np.zeros((k, 2)),
        theta_hat=np.zeros((k, 2)),
        s=np.zeros((k, 1)),
        kb=np.array([0.6, 1.0]),
        dt=float(t[1] - t[0]) if k > 1 else 1.0,
        t_end=float(t[-1]) if k else 0.0,
        T0=T0,
        state_bounds=bounds,
        violation=violation,
    )


def test_convergence_time_of_an_exponential() -> None:
    t = np.arange(0, 5001) * 1e-3
    e = 0.2 * np.exp(-t / 0.1)
    for thr in (0.05, 0.02, 0.01):
        # |e| < thr from t* = 0.1 ln(0.2/thr) on: t_c = first sample with e < thr.
        t_star = 0.1 * math.log(0.2 / thr)
        tc = convergence_time(t, e, thr)
        assert tc is not None
        assert t_star <= tc < t_star + 1e-3 + 1e-12
        j = round(tc / 1e-3)
        assert e[j] < thr <= e[j - 1]


def test_convergence_time_requires_the_band_to_hold_until_T0() -> None:
    t = np.arange(0, 11) * 1.0
    e = np.array([1, 0.5, 0.01, 0.01, 0.3, 0.01, 0.01, 0.01, 0.9, 0.9, 0.9])
    assert convergence_time(t, e, 0.1) is None  # last samples are outside
    assert convergence_time(t, e, 0.1, T0=8.0) == 5.0  # re-entered at 5, held until T0
    assert convergence_time(t, e, 0.1, T0=4.0) == 2.0
    assert convergence_time(t, e, 0.1, T0=4.5) is None  # sample at 4 is outside
    assert convergence_time(t, e, 2.0) == 0.0  # always inside
    assert convergence_time(t, e, 0.1, T0=0.0) is None  # no sample before T0
    assert convergence_time(t, -e, 0.1, T0=8.0) == 5.0  # absolute value
    e_nan = e.copy()
    e_nan[6] = math.nan
    assert convergence_time(t, e_nan, 0.1, T0=8.0) == 7.0  # NaN counts as outside
    assert convergence_time(t, np.full(11, 0.1), 0.1) is None  # strict inequality
    with pytest.raises(ValueError, match="equal length"):
        convergence_time(t, e[:-1], 0.1)


def test_window_maximum() -> None:
    t = np.arange(0, 10) * 1.0
    y = np.array([5, -1, 2, -3, 0, 0, 7, -8, 1, 0.5])
    assert max_abs_in_window(t, y) == 8.0
    assert max_abs_in_window(t, y, 1.0, 6.0) == 3.0  # [1, 6): excludes the 7 at t = 6
    assert max_abs_in_window(t, y, 6.0) == 8.0
    assert max_abs_in_window(t, y, 20.0) is None
    assert max_abs_in_window(t, y, 9.0) == 0.5  # inclusive start, includes the last sample


def test_result_metrics_on_a_synthetic_run() -> None:
    t = np.arange(0, 2001) * 1e-2  # 0..20 s
    z1 = 0.2 * np.exp(-t / 0.1) + 0.004 * np.sin(t)
    z1[t >= 10.0] += 0.03 * np.sin(3 * t[t >= 10.0])
    x = np.column_stack([0.5 * np.sin(t), 0.8 * np.cos(t)])
    x[500, 1] = -0.95
    v = np.linspace(-20.0, 8.0, t.shape[0])
    res = synthetic(t, z1, x=x, v=v, T0=10.0, bounds=(0.6, 1.0))
    m = res.metrics()
    assert set(m) == {
        "t_c",
        "max_abs_z1",
        "max_abs_z1_1s_to_fault",
        "max_abs_z1_after_fault",
        "u_min",
        "u_max",
        "state_margin",
        "barrier_margin",
        "violation",
        "finite",
    }
    assert list(m["t_c"]) == ["0.05", "0.02", "0.01"]
    assert m["t_c"]["0.05"] == convergence_time(t, z1, 0.05, 10.0)
    assert m["t_c"]["0.05"] == pytest.approx(0.14, abs=0.011)
    assert m["t_c"]["0.01"] is not None
    assert m["max_abs_z1"] == pytest.approx(0.2)
    assert m["max_abs_z1_1s_to_fault"] == pytest.approx(np.max(np.abs(z1[(t >= 1) & (t < 10)])))
    assert m["max_abs_z1_1s_to_fault"] < 0.0045
    assert m["max_abs_z1_after_fault"] == pytest.approx(np.max(np.abs(z1[t >= 10])))
    assert m["max_abs_z1_after_fault"] > 0.02
    assert (m["u_min"], m["u_max"]) == (-20.0, 8.0)  # physical input v, not u
    assert m["state_margin"] == pytest.approx([0.1, 0.05], abs=1e-6)
    assert m["barrier_margin"] == pytest.approx([0.4, 0.9])
    assert m["violation"] is False and m["finite"] is True
    # Without a fault onset the window runs to the end.
    m2 = synthetic(t, z1, T0=None).metrics()
    assert m2["max_abs_z1_after_fault"] is None
    assert m2["t_c"]["0.01"] > 19.0  # the post-fault oscillation leaves the band until the end
    # Explicit arguments override the stored ones.
    m3 = res.metrics(T0=4.0, state_bounds=(1.0, 2.0), thresholds=(0.1,))
    assert list(m3["t_c"]) == ["0.1"]
    assert m3["state_margin"] == pytest.approx([0.5, 1.05], abs=1e-6)
    assert m3["max_abs_z1_after_fault"] == pytest.approx(np.max(np.abs(z1[t >= 4])))
    m4 = res.metrics(T0=math.inf)  # ignore the stored onset
    assert m4["max_abs_z1_after_fault"] is None
    assert m4["max_abs_z1_1s_to_fault"] == pytest.approx(np.max(np.abs(z1[t >= 1])))
    with pytest.raises(ValueError, match="state_bounds"):
        res.metrics(state_bounds=(1.0,))


def test_state_constraint_violation_and_non_finite_flags() -> None:
    t = np.arange(0, 101) * 1e-2
    x = np.zeros((101, 2))
    x[50, 0] = 0.7
    res = synthetic(t, np.zeros(101), x=x, bounds=(0.6, 1.0))
    m = res.metrics()
    assert m["violation"] is True and m["state_margin"][0] == pytest.approx(-0.1)
    assert synthetic(t, np.zeros(101), x=x, bounds=None).metrics()["state_margin"] is None
    z1 = np.zeros(101)
    z1[7] = math.nan
    m = synthetic(t, z1).metrics()
    assert m["finite"] is False and m["max_abs_z1"] is not None and math.isnan(m["max_abs_z1"])
    assert m["barrier_margin"] == [None, None]  # NaN -> None (JSON null)


def test_truncated_runs() -> None:
    t = np.arange(0, 51) * 1e-2  # stopped at 0.51 s
    z1 = 0.2 * np.exp(-t / 0.05)
    stop = Violation(0.51, 51, BarrierViolation(2, 1.5, 1.0), 2, 1.5, 1.0)
    m = synthetic(t, z1, T0=10.0, violation=stop).metrics()
    assert m["violation"] is True and m["finite"] is True
    assert m["t_c"] == {"0.05": None, "0.02": None, "0.01": None}  # not established up to T0
    # A stop after T0 keeps the convergence times.
    late = Violation(0.51, 51, BarrierViolation(1, 0.7, 0.6), 1, 0.7, 0.6)
    m = synthetic(t, z1, T0=0.3, violation=late).metrics()
    assert m["t_c"]["0.05"] == convergence_time(t, z1, 0.05, 0.3)
    numerical = Violation(0.51, 51, NumericalError("overflow"))
    assert synthetic(t, z1, violation=numerical).metrics()["finite"] is False
    assert numerical.to_dict()["kind"] == "NumericalError"
    assert Violation.from_dict(numerical.to_dict()).error.args == ("overflow",)
