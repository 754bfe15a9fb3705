"""Composition of faults, and plants whose input passes through a fault."""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from fxtc._arguments import PerRun, declared
from fxtc._docs import documented
from fxtc.errors import ConfigError
from fxtc.faults._params import FloatArray, Param, apply_many
from fxtc.faults.models import Fault

__all__ = ["CompositeFault", "FaultyPlant", "check_runs", "take_runs", "with_fault"]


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
    or fault function is sliced, and so is every attribute that a user plant declares in
    its ``per_run`` tuple (an array whose first dimension is ``m``): the block gets a
    shallow copy of the user object holding rows ``lo .. hi - 1``.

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
        return _take_declared(obj, lo, hi, m)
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


def _take_declared(obj: Any, lo: int, hi: int, m: int) -> Any:
    """Return a shallow copy of a user object with rows ``lo .. hi - 1`` of its ``per_run``."""
    changed = {}
    for name in declared(obj):
        val = getattr(obj, name, None)
        if isinstance(val, np.ndarray) and val.ndim >= 1 and val.shape[0] == m:
            changed[name] = val[lo:hi]
        elif type(val).__module__.startswith("fxtc."):
            sub = take_runs(val, lo, hi, m)
            if sub is not val:
                changed[name] = sub
    if not changed:
        return obj
    new = copy.copy(obj)
    for name, val in changed.items():
        object.__setattr__(new, name, val)
    return new


def _attributes(obj: Any, private: bool) -> list[tuple[str, Any]]:
    """Return the attributes of ``obj`` (the private ones too if ``private``)."""
    names = [n for c in type(obj).__mro__ for n in getattr(c, "__slots__", ())]
    names += [n for n in getattr(obj, "__dict__", {}) if private or not n.startswith("_")]
    out = []
    for name in dict.fromkeys(names):
        try:
            out.append((name, object.__getattribute__(obj, name)))
        except AttributeError:
            continue
    return out


def check_runs(obj: Any, m: int, width: int, name: str = "plant") -> None:
    """Check the per-run parameters of a plant for ``m`` runs, before any run starts.

    An fxtc fault, profile or fault function holds one value or ``m`` (an ``(m,)`` array);
    :func:`take_runs` gives each block its rows. A user plant declares its per-run
    attributes by name, ``per_run = ("gain", "mass")``: each holds a number, an array
    whose first dimension is ``m`` or an fxtc model (a fault it applies itself), and each
    block gets its rows. Any other NumPy array of
    a user object whose first dimension is ``m`` (for ``m`` above the state dimension
    ``width``) is refused, since every thread count, block split and cluster would see it
    differently; the message says how to declare it.

    Parameters
    ----------
    obj : object
        The plant (or a part of it).
    m : int
        Number of runs.
    width : int
        State dimension (an array of a user object with ``m <= width`` rows is taken as a
        matrix of the model, not as per-run values).
    name : str, optional
        Path of ``obj`` in messages (default ``"plant"``).

    Raises
    ------
    fxtc.errors.ConfigError
        A per-run parameter of an fxtc model whose length is not ``m``, a declared per-run
        attribute that is missing or neither a number nor of ``m`` rows, or an undeclared
        per-run array of a user object, named by its path (``plant.fault.profile.T0``,
        ``plant.gain``).
    """
    _walk(obj, m, width, name, None, 0, set())


def _walk(
    obj: Any, m: int, width: int, path: str, user: str | None, depth: int, seen: set[int]
) -> None:
    """Check ``obj`` at ``path``; ``user`` is the path of the user object holding it, if any."""
    if depth > 6 or obj is None or isinstance(obj, str | bytes | int | float | bool):
        return
    if id(obj) in seen:  # shared or cyclic references are walked once
        return
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        if user:
            if m > max(width, 1) and obj.ndim >= 1 and obj.shape[0] == m:
                attr = path[len(user) + 1 :].split(".")[0].split("[")[0]
                raise ConfigError(
                    f"{path}: per-run array of shape {obj.shape} that the plant does not "
                    f"declare: add per_run = ({attr!r},) to its class, or hold other data "
                    f"of length {m} in a list",
                    field=path,
                )
        elif obj.ndim != 1 or obj.shape[0] != m:
            raise ConfigError(
                f"{path}: expected a number or shape ({m},), got {obj.shape}", field=path
            )
        return
    if isinstance(obj, tuple | list):
        for j, item in enumerate(obj[:64]):
            _walk(item, m, width, f"{path}[{j}]", user, depth + 1, seen)
        return
    module = type(obj).__module__
    if module.startswith("fxtc.faults."):
        for attr, val in _attributes(obj, False):
            _walk(val, m, width, f"{path}.{attr}", user, depth + 1, seen)
    elif module.startswith("fxtc."):
        for attr in ("plant", "fault"):
            if attr in getattr(obj, "__dict__", {}):
                _walk(obj.__dict__[attr], m, width, f"{path}.{attr}", user, depth + 1, seen)
    else:
        names = _check_declared(obj, m, width, path, depth, seen)
        for attr, val in _attributes(obj, True):
            if attr not in names and not callable(val):
                _walk(val, m, width, f"{path}.{attr}", user or path, depth + 1, seen)


def _check_declared(
    obj: Any, m: int, width: int, path: str, depth: int, seen: set[int]
) -> tuple[str, ...]:
    """Check the ``per_run`` attributes of a user object; return their names."""
    try:
        raw = object.__getattribute__(obj, "per_run")
    except AttributeError:
        return ()
    names = declared(obj)
    if not names and raw:
        raise ConfigError(
            f"{path}.per_run: expected a tuple of attribute names, got {raw!r}"[:190],
            field=f"{path}.per_run",
        )
    for name in names:
        where = f"{path}.{name}"
        try:
            val = getattr(obj, name)
        except AttributeError:
            raise ConfigError(
                f"{where}: declared in per_run but the plant has no such attribute", field=where
            ) from None
        if val is None:
            continue
        if type(val).__module__.startswith("fxtc."):  # a model of fxtc: sliced as such
            _walk(val, m, width, where, None, depth + 1, seen)
        elif isinstance(val, np.ndarray):
            if val.ndim == 0 or val.shape[0] != m:
                raise ConfigError(
                    f"{where}: per-run attribute, expected a number or shape ({m},), got "
                    f"{val.shape}",
                    field=where,
                )
        elif not isinstance(val, int | float | np.integer | np.floating) or isinstance(val, bool):
            raise ConfigError(
                f"{where}: per-run attribute, expected a number or a NumPy array of shape "
                f"({m},), got {type(val).__name__}",
                field=where,
            )
    return names
