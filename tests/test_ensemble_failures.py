"""simulate_many with user plants: copied outputs, refused inputs, a run's failure is its own.

Issue 23, points 3 and 4: a callback that reuses its output buffer gives the states of
:func:`fxtc.simulate`; a per-run array the engine cannot slice and complex input are refused
before the first run; an error of one run's ``actuate``, ``measure``, plant or reference is
recorded in that run's row; an output no run can use is raised up front; many runs failing
alike give one warning; a cluster's Ctrl-C or lost scheduler keeps the finished blocks.
"""

from __future__ import annotations

import warnings
from typing import Any

import fxtc
import numpy as np
import pandas as pd
import pytest
from fxtc import plants, presets
from fxtc.ensemble import simulate_many
from fxtc.errors import ConfigError, FxtcWarning
from fxtc.simulation import Sine, simulate
from test_ensemble import _check_run

INNER = plants.ExampleA()
REF = Sine(0.5, 1.0)
X0 = np.array([[0.2, -0.3], [0.1, -0.2], [0.15, 0.0], [0.0, 0.0]])


def _cfg() -> dict[str, Any]:
    return presets.example_a_config()


def _single(plant: Any, x0: Any, t_end: float, ref: Any = REF) -> fxtc.SimulationResult:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FxtcWarning)
        return simulate(plant, fxtc.Controller.from_config(_cfg()), x0, t_end, 1e-3, ref)


def _viol(res: Any) -> list[Any]:
    return list(res.metrics["violation"])


class _Reuse:
    """A plant whose rhs and rhs_many return one buffer that they overwrite on every call."""

    def __init__(self) -> None:
        self.buf = np.empty((0, 2))
        self.row = np.zeros(2)

    def rhs(self, t: float, x: Any, u: float) -> Any:
        self.row[:] = INNER.rhs(t, x, u)
        return self.row

    def rhs_many(self, t: float, X: Any, U: Any) -> Any:
        if self.buf.shape != X.shape:
            self.buf = np.empty(X.shape)
        self.buf[:] = INNER.rhs_many(t, X, U)
        return self.buf


class _ReuseRowsOnly(_Reuse):
    rhs_many = None  # type: ignore[assignment]


class _Actuator:
    """A plant whose scalar actuate raises for |u| > limit."""

    def __init__(self, limit: float = 5.0) -> None:
        self.limit = limit

    def rhs(self, t: float, x: Any, u: float) -> Any:
        return INNER.rhs(t, x, u)

    def rhs_many(self, t: float, X: Any, U: Any) -> Any:
        return INNER.rhs_many(t, X, U)

    def actuate(self, u: float) -> float:
        if abs(u) > self.limit:
            raise RuntimeError("actuator saturated")
        return u


class _BadShape(_Actuator):
    """``actuate_many`` or ``measure_many`` returns a wrong shape from sample ``after`` on.

    The sample is known from the time of the last ``rhs_many`` call (``t_k`` at sample
    ``k``), so the callbacks stay functions of the loop's calls, as the engine assumes.
    """

    def __init__(self, which: str, after: int) -> None:
        super().__init__(limit=np.inf)
        self.t = 0.0
        self.after = after
        if which == "actuate":
            self.actuate_many = self._actuate_many
        else:
            self.measure_many = self._measure_many

    def rhs_many(self, t: float, X: Any, U: Any) -> Any:
        self.t = t
        return INNER.rhs_many(t, X, U)

    def _late(self) -> bool:
        return self.t >= (self.after - 0.5) * 1e-3

    def _actuate_many(self, U: Any) -> Any:
        return np.zeros(len(U) + 1) if self._late() else U

    def _measure_many(self, X: Any) -> Any:
        return np.zeros((len(X), 3)) if self._late() else X


# ------------------------------------------------------------------------- point 3: copies
def test_reused_output_buffers_give_the_states_of_simulate() -> None:
    for plant in (_Reuse(), _ReuseRowsOnly()):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FxtcWarning)  # the row-by-row warning
            res = simulate_many(plant, _cfg(), X0, 0.3, 1e-3, REF, record_every=1, threads=1)
        assert res.x is not None and res.ok.all()
        for i in range(len(X0)):
            single = _single(_Reuse(), X0[i], 0.3)
            np.testing.assert_array_equal(res.x[i, : len(single)], single.x)


@pytest.mark.parametrize("m", [3, 8])
def test_a_per_run_array_of_a_user_plant_is_refused_before_the_first_run(m: int) -> None:
    calls: list[float] = []

    class Gains:
        def __init__(self) -> None:
            self.gain = np.linspace(1.0, 2.0, m)

        def rhs_many(self, t: float, X: Any, U: Any) -> Any:
            return INNER.rhs_many(t, X, U)

    def ref(t: float) -> Any:
        calls.append(t)
        return REF(t)

    x0 = np.tile([0.2, -0.3], (m, 1))
    for threads in (1, 2):
        with pytest.raises(ConfigError, match=rf"^plant\.gain: per-run array of shape \({m},\)"):
            simulate_many(Gains(), _cfg(), x0, 0.1, 1e-3, ref, threads=threads)
    assert calls == []


def test_complex_input_is_a_type_error_naming_the_field() -> None:
    cfg = _cfg()
    x0 = np.array([[0.2, -0.3]])
    with pytest.raises(TypeError, match=r"^x0: expected real numbers, got complex"):
        simulate_many(INNER, cfg, [[0.2 + 1e-9j, -0.3]], 0.1, 1e-3, REF)
    with pytest.raises(TypeError, match=r"^overrides\.alpha: expected real numbers"):
        simulate_many(INNER, cfg, x0, 0.1, 1e-3, REF, overrides={"alpha": [0.5 + 0j]})
    with pytest.raises(TypeError, match=r"^T0: expected real numbers"):
        simulate_many(INNER, cfg, x0, 0.1, 1e-3, REF, T0=np.array([0.1 + 1j]))

    class Complex:
        def rhs_many(self, t: float, X: Any, U: Any) -> Any:
            return INNER.rhs_many(t, X, U) + 0j

    with pytest.raises(TypeError, match=r"^rhs_many returned complex values"):
        simulate_many(Complex(), cfg, x0, 0.1, 1e-3, REF)


# ------------------------------------------------------------- point 4: a run's own failure
class _Sensors(_Actuator):
    """``actuate`` raises for u > 1, ``measure`` (scalar, a list) for x_1 > 0.35."""

    def __init__(self) -> None:
        super().__init__(limit=1.0)

    def actuate(self, u: float) -> float:
        if u > self.limit:
            raise RuntimeError("actuator saturated")
        return u

    def measure(self, x: Any) -> Any:
        if x[0] > 0.35:
            raise ValueError("sensor out of range")
        return list(x)


def test_callback_errors_give_the_rows_and_trajectories_of_simulate() -> None:
    # actuate fails at sample 3 and at sample 0; a good run; a barrier at the start.
    x0 = np.array([[0.0, 0.0], [-0.05, 0.1], [0.15, 0.0], [0.3, 0.0]])
    with pytest.warns(fxtc.RunFailureWarning, match="2 of 4 runs failed"):
        res = simulate_many(_Sensors(), _cfg(), x0, 0.02, 1e-3, REF, record_every=1, threads=1)
    ks = []
    for i in range(len(x0)):
        single = _single(_Sensors(), x0[i], 0.02)
        _check_run(res, i, single)
        ks.append(None if single.violation is None else single.violation.k)
    assert ks == [3, 0, None, 0]


def test_an_actuate_error_is_recorded_in_its_run_as_simulate_does() -> None:
    t_end = 0.3
    with pytest.warns(fxtc.RunFailureWarning, match=r"^simulate_many: 3 of 4 runs failed"):
        res = simulate_many(_Actuator(), _cfg(), X0, t_end, 1e-3, REF, threads=1)
    for i in range(len(X0)):
        single = _single(_Actuator(), X0[i], t_end)
        expected = None if single.violation is None else str(single.violation.error)
        assert _viol(res)[i] == expected, i
        assert res.ok[i] == (expected is None)
    assert res.metrics["violation"].dtype == object
    assert [v is None for v in _viol(res)] == res.ok.tolist()
    assert res.ok.any() and not res.ok.all()


@pytest.mark.parametrize("which", ["actuate", "measure"])
def test_a_wrong_output_shape_at_the_first_sample_is_raised(which: str) -> None:
    with pytest.raises(ValueError, match=rf"^{which}_many returned shape"):
        simulate_many(_BadShape(which, 0), _cfg(), X0, 0.1, 1e-3, REF, threads=1)


@pytest.mark.parametrize("which", ["actuate", "measure"])
def test_a_wrong_output_shape_later_is_recorded_in_every_run(which: str) -> None:
    with pytest.warns(fxtc.RunFailureWarning, match="4 of 4 runs failed with the same error"):
        res = simulate_many(_BadShape(which, 5), _cfg(), X0, 0.1, 1e-3, REF, threads=1)
    assert not res.ok.any()
    for text in _viol(res):
        assert text.startswith(f"sample 5 (t = 0.005): ValueError: {which}_many returned shape")
    assert (res.metrics["violation_k"] == 5).all()


def test_a_reference_returning_a_string_stops_the_runs_in_their_rows() -> None:
    def ref(t: float) -> Any:
        return "soon" if t > 0.01 else REF(t)

    res = simulate_many(INNER, _cfg(), X0, 0.1, 1e-3, ref, threads=1)  # no warning: shared
    assert not res.ok.any()
    assert all(v.startswith("sample 11 (t = 0.011): reference: ") for v in _viol(res))
    assert res.metrics["max_abs_z1"].notna().all()
    single = _single(INNER, X0[0], 0.1, ref)
    assert single.violation is not None and single.violation.k == 11


def test_good_runs_have_none_beside_failed_ones() -> None:
    res = simulate_many(INNER, _cfg(), np.array([[0.2, -0.3], [0.9, 0.5]]), 0.1, 1e-3, REF)
    assert _viol(res)[0] is None and isinstance(_viol(res)[1], str)


# ---------------------------------------------------------------- point 4: cluster gathering
class _Future:
    def __init__(self, key: str, value: Any) -> None:
        self.key = key
        self.value = value
        self.status = "finished" if not isinstance(value, BaseException) else "error"

    def result(self) -> Any:
        if isinstance(self.value, BaseException):
            raise self.value
        return self.value


class _Client:
    """A stand-in for ``distributed.Client`` that runs each block when it is mapped."""

    def __init__(self, fail_block: int | None = None) -> None:
        self.cancelled: list[str] = []
        self.fail_block = fail_block

    def map(self, func: Any, payloads: list[Any], key: list[str], **kwargs: Any) -> list[Any]:
        out = []
        for j, (p, k) in enumerate(zip(payloads, key, strict=True)):
            value = RuntimeError("worker died") if j == self.fail_block else func(p)
            out.append(_Future(k, value))
        return out

    def cancel(self, futures: list[Any]) -> None:
        self.cancelled.extend(f.key for f in futures)


def _stop_after(count: int, error: BaseException) -> Any:
    def as_completed(futures: list[Any]) -> Any:
        yield from futures[:count]
        raise error

    return as_completed


@pytest.mark.parametrize(
    "error", [KeyboardInterrupt(), OSError("Stream is closed")], ids=["ctrl-c", "lost"]
)
def test_ctrl_c_or_a_lost_scheduler_keeps_the_finished_blocks(
    error: BaseException, monkeypatch: pytest.MonkeyPatch
) -> None:
    distributed = pytest.importorskip("distributed")
    x0 = np.tile([0.2, -0.3], (10, 1)) + np.linspace(0, 0.05, 10)[:, None]
    local = simulate_many(INNER, _cfg(), x0, 0.1, 1e-3, REF, threads=1)
    monkeypatch.setattr(distributed, "as_completed", _stop_after(2, error))
    client = _Client()
    res = simulate_many(INNER, _cfg(), x0, 0.1, 1e-3, REF, client=client, block_size=3)
    assert not res.complete
    assert res.done.tolist() == [True] * 6 + [False] * 4
    assert client.cancelled and all(k.startswith("fxtc-simulate-many-") for k in client.cancelled)
    pd.testing.assert_frame_equal(res.metrics.iloc[:6], local.metrics.iloc[:6], check_exact=True)
    assert all(v.startswith("interrupted: block of runs 6..8") for v in _viol(res)[6:9])
    assert list(res.metrics["run"]) == list(range(10))
    assert not res.ok[6:].any()


def test_an_error_of_a_block_itself_propagates(monkeypatch: pytest.MonkeyPatch) -> None:
    distributed = pytest.importorskip("distributed")
    monkeypatch.setattr(distributed, "as_completed", lambda futures: iter(futures))
    x0 = np.tile([0.2, -0.3], (6, 1))
    with pytest.raises(RuntimeError, match="worker died"):
        simulate_many(INNER, _cfg(), x0, 0.1, 1e-3, REF, client=_Client(1), block_size=2)


def test_a_local_cluster_gives_the_local_table() -> None:
    distributed = pytest.importorskip("distributed")
    x0 = np.tile([0.2, -0.3], (7, 1)) + np.linspace(0, 0.05, 7)[:, None]
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None,
            silence_logs=50,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):  # fmt: skip
        with pytest.warns(fxtc.RunFailureWarning, match="7 of 7 runs failed") as rec:
            res = simulate_many(_Actuator(0.6), _cfg(), x0, 0.1, 1e-3, REF, client=client,
                                block_size=3)  # fmt: skip
    assert len(rec) == 1  # one warning for the call, none per block
    with pytest.warns(fxtc.RunFailureWarning, match="7 of 7 runs failed"):
        local = simulate_many(_Actuator(0.6), _cfg(), x0, 0.1, 1e-3, REF, threads=1)
    assert res.complete
    pd.testing.assert_frame_equal(res.metrics, local.metrics, check_exact=True)


# ------------------------------------------------------------- messages naming the field
@pytest.mark.parametrize(
    ("options", "error", "match"),
    [
        ({"overrides": [1, 2]}, TypeError, r"^overrides: expected a mapping"),
        ({"client": 1}, TypeError, r"^client: expected a distributed\.Client, got int"),
        ({"memory_limit": "lots"}, ConfigError, r"^memory_limit = 'lots': must be a number"),
        ({"T0": "x"}, ConfigError, r"^T0 = 'x': expected a number or an array of shape \(4,\)"),
        ({"T0": [0.1, np.nan, 0.1, 0.1]}, ConfigError, r"^T0: must not be NaN"),
        ({"substeps": 2**64}, ConfigError, r"^substeps = 18446744073709551616: must be <= "),
    ],
)
def test_bad_arguments_name_their_field(options: dict[str, Any], error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        simulate_many(INNER, _cfg(), X0, 0.1, 1e-3, REF, **options)


@pytest.mark.parametrize("engine", ["compiled", "numpy"])
def test_both_engines_check_a_per_run_fault_parameter_alike(
    engine: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    from fxtc import ensemble, faults

    if engine == "numpy":
        monkeypatch.setattr(ensemble, "_compiled_spec", lambda plant, reference: None)
    loe = faults.LossOfEffectiveness(faults.Abrupt(0.1), np.array([0.1, 0.2]))
    with pytest.raises(ConfigError, match=r"^plant\.fault\.rho: expected a number or shape \(4,\)"):
        simulate_many(plants.ExampleA(loe), _cfg(), X0, 0.1, 1e-3, REF)


class _BrittleFault:
    """A user fault whose model raises for x_1 > 0.22 after t = 0.02."""

    onset = 0.02

    def apply(self, t: float, x: Any, u: float) -> float:
        if t > 0.02 and x[0] > 0.22:
            raise RuntimeError("fault model broke")
        return u


def test_a_user_fault_error_is_recorded_in_its_run() -> None:
    from fxtc import faults

    x0 = np.array([[0.2, -0.3], [0.25, 0.0], [0.1, -0.1]])
    plant = faults.with_fault(plants.ExampleA(), _BrittleFault())
    res = simulate_many(plant, _cfg(), x0, 0.2, 1e-3, REF, threads=1, record_every=1)
    for i in range(len(x0)):
        single = _single(faults.with_fault(plants.ExampleA(), _BrittleFault()), x0[i], 0.2)
        _check_run(res, i, single)
    assert res.ok.tolist() == [True, False, True]
    assert (
        _viol(res)[1]
        == "plant integration failed on [0.02, 0.021): RuntimeError: fault model broke"
    )
