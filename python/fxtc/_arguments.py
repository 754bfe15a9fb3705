"""Models described by their constructor arguments: their ``repr`` and the model of one run.

A fault, profile, fault function or reference keeps its parameters as attributes named as
its constructor's arguments. :class:`Arguments` lists those names once per class and derives
``repr`` from them; :class:`PerRun` adds ``select(i)``, the same model with the parameters of
run ``i`` (a per-run ``(M,)`` array gives its entry ``i``, a nested model its own run ``i``).
A user plant declares its per-run attributes in ``per_run`` (:func:`declared`);
:func:`of_run` gives the plant of one run of such an object too.
"""

from __future__ import annotations

import copy
from typing import Any, ClassVar, Self

import numpy as np

from fxtc._docs import documented

__all__ = ["Arguments", "PerRun", "declared", "of_run"]


def _shown(value: object) -> str:
    """Return the ``repr`` of an argument, a tuple as the list it was given as."""
    return repr(list(value)) if isinstance(value, tuple) else repr(value)


def declared(obj: object) -> tuple[str, ...]:
    """Return the attribute names a user object declares per-run (its ``per_run``), or ``()``.

    Parameters
    ----------
    obj : object
        A plant or part of one; fxtc's own models declare nothing (they slice themselves).

    Returns
    -------
    tuple of str
        The names; ``()`` when ``per_run`` is absent or is not a tuple or list of strings.
    """
    if type(obj).__module__.startswith("fxtc."):
        return ()
    try:
        names = object.__getattribute__(obj, "per_run")
    except AttributeError:
        return ()
    if isinstance(names, tuple | list) and all(isinstance(n, str) for n in names):
        return tuple(names)
    return ()


def of_run(obj: object, i: int) -> object:
    """Return the object of run ``i``: ``obj.select(i)``, or a copy with its declared rows ``i``.

    Parameters
    ----------
    obj : object
        A model; a user object with ``per_run`` gets a shallow copy whose declared arrays are
        replaced by their row ``i`` (a float for an ``(M,)`` array), and its declared models
        by their ``select(i)``.
    i : int
        Run index.

    Returns
    -------
    object
        ``obj`` itself when it has neither ``select`` nor per-run arrays.
    """
    select = getattr(obj, "select", None)
    if callable(select):
        return select(i)
    changed = {}
    for name in declared(obj):
        val = getattr(obj, name, None)
        if isinstance(val, np.ndarray) and val.ndim >= 1:
            changed[name] = float(val[i]) if val.ndim == 1 else val[i]
        elif callable(pick := getattr(val, "select", None)):
            changed[name] = pick(i)
    if not changed:
        return obj
    new = copy.copy(obj)
    for name, val in changed.items():
        object.__setattr__(new, name, val)
    return new


def _of_run(value: object, i: int) -> object:
    """Return the value of run ``i`` of one argument."""
    if isinstance(value, np.ndarray):
        return float(value[i])
    return of_run(value, i)


class Arguments:
    """``repr`` from the constructor arguments a class names.

    ``_positional`` are the attributes passed (and shown) by position, ``_variadic`` the one
    attribute holding a ``*args`` tuple, if any, and ``_keywords`` those passed by name.
    """

    __slots__ = ()

    _positional: ClassVar[tuple[str, ...]] = ()
    _variadic: ClassVar[str | None] = None
    _keywords: ClassVar[tuple[str, ...]] = ()

    def _arguments(self) -> tuple[list[Any], dict[str, Any]]:
        """Return the positional and the keyword arguments that rebuild this object."""
        args = [getattr(self, name) for name in self._positional]
        if self._variadic is not None:
            args += getattr(self, self._variadic)
        return args, {name: getattr(self, name) for name in self._keywords}

    def __repr__(self) -> str:
        args, kwargs = self._arguments()
        shown = [_shown(v) for v in args] + [f"{k}={_shown(v)}" for k, v in kwargs.items()]
        return f"{type(self).__name__}({', '.join(shown)})"


class PerRun(Arguments):
    """:class:`Arguments` whose parameters may hold one value per run, with ``select(i)``."""

    __slots__ = ()

    @documented
    def select(self, i: int) -> Self:
        """Return the model of run ``i``."""
        args, kwargs = self._arguments()
        cls: Any = type(self)
        out: Self = cls(
            *(_of_run(v, i) for v in args), **{k: _of_run(v, i) for k, v in kwargs.items()}
        )
        return out
