"""One set of type rules for every entry point of the binding: ``step``, ``step_batch``,
``update``, ``set_state`` and the configuration dict.

A real number is a ``float`` (or subclass), an ``int`` other than ``bool``, or a NumPy real
scalar. Exceptions raised while converting a value propagate: ``KeyboardInterrupt``,
``SystemExit`` and ``MemoryError`` as they are, others as the ``__cause__`` of the error.
"""

from __future__ import annotations

import datetime
from decimal import Decimal
from fractions import Fraction
from typing import Any

import numpy as np
import pytest
from controller_cases import snapshot
from fxtc import presets
from fxtc._fxtc import Controller, validate_config
from fxtc.errors import ConfigError

X0 = [0.2, -0.3]
GOOD = (X0, 0.0, 0.5, 0.0, 1e-3)
NAMES = ("x", "xd", "xd_dot", "xd_ddot", "dt")


def ctrl() -> Controller:
    return presets.example_a()


def running() -> Controller:
    c = ctrl()
    c.step(*GOOD)
    return c


class Bad(int):
    """An int whose ``__float__`` raises the exception it was given."""

    exc: BaseException = RuntimeError("boom")

    def __float__(self) -> float:
        raise type(self).exc


def bad(exc: BaseException) -> Any:
    cls = type("BadInt", (Bad,), {"exc": exc})
    return cls(1)


NOT_REAL = [
    pytest.param("0.2", id="str"),
    pytest.param(b"0.2", id="bytes"),
    pytest.param(0.2 + 0j, id="complex"),
    pytest.param(True, id="bool"),
    pytest.param(np.bool_(True), id="np-bool"),
    pytest.param(np.complex128(0.2), id="np-complex"),
    pytest.param(np.datetime64("2024-01-01"), id="datetime64"),
    pytest.param(datetime.datetime(2024, 1, 1), id="datetime"),
    pytest.param(Decimal("0.2"), id="Decimal"),
    pytest.param(Fraction(1, 5), id="Fraction"),
    pytest.param(np.array(0.2), id="0-d array"),
    pytest.param(None, id="None"),
]


# --- step and step_batch refuse the same values -------------------------------------------


@pytest.mark.parametrize("value", NOT_REAL)
@pytest.mark.parametrize("where", ["x", "xd", "dt"])
def test_step_and_step_batch_refuse_the_same_values(value: Any, where: str) -> None:
    c = running()
    before = snapshot(c)
    args = list(GOOD)
    batch: list[Any] = [np.array([X0, X0]), 0.0, 0.5, 0.0, 1e-3]
    if where == "x":
        args[0] = [value, -0.3]
        batch[0] = [[value, -0.3], [0.2, -0.3]]
    else:
        k = NAMES.index(where)
        args[k] = value
        batch[k] = value
    with pytest.raises(TypeError):
        c.step(*args)
    with pytest.raises(TypeError):
        c.step_batch(*batch)
    if where != "x":
        batch[NAMES.index(where)] = [value, value]
        with pytest.raises(TypeError):
            c.step_batch(*batch)
    assert snapshot(c) == before


@pytest.mark.parametrize(
    "array",
    [
        np.array([["0.2", "-0.3"]]),
        np.array([[0.2 + 1j, 0.0]]),
        np.array([[True, False]]),
        np.array([["2024-01-01", "2024-01-02"]], dtype="datetime64[D]"),
        np.array([[0.2, -0.3]], dtype=object),
    ],
    ids=["str", "complex", "bool", "datetime64", "object"],
)
def test_step_batch_refuses_non_real_arrays(array: np.ndarray) -> None:
    c = running()
    before = snapshot(c)
    with pytest.raises(TypeError, match=r"^x: expected a real-valued array, got dtype"):
        c.step_batch(array, 0.0, 0.5, 0.0, 1e-3)
    with pytest.raises(TypeError, match=r"^dt: expected a real-valued array"):
        c.step_batch(np.zeros((1, 2)), 0.0, 0.5, 0.0, array[0, :1])
    assert snapshot(c) == before


def test_step_batch_reads_real_dtypes_and_sequences_like_step() -> None:
    rows = [[0.2, -0.3], [0.21, -0.29]]
    ref = ctrl()
    expected = [ref.step(r, 0.0, 0.5, 0.0, 1e-3) for r in rows]
    for x in (rows, tuple(map(tuple, rows)), np.array(rows), np.array(rows, dtype=np.float32)):
        c = ctrl()
        got = c.step_batch(x, 0.0, 0.5, 0.0, 1e-3)["u"]
        if isinstance(x, np.ndarray) and x.dtype == np.float32:
            assert got.shape == (2,)
        else:
            assert got.tolist() == expected
    c = ctrl()
    got = c.step_batch(np.array(rows), [0.0, 0.0], (0.5, 0.5), np.zeros(2), [1e-3, 1e-3])["u"]
    assert got.tolist() == expected
    c = ctrl()
    ints = c.step_batch([[0, 0]], 0, 1, 0, 1)["u"]
    assert ints.tolist() == [ctrl().step([0.0, 0.0], 0.0, 1.0, 0.0, 1.0)]


def test_step_batch_type_error_names_row_and_entry() -> None:
    with pytest.raises(TypeError, match=r"^x\[1\]\[0\]: expected a real number, got str"):
        ctrl().step_batch([[0.2, -0.3], ["a", 0.0]], 0.0, 0.5, 0.0, 1e-3)
    with pytest.raises(TypeError, match=r"^dt\[1\]: expected a real number, got bool"):
        ctrl().step_batch([[0.2, -0.3], [0.2, -0.3]], 0.0, 0.5, 0.0, [1e-3, True])


# --- masked arrays ------------------------------------------------------------------------


def test_masked_arrays_are_refused_everywhere() -> None:
    c = running()
    before = snapshot(c)
    mx = np.ma.masked_array([0.2, 99.0], mask=[False, True])
    with pytest.raises(TypeError, match="masked"):
        c.step(mx, 0.0, 0.5, 0.0, 1e-3)
    with pytest.raises(TypeError, match="masked"):
        c.step_batch(np.ma.masked_array([[0.2, -0.3]], mask=[[False, True]]), 0.0, 0.5, 0.0, 1e-3)
    with pytest.raises(TypeError, match="masked"):
        c.set_state(np.ma.masked_array(c.get_state()))
    assert snapshot(c) == before
    with pytest.raises(ConfigError):
        Controller.from_config(dict(presets.example_a_config(), kb=np.ma.masked_array([0.6, 1.0])))


# --- exceptions raised during conversion --------------------------------------------------

FATAL = [KeyboardInterrupt(), SystemExit(3), MemoryError()]


@pytest.mark.parametrize("exc", FATAL, ids=lambda e: type(e).__name__)
@pytest.mark.parametrize("where", ["x", "xd", "dt"])
def test_fatal_exceptions_propagate_unchanged(exc: BaseException, where: str) -> None:
    c = running()
    before = snapshot(c)
    value = bad(exc)
    args = list(GOOD)
    if where == "x":
        args[0] = [value, -0.3]
    else:
        args[NAMES.index(where)] = value
    with pytest.raises(type(exc)) as info:
        c.step(*args)
    assert info.value is exc
    batch: list[Any] = [np.array([X0]), 0.0, 0.5, 0.0, 1e-3]
    if where == "x":
        batch[0] = [[value, -0.3]]
    else:
        batch[NAMES.index(where)] = [value]
    with pytest.raises(type(exc)) as info:
        c.step_batch(*batch)
    assert info.value is exc
    assert snapshot(c) == before


@pytest.mark.parametrize("exc", FATAL, ids=lambda e: type(e).__name__)
def test_fatal_exceptions_propagate_from_a_config_value(exc: BaseException) -> None:
    cfg = dict(presets.example_a_config(), alpha=bad(exc))
    with pytest.raises(type(exc)) as info:
        Controller.from_config(cfg)
    assert info.value is exc
    cfg = dict(presets.example_a_config(), kb=[bad(exc), 1.0])
    with pytest.raises(type(exc)):
        validate_config(cfg)


def test_memory_error_is_never_a_type_error() -> None:
    class NoMemory:
        def __array__(self, *args: Any, **kwargs: Any) -> np.ndarray:
            raise MemoryError

    with pytest.raises(MemoryError):
        ctrl().step_batch(NoMemory(), 0.0, 0.5, 0.0, 1e-3)
    with pytest.raises(MemoryError):
        ctrl().step_batch(np.zeros((1, 2)), NoMemory(), 0.5, 0.0, 1e-3)


def test_ordinary_exceptions_become_the_cause() -> None:
    err = RuntimeError("boom")
    with pytest.raises(TypeError, match=r"^xd: expected a real number") as info:
        ctrl().step(X0, bad(err), 0.5, 0.0, 1e-3)
    assert info.value.__cause__ is err
    with pytest.raises(TypeError, match=r"^x\[0\]: expected a real number") as info:
        ctrl().step([bad(err), 0.0], 0.0, 0.5, 0.0, 1e-3)
    assert info.value.__cause__ is err
    with pytest.raises(ConfigError, match=r"^alpha = ") as cinfo:
        Controller.from_config(dict(presets.example_a_config(), alpha=bad(err)))
    assert cinfo.value.__cause__ is err

    class Raising:
        def __array__(self, *args: Any, **kwargs: Any) -> np.ndarray:
            raise err

    with pytest.raises(TypeError, match=r"^x: expected") as info:
        ctrl().step_batch(Raising(), 0.0, 0.5, 0.0, 1e-3)
    assert info.value.__cause__ is err


def test_a_huge_int_is_not_a_real_number() -> None:
    with pytest.raises(TypeError, match="too large for a float") as info:
        ctrl().step(X0, 10**400, 0.5, 0.0, 1e-3)
    assert len(str(info.value)) < 200
    with pytest.raises(ConfigError, match="must be a real number") as cinfo:
        Controller.from_config(dict(presets.example_a_config(), beta=10**400))
    assert len(str(cinfo.value)) < 200


# --- the configuration follows the same rules ---------------------------------------------


@pytest.mark.parametrize("value", NOT_REAL)
def test_config_values_follow_the_same_rules(value: Any) -> None:
    with pytest.raises(ConfigError, match=r"^alpha = .*: must be a real number"):
        Controller.from_config(dict(presets.example_a_config(), alpha=value))
    with pytest.raises(ConfigError, match=r"^alpha = .*: must be a real number"):
        validate_config(dict(presets.example_a_config(), alpha=value))


@pytest.mark.parametrize(
    "value",
    [0.7, 7 / 10, np.float64(0.7), np.float32(0.75), 1, np.int64(1)],
    ids=["float", "expr", "f64", "f32", "int", "np-int"],
)
def test_config_real_numbers_accepted(value: Any) -> None:
    cfg = dict(presets.example_a_config(), b=value)
    assert validate_config(cfg)["b"] == float(value)
