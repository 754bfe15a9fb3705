"""Reference types of fxtc.references and from_spec."""

from __future__ import annotations

import math
import sys
import types

import fxtc
import numpy as np
import pytest
from fxtc import references as R
from fxtc.errors import ConfigError

TIMES = np.linspace(0.0, 7.3, 97).tolist()


def _numeric_derivatives(ref: R.Reference, t: float, h: float = 1e-4) -> tuple[float, float]:
    xm, xp = ref(t - h)[0], ref(t + h)[0]
    vm, vp = ref(t - h)[1], ref(t + h)[1]
    return (xp - xm) / (2 * h), (vp - vm) / (2 * h)


def test_sine_is_bit_identical_to_simulation_sine() -> None:
    for args in [(0.5, 1.0), (1.0, 2.5, 0.3, -0.2), (-3.0, 0.01, 10.0, 5.0)]:
        a, b = R.Sine(*args), fxtc.Sine(*args)
        for t in TIMES:
            assert a(t) == b(t)


@pytest.mark.parametrize(
    "ref",
    [
        R.Constant(0.7),
        R.Sine(0.5, 1.0, 0.2, 0.1),
        R.SumOfSines([0.3, 0.1], [1.0, 3.0], [0.0, 0.5], 0.05),
        R.Polynomial([0.1, -0.2, 0.03, 0.004]),
        R.SmoothStep(-0.2, 0.4, 1.0, 2.5),
    ],
    ids=repr,
)
def test_derivatives_are_consistent(ref: R.Reference) -> None:
    for t in TIMES:
        if isinstance(ref, R.SmoothStep) and min(abs(t - 1.0), abs(t - 3.5)) < 1e-3:
            continue
        d1, d2 = _numeric_derivatives(ref, t)
        _, v, a = ref(t)
        assert v == pytest.approx(d1, abs=1e-6)
        assert a == pytest.approx(d2, abs=1e-5)


def test_values() -> None:
    assert R.Constant(2.0)(5.0) == (2.0, 0.0, 0.0)
    assert R.Polynomial([1.0, 2.0, 3.0])(2.0) == (17.0, 14.0, 6.0)
    s = R.SumOfSines([1.0, 2.0], [1.0, 2.0])
    t = 0.7
    assert s(t)[0] == pytest.approx(math.sin(t) + 2 * math.sin(2 * t))
    step = R.SmoothStep(1.0, 3.0, start=2.0, duration=4.0)
    assert step(0.0) == (1.0, 0.0, 0.0)
    assert step(10.0) == (3.0, 0.0, 0.0)
    assert step(4.0) == pytest.approx((2.0, 2 * 30 / 16 / 4, 0.0))


def test_smooth_step_is_c2_at_both_ends() -> None:
    step = R.SmoothStep(0.0, 1.0, 1.0, 2.0)
    for t in (1.0, 3.0):
        for side in (t - 1e-9, t + 1e-9):
            _, v, a = step(side)
            assert abs(v) < 1e-6 and abs(a) < 1e-6


def _my_reference(t: float) -> tuple[float, float, float]:
    return (math.cos(t), -math.sin(t), -math.cos(t))


def test_python_reference_from_path_and_callable() -> None:
    mod = types.ModuleType("fxtc_test_refmod")
    mod.ref = _my_reference  # type: ignore[attr-defined]
    mod.Holder = type("Holder", (), {"f": staticmethod(_my_reference)})  # type: ignore[attr-defined]
    sys.modules[mod.__name__] = mod
    try:
        assert R.PythonReference("fxtc_test_refmod:ref")(0.3) == _my_reference(0.3)
        assert R.PythonReference("fxtc_test_refmod:Holder.f")(0.3) == _my_reference(0.3)
        ref = R.from_spec({"type": "python", "function": "fxtc_test_refmod:ref"}, allow_code=True)
        assert ref(1.0) == (_my_reference(1.0))
        with pytest.raises(ConfigError, match="no attribute") as err:
            R.PythonReference("fxtc_test_refmod:missing")
        assert err.value.field == "function"
    finally:
        del sys.modules[mod.__name__]
    assert R.PythonReference(_my_reference)(0.0) == (1.0, -0.0, -1.0)
    with pytest.raises(ConfigError, match="cannot import"):
        R.PythonReference("fxtc_no_such_module_xyz:f")
    with pytest.raises(ConfigError, match="module:attribute"):
        R.PythonReference("no_colon")
    with pytest.raises(TypeError, match="callable"):
        R.PythonReference("math:pi")
    with pytest.raises(TypeError, match="three numbers"):
        R.PythonReference(lambda t: (t, t))(0.0)
    with pytest.raises(ValueError, match="xd_dot"):
        R.PythonReference(lambda t: (t, math.nan, 0.0))(0.0)


@pytest.mark.parametrize(
    ("build", "exc", "field"),
    [
        (lambda: R.Constant(math.inf), ConfigError, "value"),
        (lambda: R.Constant("1"), TypeError, None),
        (lambda: R.Sine(True, 1.0), TypeError, None),
        (lambda: R.Sine(1.0, math.nan), ConfigError, "omega"),
        (lambda: R.SumOfSines([1.0], [1.0, 2.0]), ConfigError, "omegas"),
        (lambda: R.SumOfSines([], []), ConfigError, "amplitudes"),
        (lambda: R.SumOfSines([1.0], [1.0], [0.0, 0.0]), ConfigError, "phases"),
        (lambda: R.SumOfSines(1.0, [1.0]), TypeError, None),
        (lambda: R.SumOfSines(["a"], [1.0]), TypeError, None),
        (lambda: R.Polynomial([1.0, math.inf]), ConfigError, "coefficients"),
        (lambda: R.Polynomial("12"), TypeError, None),
        (lambda: R.SmoothStep(0.0, 1.0, duration=0.0), ConfigError, "duration"),
        (lambda: R.PythonReference(3), TypeError, None),
    ],
)
def test_validation(build: object, exc: type[Exception], field: str | None) -> None:
    with pytest.raises(exc) as err:
        build()  # type: ignore[operator]
    if field is not None:
        assert isinstance(err.value, ConfigError) and err.value.field == field
        assert field in str(err.value)


def test_from_spec_builds_each_type() -> None:
    cases = {
        "constant": ({"value": 0.3}, R.Constant(0.3)),
        "sine": ({"amplitude": 0.5, "omega": 1.0}, R.Sine(0.5, 1.0)),
        "sum_of_sines": (
            {"amplitudes": [0.3, 0.1], "omegas": [1.0, 3.0], "offset": 0.1},
            R.SumOfSines([0.3, 0.1], [1.0, 3.0], offset=0.1),
        ),
        "polynomial": ({"coefficients": [0.0, 0.1]}, R.Polynomial([0.0, 0.1])),
        "smooth_step": (
            {"initial": 0.0, "final": 0.4, "duration": 2.0},
            R.SmoothStep(0.0, 0.4, duration=2.0),
        ),
    }
    assert set(cases) | {"python"} == set(R.REFERENCE_TYPES)
    for kind, (params, expected) in cases.items():
        ref = R.from_spec({"type": kind, **params})
        assert type(ref) is type(expected)
        for t in TIMES[::10]:
            assert ref(t) == expected(t)
    assert isinstance(R.from_spec({"amplitude": 1.0, "omega": 2.0}), R.Sine)


def test_from_spec_errors_name_the_key() -> None:
    with pytest.raises(ConfigError, match=r"reference\.type = 'square'") as err:
        R.from_spec({"type": "square"})
    assert err.value.field == "reference.type"
    with pytest.raises(ConfigError, match=r"reference\.frequency: unknown key") as err:
        R.from_spec({"type": "sine", "amplitude": 1.0, "frequency": 2.0})
    assert err.value.field == "reference.frequency"
    with pytest.raises(ConfigError, match=r"reference\.omega: missing") as err:
        R.from_spec({"type": "sine", "amplitude": 1.0})
    with pytest.raises(ConfigError, match=r"reference\.duration") as err:
        R.from_spec({"type": "smooth_step", "initial": 0, "final": 1, "duration": -1})
    assert err.value.field == "reference.duration"
    with pytest.raises(ConfigError, match=r"ref\.amplitudes\[1\]") as err:
        R.from_spec(
            {"type": "sum_of_sines", "amplitudes": [1, math.nan], "omegas": [1, 2]}, section="ref"
        )
    assert err.value.field == "ref.amplitudes" and err.value.index == 1
    with pytest.raises(TypeError, match="mapping"):
        R.from_spec([("type", "sine")])  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"reference\.value"):
        R.from_spec({"type": "constant", "value": "high"})


def test_a_reference_drives_simulate() -> None:
    ref = R.from_spec({"type": "smooth_step", "initial": 0.0, "final": 0.2, "duration": 0.5})
    res = fxtc.simulate(
        fxtc.plants.ExampleA(), fxtc.presets.example_a(), [0.05, -0.1], 0.5, 1e-3, ref,
        progress=False,
    )  # fmt: skip
    assert res.completed
    assert res.xd[-1, 0] == pytest.approx(0.2)


def test_a_subclass_keeps_the_checks_and_the_repr_of_its_parent() -> None:
    class Shifted(R.Sine):
        def __call__(self, t: float) -> tuple[float, float, float]:
            xd, v, a = super().__call__(t)
            return (xd + 1.0, v, a)

    ref = Shifted(0.5, 2.0)
    assert ref(0.0) == (1.0, 1.0, -0.0)
    assert repr(ref) == "Shifted(amplitude=0.5, omega=2.0, phase=0.0, offset=0.0)"
    with pytest.raises(TypeError):
        Shifted("abc", 1.0)  # type: ignore[arg-type]
