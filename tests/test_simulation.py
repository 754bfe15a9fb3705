"""The sampled-data simulator: RK4/ZOH against closed forms, faults, violations, files."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import fxtc
import numpy as np
import pytest
from conftest import load_vector
from fxtc import faults, plants, presets
from fxtc.errors import BarrierViolation, ConfigError, FxtcWarning, InputError, NumericalError
from fxtc.reference import ReferenceController
from fxtc.simulation import SimulationResult, Sine, load_npz, simulate


class LinearController:
    """u = -K x for a scalar plant, with the controller interface used by simulate."""

    def __init__(self, K: float, kb: float = 1e9, fail_at: int | None = None) -> None:
        self.K = K
        self.kb = kb
        self.fail_at = fail_at
        self.calls = 0
        self._z = np.zeros(1)
        self._u = 0.0
        self.seen: list[tuple[float, ...]] = []

    def step(self, x: Any, xd: float, xd_dot: float, xd_ddot: float, dt: float) -> float:
        if self.fail_at is not None and self.calls == self.fail_at:
            raise BarrierViolation(1, 2.0 * self.kb, self.kb)
        self.calls += 1
        self.seen.append(tuple(x))
        self._z = np.array([x[0] - xd])
        self._u = -self.K * x[0]
        return self._u

    z = property(lambda self: self._z.copy())
    varrho = property(lambda self: np.array([self._u]))
    theta_hat = property(lambda self: np.zeros(1))
    filter_state = property(lambda self: np.zeros(0))

    def to_config(self) -> dict[str, Any]:
        return {"kb": [self.kb], "mode": "linear"}


def zero_ref(t: float) -> tuple[float, float, float]:
    return (0.0, 0.0, 0.0)


def _phi(z: float) -> float:
    return 1.0 + z / 2.0 + z * z / 6.0 + z**3 / 24.0


@pytest.mark.parametrize("substeps", [1, 3])
def test_linear_loop_matches_rk4_zoh_closed_form(substeps: int) -> None:
    a, K, dt, x0, t_end = -0.7, 2.5, 0.05, 1.3, 2.0

    def plant(t: float, x: list[float], u: float) -> list[float]:
        return [a * x[0] + u]

    res = simulate(plant, LinearController(K), [x0], t_end, dt, zero_ref, substeps=substeps)
    h = dt / substeps
    R = 1.0 + a * h * _phi(a * h)  # RK4 transfer of y' = a y over h
    rho = R**substeps - (K / a) * (R**substeps - 1.0)  # per sample, with u = -K x_k held
    k = np.arange(len(res))
    np.testing.assert_allclose(res.x[:, 0], x0 * rho**k, rtol=1e-12)
    np.testing.assert_allclose(res.u, -K * x0 * rho**k, rtol=1e-12)
    np.testing.assert_array_equal(res.t, k * dt)
    assert len(res) == round(t_end / dt) + 1
    # ... and RK4 is within O(h^5) of the exact zero-order-hold solution.
    exact = math.exp(a * dt) - K * (math.exp(a * dt) - 1.0) / a
    assert abs(rho - exact) < 1e-7
    assert abs(rho - exact) > 0.0


def test_fault_is_evaluated_at_rk4_stage_times() -> None:
    def integrator(t: float, x: list[float], u: float) -> list[float]:
        return [u]

    dt = 0.1
    plant = faults.with_fault(integrator, faults.Bias(faults.Abrupt(0.13), 1.0))
    res = simulate(plant, LinearController(0.0), [0.0], 0.4, dt, zero_ref)
    # Step [0.1, 0.2): stages at 0.1 (kappa 0), 0.15, 0.15, 0.2 (kappa 1) -> 5 h / 6.
    expected = [0.0, 0.0, 5.0 * dt / 6.0, 5.0 * dt / 6.0 + dt, 5.0 * dt / 6.0 + 2 * dt]
    np.testing.assert_allclose(res.x[:, 0], expected, rtol=1e-14, atol=1e-16)
    assert res.T0 == 0.13


def test_controller_receives_controller_coordinates_and_v_is_physical() -> None:
    plant = plants.Electromechanical(faults.AdditiveFault(faults.Abrupt(10.0)))
    ctrl = ReferenceController.from_config(presets.electromechanical_config())
    res = simulate(plant, ctrl, (0.2, 0.0, 0.5), 0.01, 1e-4, Sine(1.0, 1.0))
    np.testing.assert_allclose(res.x_ctrl[:, 2], res.x[:, 2] / plant.Dm, rtol=1e-15)
    np.testing.assert_allclose(res.v, plant.L * plant.Dm * res.u, rtol=1e-15)
    np.testing.assert_allclose(res.barrier_margin, res.kb - np.abs(res.z))
    np.testing.assert_array_equal(res.xd[:, 0], np.sin(res.t))
    assert res.state_bounds == (1.2, 5.0, 20.0) and res.T0 == 10.0
    assert res.info["input_unit"] == "V" and res.info["mode"] == "paper"


def _vector_plant(name: str) -> tuple[Any, Sine]:
    if name == "example_a_paper":
        return plants.ExampleA(faults.AdditiveFault(faults.Abrupt(10.0))), Sine(0.5, 1.0)
    if name == "example_a_compensated":
        return plants.ExampleA(faults.AdditiveFault(faults.Abrupt(0.2))), Sine(0.5, 1.0)
    # The recording accumulated t += dt, so its samples sit just below k*dt and its fault
    # (onset 20 ms) first acted at the second RK4 stage of the step from 0.02 s: an onset
    # in (0.02, 0.02005] reproduces that exactly with t_k = k dt.
    return plants.Electromechanical(faults.AdditiveFault(faults.Abrupt(0.0200001))), Sine(1.0, 1.0)


@pytest.mark.parametrize(
    "name", ["example_a_paper", "example_a_compensated", "electromechanical_paper"]
)
def test_closed_loop_reproduces_the_recorded_vector_trajectories(
    controller_cls: Any, name: str
) -> None:
    vec = load_vector(name)
    steps = vec["steps"]
    plant, ref = _vector_plant(name)
    dt = steps[0]["dt"]
    x0 = list(steps[0]["x"])
    if isinstance(plant, plants.Electromechanical):
        x0[2] *= plant.Dm  # the vector holds controller coordinates
    ctrl = controller_cls.from_config(vec["config"])
    res = simulate(plant, ctrl, x0, (len(steps) - 1) * dt, dt, ref)
    assert res.violation is None and len(res) == len(steps)
    want_x = np.array([s["x"] for s in steps])
    want_u = np.array([s["u"] for s in steps])
    # Closed loop: ulp-level differences of an implementation are amplified by the high-gain
    # last step, so u is compared more loosely than the open-loop vector tolerance.
    np.testing.assert_allclose(res.x_ctrl, want_x, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(res.u, want_u, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(res.theta_hat[-1], steps[-1]["theta_hat"], rtol=1e-7, atol=1e-9)


def test_compiled_and_reference_controllers_agree_in_closed_loop(controller_cls: Any) -> None:
    def run(cls: Any) -> SimulationResult:
        plant = plants.Electromechanical(faults.AdditiveFault(faults.Abrupt(0.05)))
        return simulate(
            plant,
            cls.from_config(presets.electromechanical_config("compensated")),
            plant.x0,
            0.1,
            1e-4,
            Sine(1.0, 1.0),
        )

    a, b = run(controller_cls), run(ReferenceController)
    np.testing.assert_allclose(a.x, b.x, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.u, b.u, rtol=1e-8, atol=1e-9)


def test_runs_are_deterministic() -> None:
    def run() -> SimulationResult:
        plant = plants.ExampleA(faults.AdditiveFault(faults.Incipient(0.1, 8.0)))
        ctrl = ReferenceController.from_config(presets.example_a_config())
        return simulate(plant, ctrl, plant.x0, 0.3, 1e-3, Sine(0.5, 1.0))

    a, b = run(), run()
    assert a.x.tobytes() == b.x.tobytes() and a.u.tobytes() == b.u.tobytes()


def test_barrier_violation_is_recorded_not_raised() -> None:
    def plant(t: float, x: list[float], u: float) -> list[float]:
        return [u]

    res = simulate(plant, LinearController(1.0, kb=3.0, fail_at=5), [1.0], 1.0, 0.1, zero_ref)
    assert len(res) == 5 and res.x.shape == (5, 1) and res.z.shape == (5, 1)
    v = res.violation
    assert v is not None and not res.completed
    assert (v.k, v.index, v.z, v.kb) == (5, 1, 6.0, 3.0)
    assert v.time == pytest.approx(0.5)
    assert isinstance(v.error, BarrierViolation) and v.kind == "BarrierViolation"
    m = res.metrics()
    assert m["violation"] is True and m["finite"] is True


def test_real_controller_barrier_at_first_sample_gives_empty_result(controller_cls: Any) -> None:
    plant = plants.ExampleA()
    ctrl = controller_cls.from_config(presets.example_a_config())
    with pytest.warns(FxtcWarning, match=r"stage 1 .*0\.9.*kb = 0\.6.*admissible_start"):
        res = simulate(plant, ctrl, (0.9, 0.0), 1.0, 1e-3, Sine(0.5, 1.0))
    assert len(res) == 0 and res.x.shape == (0, 2) and res.s.shape == (0, 1)
    assert res.violation is not None and res.violation.index == 1 and res.violation.k == 0
    assert res.violation.z == pytest.approx(0.9) and res.violation.kb == 0.6
    m = res.metrics()
    assert m["violation"] is True
    assert m["t_c"] == {"0.05": None, "0.02": None, "0.01": None}
    assert m["max_abs_z1"] is None and m["u_min"] is None
    assert m["barrier_margin"] == [None, None] and m["state_margin"] == [None, None]


def test_plant_blow_up_is_recorded() -> None:
    def explosive(t: float, x: list[float], u: float) -> list[float]:
        return [math.exp(x[0] * 1e3)]

    res = simulate(explosive, LinearController(0.0), [1.0], 1.0, 0.1, zero_ref)
    assert res.violation is not None and isinstance(res.violation.error, NumericalError)
    assert len(res) == 1 and res.violation.k == 1
    assert res.metrics()["finite"] is False

    def infinite(t: float, x: list[float], u: float) -> list[float]:
        return [math.inf, 0.0]

    ctrl = ReferenceController.from_config(presets.example_a_config())
    res = simulate(infinite, ctrl, [0.2, -0.3], 1.0, 0.1, Sine(0.5, 1.0))
    assert res.violation is not None and isinstance(res.violation.error, InputError)
    assert len(res) == 1 and res.metrics()["finite"] is False


def test_argument_validation() -> None:
    plant = plants.ExampleA()
    ctrl = ReferenceController.from_config(presets.example_a_config())
    ref = Sine(0.5, 1.0)
    cases: list[tuple[dict[str, Any], str]] = [
        ({"dt": 0.0}, "dt"),
        ({"dt": math.nan}, "dt"),
        ({"t_end": -1.0}, "t_end"),
        ({"t_end": 0.0105}, "multiple"),
        ({"substeps": 0}, "substeps"),
        ({"x0": [0.2]}, "x0"),
        ({"x0": [0.2, math.nan]}, "x0"),
        ({"x0": ["a", "b"]}, "x0"),
    ]
    for kwargs, pattern in cases:
        args: dict[str, Any] = {"x0": [0.2, -0.3], "t_end": 0.01, "dt": 1e-3, "substeps": 1}
        args.update(kwargs)
        with pytest.raises(ConfigError, match=pattern):
            simulate(plant, ctrl, args["x0"], args["t_end"], args["dt"], ref, args["substeps"])
    with pytest.raises(TypeError, match=r"^substeps: expected an integer, got float$"):
        simulate(plant, ctrl, [0.2, -0.3], 0.01, 1e-3, ref, 1.5)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"^dt: expected a real number, got str$"):
        simulate(plant, ctrl, [0.2, -0.3], 0.01, "1e-3", ref)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        simulate(plant, ctrl, [0.2, -0.3], 0.01, 1e-3, 0.5)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        simulate(plant, object(), [0.2, -0.3], 0.01, 1e-3, ref)
    with pytest.raises(TypeError):
        simulate(42, ctrl, [0.2, -0.3], 0.01, 1e-3, ref)
    with pytest.raises(TypeError):
        simulate(plant, ctrl, [0.2, -0.3], 0.01, 1e-3, ref, bogus=True)  # type: ignore[call-arg]


def test_npz_and_csv_round_trip(tmp_path: Path) -> None:
    def plant(t: float, x: list[float], u: float) -> list[float]:
        return [u]

    res = simulate(plant, LinearController(1.0, kb=3.0, fail_at=4), [1.0], 1.0, 0.1, zero_ref)
    res.info["name"] = "case"
    p = res.save_npz(tmp_path / "r.npz")
    back = load_npz(p)
    for name in SimulationResult._ARRAYS:
        np.testing.assert_array_equal(getattr(back, name), getattr(res, name))
    assert back.violation is not None and isinstance(back.violation.error, BarrierViolation)
    assert back.violation.to_dict() == res.violation.to_dict()  # type: ignore[union-attr]
    assert back.info == res.info and back.dt == res.dt and back.T0 is None
    assert back.metrics() == res.metrics()

    ok = simulate(
        plants.ExampleA(faults.AdditiveFault(faults.Abrupt(0.005))),
        ReferenceController.from_config(presets.example_a_config()),
        (0.2, -0.3),
        0.01,
        1e-3,
        Sine(0.5, 1.0),
    )
    back = SimulationResult.load_npz(ok.save_npz(tmp_path / "ok.npz", compressed=False))
    assert back.violation is None and back.T0 == 0.005 and back.state_bounds == (0.6, 1.0)
    csv = ok.save_csv(tmp_path / "ok.csv")
    lines = csv.read_text().splitlines()
    header = lines[0].split(",")
    assert header[:3] == ["t", "x1", "x2"] and "s2" in header and "barrier_margin2" in header
    assert len(lines) == len(ok) + 1
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(table[:, header.index("u")], ok.u)
    np.testing.assert_array_equal(table[:, header.index("z1")], ok.z[:, 0])


def test_progress_bar_only_when_asked(capsys: pytest.CaptureFixture[str]) -> None:
    plant = plants.ExampleA()
    for progress, shown in ((None, False), (False, False), (True, True)):
        ctrl = ReferenceController.from_config(presets.example_a_config())
        simulate(plant, ctrl, (0.2, -0.3), 5.0, 1e-3, Sine(0.5, 1.0), progress=progress)
        err = capsys.readouterr().err
        assert ("sample" in err) is shown, (progress, err)


def test_sine_reference() -> None:
    ref = Sine(0.5, 2.0, phase=0.1, offset=0.2)
    xd, xd_dot, xd_ddot = ref(0.3)
    assert xd == pytest.approx(0.2 + 0.5 * math.sin(0.7))
    assert xd_dot == pytest.approx(1.0 * math.cos(0.7))
    assert xd_ddot == pytest.approx(-2.0 * math.sin(0.7))
    with pytest.raises(ConfigError, match="omega"):
        Sine(1.0, math.inf)
    assert fxtc.Sine is Sine and fxtc.simulate is simulate


# ------------------------------------------------------------------ nothing lost, bounded
class _Failing:
    """Example A whose rhs raises ``exc`` (or returns ``value``) from t >= 0.05 on."""

    def __init__(self, exc: BaseException | None = None, value: Any = None) -> None:
        self.exc = exc
        self.value = value
        self.inner = plants.ExampleA()

    def rhs(self, t: float, x: Any, u: float) -> Any:
        if t >= 0.05:
            if self.exc is not None:
                raise self.exc
            return self.value
        return self.inner.rhs(t, x, u)


@pytest.mark.parametrize(
    ("plant", "kind"),
    [
        (_Failing(RuntimeError("boom")), "FxtcError"),
        (_Failing(TypeError("bad")), "FxtcError"),
        (_Failing(KeyError("k")), "FxtcError"),
        (_Failing(value=None), "FxtcError"),
        (_Failing(value=3.0), "FxtcError"),
        (_Failing(value=("a", "b")), "FxtcError"),
        (_Failing(ZeroDivisionError("z")), "NumericalError"),
    ],
)
def test_any_plant_exception_is_recorded_and_the_samples_kept(plant: Any, kind: str) -> None:
    ctrl = fxtc.Controller.from_config(presets.example_a_config())
    res = simulate(plant, ctrl, (0.2, -0.3), 1.0, 1e-3, Sine(0.5, 1.0))
    assert res.violation is not None and res.violation.kind == kind
    assert res.violation.k == 50 and len(res) == 50
    assert "plant integration failed on [0.049, 0.05)" in str(res.violation.error)
    assert res.violation.error.__cause__ is not None


@pytest.mark.parametrize("bad", [RuntimeError("ref"), "wrong arity"])
def test_a_failing_reference_is_recorded(bad: Any) -> None:
    base = Sine(0.5, 1.0)

    def ref(t: float) -> Any:
        if t >= 0.01:
            if isinstance(bad, BaseException):
                raise bad
            return (0.0, 0.0)
        return base(t)

    ctrl = fxtc.Controller.from_config(presets.example_a_config())
    res = simulate(plants.ExampleA(), ctrl, (0.2, -0.3), 1.0, 1e-3, ref)
    assert res.violation is not None and res.violation.k == 10 and len(res) == 10
    text = str(res.violation.error)
    if isinstance(bad, BaseException):
        assert text == "sample 10 (t = 0.01): RuntimeError: ref"
        assert res.violation.error.__cause__ is bad
    else:
        assert text == "reference: expected 3 numbers"


def test_keyboard_interrupt_propagates_with_the_partial_result() -> None:
    ctrl = fxtc.Controller.from_config(presets.example_a_config())
    with pytest.raises(KeyboardInterrupt) as info:
        simulate(_Failing(KeyboardInterrupt()), ctrl, (0.2, -0.3), 1.0, 1e-3, Sine(0.5, 1.0))
    partial = info.value.partial  # type: ignore[attr-defined]
    assert isinstance(partial, SimulationResult) and len(partial) == 50
    assert partial.x.shape == (50, 2)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"dt": 1e-300}, r"t_end / dt = .* samples \(t_end = 1\.0, dt = 1e-300\)"),
        ({"dt": 1e-12}, r"t_end = 1\.0, dt = 1e-12, substeps = 1 .*about 131 TiB"),
        ({"substeps": 10**30}, r"substeps = 10{30}: must be <= 10000"),
        ({"substeps": 0}, r"substeps = 0: must be >= 1"),
    ],
)
def test_unbounded_runs_are_refused(kwargs: dict[str, Any], match: str) -> None:
    args: dict[str, Any] = {"t_end": 1.0, "dt": 1e-3, "substeps": 1}
    args.update(kwargs)
    ctrl = fxtc.Controller.from_config(presets.example_a_config())
    with pytest.raises(ConfigError, match=match):
        simulate(plants.ExampleA(), ctrl, (0.2, -0.3), reference=Sine(0.5, 1.0), **args)


def test_result_arrays_beyond_the_memory_limit_are_refused_before_allocating() -> None:
    ctrl = fxtc.Controller.from_config(presets.example_a_config())
    with pytest.raises(ConfigError) as info:
        simulate(plants.ExampleA(), ctrl, (0.2, -0.3), 2e5, 1e-3, Sine(0.5, 1.0))
    text = str(info.value)
    assert "t_end = 200000.0, dt = 0.001, substeps = 1" in text and "GiB" in text
    with pytest.raises(ConfigError, match=r"about 1\.37 MiB, above the limit of 1 MiB"):
        simulate(
            plants.ExampleA(), ctrl, (0.2, -0.3), 10.0, 1e-3, Sine(0.5, 1.0), memory_limit=2**20
        )
    import fxtc.simulation as sim

    old = sim.MEMORY_LIMIT
    sim.MEMORY_LIMIT = 2**20
    try:
        with pytest.raises(ConfigError, match="above the limit of 1 MiB"):
            simulate(plants.ExampleA(), ctrl, (0.2, -0.3), 10.0, 1e-3, Sine(0.5, 1.0))
    finally:
        sim.MEMORY_LIMIT = old
    assert len(simulate(plants.ExampleA(), ctrl, (0.2, -0.3), 0.01, 1e-3, Sine(0.5, 1.0))) == 11


@pytest.mark.filterwarnings("ignore::fxtc.errors.FxtcWarning")
@pytest.mark.parametrize("x0", [(0.2, -0.3), (0.55, 0.9)])
def test_controller_ends_as_after_a_hand_written_loop(x0: tuple[float, float]) -> None:
    plant = plants.ExampleA(faults.AdditiveFault(faults.Abrupt(0.2)))
    ref = Sine(0.5, 1.0)
    used = fxtc.Controller.from_config(presets.example_a_config())
    used.step([0.1, 0.0], 0.0, 0.0, 0.0, 1e-3)  # not reset by simulate
    twin = used.__copy__()
    res = simulate(plant, used, x0, 0.5, 1e-3, ref)
    for k in range(len(res)):
        twin.step(res.x_ctrl[k], *res.xd[k], 1e-3)
    np.testing.assert_array_equal(used.get_state(), twin.get_state())
    np.testing.assert_array_equal(used.z, twin.z)
    np.testing.assert_array_equal(used.varrho, twin.varrho)
    np.testing.assert_array_equal(used.theta_hat, twin.theta_hat)
    np.testing.assert_array_equal(used.filter_state, twin.filter_state)
