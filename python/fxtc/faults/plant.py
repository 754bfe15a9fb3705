"""Composition of faults, and plants whose input passes through a fault."""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from fxtc._arguments import PerRun
from fxtc._docs import documented
from fxtc.faults._params import FloatArray, Param, apply_many
from fxtc.faults.models import Fault

__all__ = ["CompositeFault", "FaultyPlant", "take_runs", "with_fault"]


class CompositeFault(PerRun):
    """Several faults applied in sequence: ``u -> f_1 -> f_2 -> ... -> u_applied``.

    Parameters
    ----------
    *faults : Fault
        Objects with ``apply(t, x, u)``; the first one sees the command ``u``, each next one
        the output of the previous.
    """

    __slots__ = ("faults",)
    _variadic = "faults"

    def __init__(self, *faults: Fault) -> None:
        for f in faults:
            if not callable(getattr(f, "apply", None)):
                raise TypeError(f"{f!r} has no apply(t, x, u) method")
        self.faults: tuple[Fault, ...] = tuple(faults)

    @property
    def onset(self) -> Param | None:
        """Float, numpy.ndarray or None: the earliest onset of the components."""
        onsets: list[Any] = [f.onset for f in self.faults if getattr(f, "onset", None) is not None]
        if not onsets:
            return None
        if any(isinstance(o, np.ndarray) for o in onsets):
            per_run: Any = np.min(np.broadcast_arrays(*onsets), axis=0)
            return per_run  # type: ignore[no-any-return]
        return min(onsets)  # type: ignore[no-any-return]

    @documented
    def apply(self, t: float, x: Sequence[float], u: float) -> float:
        """Apply every component fault in order."""
        for f in self.faults:
            u = f.apply(t, x, u)
        return u

    @documented
    def apply_many(self, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
        """Apply every component fault in order, for every run."""
        for f in self.faults:
            U = apply_many(f, t, X, U)
        return U


class FaultyPlant(PerRun):
    """A plant whose input passes through a fault: ``rhs(t, x, fault.apply(t, x, u))``.

    Parameters
    ----------
    plant : object
        A callable ``f(t, x, u)`` or an object with ``rhs(t, x, u)``. Its ``measure``,
        ``actuate``, ``state_bounds``, ``state_names``, ``state_units``, ``input_name`` and
        ``input_unit`` attributes, when present, are forwarded.
    fault : Fault
        Object with ``apply(t, x, u)``.
    """

    _positional = ("plant", "fault")

    def __init__(self, plant: Any, fault: Fault) -> None:
        rhs = getattr(plant, "rhs", None)
        if rhs is None:
            if not callable(plant):
                raise TypeError("plant must be callable or have an rhs(t, x, u) method")
            rhs = plant
        if not callable(getattr(fault, "apply", None)):
            raise TypeError(f"{fault!r} has no apply(t, x, u) method")
        self.plant = plant
        self.fault = fault
        self._rhs: Callable[[float, Sequence[float], float], Sequence[float]] = rhs
        self._apply = fault.apply

    def __getattr__(self, name: str) -> Any:
        # Only called for attributes not found normally: forward plant metadata.
        if name in (
            "measure",
            "actuate",
            "measure_many",
            "actuate_many",
            "state_bounds",
            "state_names",
            "state_units",
            "input_name",
            "input_unit",
            "x0",
        ):
            return getattr(self.__dict__["plant"], name)
        raise AttributeError(name)

    @documented
    def rhs(self, t: float, x: Sequence[float], u: float) -> Sequence[float]:
        """Right-hand side with the faulty input."""
        return self._rhs(t, x, self._apply(t, x, u))

    __call__ = rhs

    @documented
    def rhs_many(self, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
        """Right-hand side of every run with the faulty inputs."""
        return np.asarray(
            self.plant.rhs_many(t, X, apply_many(self.fault, t, X, U)), dtype=np.float64
        )


def with_fault(plant: Any, fault: Fault) -> FaultyPlant:
    """Wrap a plant so that its input passes through ``fault``.

    Parameters
    ----------
    plant : object
        A callable ``f(t, x, u) -> dx/dt`` or an object with ``rhs(t, x, u)``.
    fault : Fault
        Object with ``apply(t, x, u) -> u_applied``.

    Returns
    -------
    FaultyPlant
        A plant with ``rhs(t, x, u) = plant(t, x, fault.apply(t, x, u))``; metadata such as
        ``measure``/``actuate``/``state_bounds`` is forwarded.
    """
    return FaultyPlant(plant, fault)


def take_runs(obj: Any, lo: int, hi: int, m: int) -> Any:
    """Restrict an object to runs ``lo .. hi - 1`` of ``m``.

    Every per-run parameter (an array of shape ``(m,)``) of an fxtc plant, fault, profile
    or fault function is sliced.

    Parameters
    ----------
    obj : object
        A plant, fault, profile or fault function (other objects are returned as they are).
    lo : int
        First run.
    hi : int
        One past the last run.
    m : int
        Number of runs the parameters are given for.

    Returns
    -------
    object
        ``obj`` itself when nothing is per-run, else a sliced copy.
    """
    if isinstance(obj, np.ndarray):
        return obj[lo:hi] if obj.ndim == 1 and obj.shape[0] == m else obj
    if isinstance(obj, tuple):
        parts = tuple(take_runs(o, lo, hi, m) for o in obj)
        return obj if all(a is b for a, b in zip(parts, obj, strict=True)) else parts
    if not type(obj).__module__.startswith("fxtc."):
        return obj
    if isinstance(obj, FaultyPlant):
        plant, fault = take_runs(obj.plant, lo, hi, m), take_runs(obj.fault, lo, hi, m)
        if plant is obj.plant and fault is obj.fault:
            return obj
        return FaultyPlant(plant, fault)
    names = [n for c in type(obj).__mro__ for n in getattr(c, "__slots__", ())]
    names += [n for n in getattr(obj, "__dict__", {}) if not n.startswith("_")]
    changed = {}
    for name in names:
        val = getattr(obj, name, None)
        sub = take_runs(val, lo, hi, m)
        if sub is not val:
            changed[name] = sub
    if not changed:
        return obj
    new = copy.copy(obj)
    for name, val in changed.items():
        object.__setattr__(new, name, val)
    return new
