"""The effort metrics of ``fxtc.simulate_many`` (``tv_u``, ``rms_u`` from ``effort_from``) and
the plants the compiled loop covers besides the plain ones: a saturated actuator, the
electromechanical plant seen through assumed coordinates, and a noisy measurement. Each gives
the NumPy loop's bits."""

from __future__ import annotations

import warnings
from typing import Any

import fxtc
import numpy as np
import pytest
from fxtc import faults, plants, presets
from fxtc.claims.robustness import MismatchedCoordinates, NoisyMeasurement
from fxtc.ensemble_compiled import compiled_spec, engine_spec
from fxtc.simulation import Sine

REF = Sine(0.5, 1.0)


class _NotCompiledA(plants.ExampleA):
    """Example A through the NumPy loop (the compiled loop takes the exact type only)."""


class _NotCompiledMismatch(MismatchedCoordinates):
    def assumed_coordinates(self) -> tuple[float, float] | None:
        return None


def _effort(res: Any, start: float) -> tuple[Any, Any]:
    sel = res.t >= start - 1e-12
    u = res.u[:, sel]
    tv = np.nansum(np.abs(np.diff(u, axis=1)), axis=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the refused run: no sample
        rms = np.sqrt(np.nanmean(u * u, axis=1))
    return tv, rms


@pytest.mark.parametrize("plant_type", [plants.ExampleA, _NotCompiledA])
def test_tv_and_rms_are_those_of_the_recorded_input(plant_type: Any) -> None:
    plant = plant_type(faults.AdditiveFault(faults.Abrupt(0.5)))
    assert (compiled_spec(plant, REF) is not None) == (plant_type is plants.ExampleA)
    x0 = np.array([[0.2, -0.3], [0.1, 0.2], [0.5, -5.0]])  # the last is refused (paper)
    cfg = presets.example_a_config("paper")
    res = fxtc.simulate_many(plant, cfg, x0, 1.5, 1e-3, REF, record_every=1, effort_from=0.7)
    tv, rms = _effort(res, 0.7)
    got_tv = res.metrics["tv_u"].to_numpy()
    got_rms = res.metrics["rms_u"].to_numpy()
    np.testing.assert_allclose(got_tv[:2], tv[:2], rtol=1e-12)
    np.testing.assert_allclose(got_rms[:2], rms[:2], rtol=1e-12)
    assert np.isnan(got_tv[2]) and np.isnan(got_rms[2])
    whole = fxtc.simulate_many(plant, cfg, x0[:2], 1.5, 1e-3, REF, record_every=1)
    tv0, rms0 = _effort(whole, 0.0)
    np.testing.assert_allclose(whole.metrics["tv_u"].to_numpy(), tv0, rtol=1e-12)
    np.testing.assert_allclose(whole.metrics["rms_u"].to_numpy(), rms0, rtol=1e-12)


def test_a_bad_effort_window_is_refused() -> None:
    with pytest.raises(fxtc.ConfigError, match="effort_from"):
        fxtc.simulate_many(
            plants.ExampleA(), presets.example_a_config("paper"), [[0.2, -0.3]], 0.1, 1e-3, REF,
            effort_from=-1.0,
        )  # fmt: skip


def test_a_saturated_actuator_runs_compiled_with_the_numpy_bits(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def fault() -> Any:
        limit = np.array([5.0, 15.0, np.inf])
        return faults.CompositeFault(
            faults.AdditiveFault(faults.Abrupt(0.5)), faults.Saturation(limit, T0=0.2)
        )

    fast, slow = plants.ExampleA(fault()), plants.ExampleA(fault())
    assert compiled_spec(fast, REF) is not None
    x0 = np.array([[0.2, -0.3]] * 3)
    cfg = presets.example_a_config("compensated")
    a = fxtc.simulate_many(fast, cfg, x0, 1.0, 1e-3, REF, record_every=1)
    # The per-run limit is sliced only in fxtc's own plants, so the NumPy loop is forced by
    # describing no plant as compiled (a user subclass with a per-run array is refused).
    monkeypatch.setattr(fxtc.ensemble, "_compiled_spec", lambda plant, reference: None)
    b = fxtc.simulate_many(slow, cfg, x0, 1.0, 1e-3, REF, record_every=1)
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.metrics.drop(columns="violation").equals(b.metrics.drop(columns="violation"))


def test_assumed_coordinates_run_compiled_with_the_numpy_bits() -> None:
    cfg = presets.electromechanical_config("paper")
    for dm, ll in ((1.0, 1.0), (0.8, 1.2)):
        em = plants.Electromechanical(faults.AdditiveFault(faults.Abrupt(0.02)))
        fast = MismatchedCoordinates(em, dm, ll)
        slow = _NotCompiledMismatch(em, dm, ll)
        assert compiled_spec(fast, REF) is not None and compiled_spec(slow, REF) is None
        x0 = [[0.2, 0.0, 0.0]]
        a = fxtc.simulate_many(fast, cfg, x0, 0.05, 1e-4, REF, record_every=1)
        b = fxtc.simulate_many(slow, cfg, x0, 0.05, 1e-4, REF, record_every=1)
        np.testing.assert_array_equal(a.u, b.u)
        np.testing.assert_array_equal(a.x, b.x)
    two = MismatchedCoordinates(em, [1.0, 0.8], [1.0, 1.2])
    assert compiled_spec(two, REF) is None  # per-run factors: the NumPy loop


@pytest.mark.parametrize("example", ["a", "em"])
def test_measurement_noise_runs_compiled_with_the_numpy_draws(
    example: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    if example == "a":
        cfg, dt, x0 = presets.example_a_config("compensated"), 1e-3, [[0.2, -0.3]] * 3

        def inner() -> Any:
            return plants.ExampleA(faults.AdditiveFault(faults.Abrupt(0.5)))
    else:
        cfg, dt, x0 = presets.electromechanical_config("paper"), 1e-4, [[0.2, 0.0, 0.0]] * 3

        def inner() -> Any:
            return plants.Electromechanical(faults.AdditiveFault(faults.Abrupt(0.02)))

    sigma = np.array([0.0, 1e-3, 1e-2])
    fast, slow = NoisyMeasurement(inner(), sigma, seed=3), NoisyMeasurement(inner(), sigma, seed=3)
    assert engine_spec(fast, REF)[1] is not None
    a = fxtc.simulate_many(fast, cfg, x0, 0.8 if example == "a" else 0.05, dt, REF,
                           record_every=1)  # fmt: skip
    # The same noisy plant through the NumPy loop: no compiled noise hook.
    monkeypatch.setattr(NoisyMeasurement, "measurement_noise", None)
    assert engine_spec(slow, REF) == (None, None)
    b = fxtc.simulate_many(slow, cfg, x0, 0.8 if example == "a" else 0.05, dt, REF,
                           record_every=1)  # fmt: skip
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.z, b.z)
    assert a.u is not None and not np.array_equal(a.u[0], a.u[2])
