"""simulate through the compiled loop: the same bits as the Python loop, stops, Ctrl-C."""

from __future__ import annotations

import os
import signal
import threading
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import fxtc
import numpy as np
import pytest
from fxtc import _fxtc, faults, plants, presets, simulation
from fxtc.errors import BarrierViolation, FxtcError, FxtcWarning, NumericalError
from fxtc.reference import ReferenceController
from fxtc.simulation import SimulationResult, Sine, simulate

FIELDS = ("t", "x", "x_ctrl", "xd", "u", "v", "z", "varrho", "theta_hat", "s")

#: Samples per block of the compiled loop (between two signal checks).
BLOCK = 4096


@contextmanager
def _loop(compiled: bool) -> Iterator[list[int]]:
    """Force the compiled (or the Python) loop; yield the list of compiled runs built."""
    built: list[int] = []
    real = _fxtc._Recorder

    class Spy:
        def __new__(cls, *args: Any) -> Any:
            return real(*args)

        @staticmethod
        def compiled(*args: Any) -> Any:
            built.append(1)
            return real.compiled(*args)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(simulation, "_COMPILED", compiled)
        mp.setattr(_fxtc, "_Recorder", Spy)
        yield built


def _run(
    compiled: bool, plant: Any, cfg: dict[str, Any], x0: Any, t_end: float, ref: Any, **kw: Any
) -> tuple[SimulationResult, fxtc.Controller]:
    ctrl = fxtc.Controller.from_config(cfg)
    with _loop(compiled) as built:
        res = simulate(plant, ctrl, x0, t_end, 1e-3, ref, progress=False, **kw)
    assert len(built) == (1 if compiled else 0)
    return res, ctrl


def _same_bits(a: Any, b: Any) -> None:
    a, b = np.asarray(a), np.asarray(b)
    assert a.dtype == b.dtype and a.shape == b.shape
    assert a.tobytes() == b.tobytes()


def _same_controller(a: fxtc.Controller, b: fxtc.Controller) -> None:
    _same_bits(a.get_state(), b.get_state())
    for name in ("z", "varrho", "theta_hat", "filter_state"):
        _same_bits(getattr(a, name), getattr(b, name))
    assert a.initialized == b.initialized
    ta, tb = a.terms, b.terms
    assert ta.keys() == tb.keys()
    for key in ta:
        _same_bits(ta[key], tb[key])


def _same_result(a: SimulationResult, b: SimulationResult) -> None:
    for name in FIELDS:
        _same_bits(getattr(a, name), getattr(b, name))
    assert a.info == b.info
    assert a.T0 == b.T0 and a.state_bounds == b.state_bounds
    va, vb = a.violation, b.violation
    if va is None or vb is None:
        assert va is None and vb is None
        return
    assert (va.time, va.k, va.index, va.z, va.kb) == (vb.time, vb.k, vb.index, vb.z, vb.kb)
    assert type(va.error) is type(vb.error)
    assert str(va.error) == str(vb.error)
    ca, cb = va.error.__cause__, vb.error.__cause__
    assert type(ca) is type(cb) and str(ca) == str(cb)


def _both(
    plant: Any, cfg: dict[str, Any], x0: Any, t_end: float, ref: Any, **kw: Any
) -> SimulationResult:
    """Run both loops, check every field and the controllers; return the compiled result."""
    fast, c_fast = _run(True, plant, cfg, x0, t_end, ref, **kw)
    slow, c_slow = _run(False, plant, cfg, x0, t_end, ref, **kw)
    _same_result(fast, slow)
    _same_controller(c_fast, c_slow)
    return fast


FAULTS: dict[str, Any] = {
    "none": lambda: None,
    "additive-abrupt": lambda: faults.AdditiveFault(faults.Abrupt(0.1)),
    "additive-incipient": lambda: faults.AdditiveFault(
        faults.Incipient(0.1, 8.0), faults.PaperChi(2.0, 0.5, 1.0)
    ),
    "loss": lambda: faults.LossOfEffectiveness(faults.Incipient(0.1, 5.0), 0.4),
    "bias": lambda: faults.Bias(faults.Abrupt(0.15), 0.5),
    "stuck": lambda: faults.Stuck(0.2, 0.1),
    "composite": lambda: faults.CompositeFault(
        faults.AdditiveFault(faults.Incipient(0.05, 8.0)),
        faults.LossOfEffectiveness(faults.Abrupt(0.1), 0.2),
        faults.Bias(faults.Abrupt(0.2), -0.5),
    ),
}


@pytest.mark.parametrize("fault", sorted(FAULTS))
@pytest.mark.parametrize("substeps", [1, 3])
def test_example_a_same_bits(fault: str, substeps: int) -> None:
    plant = plants.ExampleA(FAULTS[fault]())
    res = _both(
        plant, presets.example_a_config(), (0.2, -0.3), 0.4, Sine(0.5, 1.0), substeps=substeps
    )
    assert res.violation is None and len(res) == 401


@pytest.mark.parametrize("fault", sorted(FAULTS))
@pytest.mark.parametrize("disturbances", [False, True])
@pytest.mark.parametrize("substeps", [1, 2])
def test_electromechanical_same_bits(fault: str, disturbances: bool, substeps: int) -> None:
    plant = plants.Electromechanical(FAULTS[fault](), disturbances=disturbances)
    res = _both(
        plant,
        presets.electromechanical_config(),
        (0.2, 0.1, 0.0),
        0.4,
        Sine(1.0, 1.0, 0.3, 0.1),
        substeps=substeps,
    )
    assert len(res) > 300  # the stuck actuator stops some runs at a barrier


def test_barrier_violation_during_the_run() -> None:
    plant = plants.ExampleA(faults.Stuck(0.1, 50.0))
    res = _both(plant, presets.example_a_config(), (0.2, -0.3), 1.0, Sine(0.5, 1.0))
    v = res.violation
    assert v is not None and isinstance(v.error, BarrierViolation)
    assert v.k == len(res) > 100 and v.index == 2


def test_inadmissible_start_warns_on_both_loops() -> None:
    cfg = presets.example_a_config()
    for compiled in (True, False):
        with pytest.warns(FxtcWarning, match="is not admissible"):
            res, _ = _run(compiled, plants.ExampleA(), cfg, (0.9, 0.0), 1.0, Sine(0.5, 1.0))
        assert res.violation is not None and res.violation.k == 0 and len(res) == 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FxtcWarning)
        _both(plants.ExampleA(), cfg, (0.9, 0.0), 1.0, Sine(0.5, 1.0))


def test_non_finite_state_stops_with_the_same_error() -> None:
    plant = plants.Electromechanical(faults.Stuck(0.05, 1.7e308))
    res = _both(plant, presets.electromechanical_config(), (0.2, 0.0, 0.0), 1.0, Sine(0.5, 1.0))
    v = res.violation
    assert v is not None and v.k == 50 and "inputs must be finite" in str(v.error)


def test_plant_failure_stops_with_the_same_error() -> None:
    # From t = 0.05 the applied input is inf and sin(inf) of the paper's chi raises.
    fault = faults.CompositeFault(
        faults.Stuck(0.05, 1.7e308),
        faults.Bias(faults.Abrupt(0.05), 1.7e308),
        faults.AdditiveFault(faults.Abrupt(0.05)),
    )
    res = _both(
        plants.ExampleA(fault), presets.example_a_config(), (0.2, -0.3), 1.0, Sine(0.5, 1.0)
    )
    v = res.violation
    assert v is not None and isinstance(v.error, NumericalError)
    assert v.k == len(res) == 50 and v.time == 50 * 1e-3
    assert str(v.error) == "plant integration failed on [0.049, 0.05): math domain error"
    assert isinstance(v.error.__cause__, ValueError)


def test_reference_failure_stops_with_the_same_error() -> None:
    # omega t + phase overflows from the second sample on: math.sin raises.
    ref = Sine(0.0, 1e308, phase=1.797e308)
    res = _both(plants.ExampleA(), presets.example_a_config(), (0.2, -0.3), 1.0, ref)
    v = res.violation
    assert v is not None and type(v.error) is FxtcError and v.k == 1 == len(res)
    assert str(v.error) == "sample 1 (t = 0.001): ValueError: math domain error"


def test_other_controllers_and_plants_keep_the_python_loop() -> None:
    cfg = presets.example_a_config()
    ref = Sine(0.5, 1.0)
    with _loop(True) as built:
        simulate(
            plants.ExampleA(),
            ReferenceController(cfg),
            (0.2, -0.3),
            0.01,
            1e-3,
            ref,
            progress=False,
        )
        wrapped = faults.with_fault(plants.ExampleA(), faults.Bias(faults.Abrupt(0.0), 0.1))
        simulate(
            wrapped, fxtc.Controller.from_config(cfg), (0.2, -0.3), 0.01, 1e-3, ref, progress=False
        )
        simulate(
            plants.ExampleA(),
            fxtc.Controller.from_config(cfg),
            (0.2, -0.3),
            0.01,
            1e-3,
            lambda t: ref(t),
            progress=False,
        )
    assert built == []


def test_progress_bar_counts_every_sample(monkeypatch: pytest.MonkeyPatch) -> None:
    import tqdm

    counts: list[int] = []

    class Bar:
        def __init__(self, total: int, **kw: Any) -> None:
            self.total = total

        def update(self, n: int) -> None:
            counts.append(n)

        def close(self) -> None:
            counts.append(-1)

    monkeypatch.setattr(tqdm, "tqdm", Bar)
    cfg = presets.example_a_config()
    ctrl = fxtc.Controller.from_config(cfg)
    with _loop(True):
        res = simulate(
            plants.ExampleA(), ctrl, (0.2, -0.3), 10.0, 1e-3, Sine(0.5, 1.0), progress=True
        )
    assert len(res) == 10_001
    assert counts[:-1] == [BLOCK, BLOCK, 10_001 - 2 * BLOCK] and counts[-1] == -1


def _prefix(partial: SimulationResult, full: SimulationResult) -> None:
    k = len(partial)
    for name in FIELDS:
        _same_bits(getattr(partial, name), getattr(full, name)[:k])


def test_interrupt_keeps_the_blocks_done(monkeypatch: pytest.MonkeyPatch) -> None:
    import tqdm

    class Bar:
        def __init__(self, total: int, **kw: Any) -> None:
            pass

        def update(self, n: int) -> None:
            raise KeyboardInterrupt

        def close(self) -> None:
            pass

    cfg = presets.example_a_config()
    plant = plants.ExampleA(faults.AdditiveFault(faults.Abrupt(1.0)))
    ref = Sine(0.5, 1.0)
    full, _ = _run(False, plant, cfg, (0.2, -0.3), 10.0, ref)
    monkeypatch.setattr(tqdm, "tqdm", Bar)
    ctrl = fxtc.Controller.from_config(cfg)
    with _loop(True), pytest.raises(KeyboardInterrupt) as info:
        simulate(plant, ctrl, (0.2, -0.3), 10.0, 1e-3, ref, progress=True)
    partial = info.value.partial  # type: ignore[attr-defined]
    assert isinstance(partial, SimulationResult) and len(partial) == BLOCK
    assert partial.violation is None
    _prefix(partial, full)
    # The controller is left after the last recorded sample, as by the Python loop.
    _, same = _run(False, plant, cfg, (0.2, -0.3), (BLOCK - 1) * 1e-3, ref)
    _same_controller(ctrl, same)


def test_sigint_during_the_compiled_loop_keeps_the_samples(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import tqdm

    class Bar:
        """Sends SIGINT from another thread at the first block."""

        def __init__(self, total: int, **kw: Any) -> None:
            self.sent = False

        def update(self, n: int) -> None:
            if not self.sent:
                self.sent = True
                threading.Thread(target=os.kill, args=(os.getpid(), signal.SIGINT)).start()

        def close(self) -> None:
            pass

    cfg = presets.example_a_config()
    ref = Sine(0.5, 1.0)
    monkeypatch.setattr(tqdm, "tqdm", Bar)
    ctrl = fxtc.Controller.from_config(cfg)
    with _loop(True), pytest.raises(KeyboardInterrupt) as info:
        simulate(plants.ExampleA(), ctrl, (0.2, -0.3), 400.0, 1e-3, ref, progress=True)
    partial = info.value.partial  # type: ignore[attr-defined]
    k = len(partial)
    assert BLOCK <= k < 400_001 and k % BLOCK == 0
    monkeypatch.undo()
    full, _ = _run(False, plants.ExampleA(), cfg, (0.2, -0.3), k * 1e-3, ref)
    _prefix(partial, full)


def test_memory_is_checked_before_the_run_is_built() -> None:
    ctrl = fxtc.Controller.from_config(presets.example_a_config())
    with _loop(True) as built, pytest.raises(fxtc.errors.ConfigError, match="limit"):
        simulate(plants.ExampleA(), ctrl, (0.2, -0.3), 10.0, 1e-3, Sine(0.5, 1.0), memory_limit=1e5)
    assert built == []


def test_compiled_sim_refuses_a_wrong_state_length() -> None:
    cfg = presets.example_a_config()
    state = fxtc.Controller.from_config(cfg).get_state()
    with pytest.raises(fxtc.errors.InputError, match="x0"):
        _fxtc._Recorder.compiled(
            cfg,
            state,
            ("example_a",),
            ("none",),
            (0.5, 1.0, 0.0, 0.0),
            [0.2, -0.3, 0.0],
            10,
            1e-3,
            1,
        )


def test_a_recorder_is_fed_one_way_only() -> None:
    cfg = presets.example_a_config()
    state = fxtc.Controller.from_config(cfg).get_state()
    on_plant = _fxtc._Recorder.compiled(
        cfg, state, ("example_a",), ("none",), (0.5, 1.0, 0.0, 0.0), [0.2, -0.3], 10, 1e-3, 1
    )
    with pytest.raises(fxtc.errors.InputError, match="advances on its plant"):
        on_plant.step([0.2, -0.3], [0.2, -0.3], (0.0, 0.5, 0.0), 1e-3)
    assert on_plant.rows == 0
    assert on_plant.advance(3) and on_plant.rows == 3 and on_plant.stopped() is None
    stepped = _fxtc._Recorder(cfg, state, 4, 2)
    with pytest.raises(fxtc.errors.InputError, match="no plant"):
        stepped.advance(3)
    assert stepped.rows == 0 and stepped.stopped() is None
