"""A plant as :func:`fxtc.simulate_many` calls it: vectorised, its outputs checked and owned.

:class:`PlantView` gives the vectorised ``rhs``, ``measure`` and ``actuate`` of any plant (row
by row for a plant without the ``*_many`` methods). :func:`take` checks what a callback
returns: a wrong shape or complex values is :class:`Unusable` (no run can go on with it);
a user plant's output is copied, so a callback may reuse one output buffer.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc._arguments import declared, of_run
from fxtc.errors import FxtcError, FxtcWarning

__all__ = ["PlantView", "Unusable", "error_name", "take"]

FloatArray = npt.NDArray[np.float64]


class Unusable(FxtcError):
    """Marks an output of a plant callback that no run can use (raised up front at sample 0)."""


class _ShapeError(Unusable, ValueError):
    def __init__(self, what: str, got: tuple[int, ...], expected: tuple[int, ...]) -> None:
        super().__init__(f"{what} returned shape {got}, expected {expected}")


class _ComplexError(Unusable, TypeError):
    def __init__(self, what: str, dtype: Any) -> None:
        super().__init__(f"{what} returned complex values (dtype {dtype}): expected real numbers")


def error_name(err: BaseException) -> str:
    """Return the class name of ``err`` for a message (the builtin one of an output error)."""
    if isinstance(err, _ShapeError):
        return "ValueError"
    if isinstance(err, _ComplexError):
        return "TypeError"
    return type(err).__name__


def take(value: Any, what: str, shape: tuple[int, ...] | None, copy: bool) -> FloatArray:
    """Return a callback's output as a float64 array of ``shape``, the engine's own if ``copy``.

    A user callback may return one buffer that it reuses on the next call; ``copy`` makes the
    engine keep a copy, so that reuse is safe. Complex values are refused (never truncated).
    """
    if (
        not copy
        and type(value) is np.ndarray
        and value.dtype == np.float64
        and (shape is None or value.shape == shape)
    ):
        return value
    arr = np.asarray(value)
    if arr.dtype.kind == "c":
        raise _ComplexError(what, arr.dtype)
    if arr.dtype.kind == "O" and any(isinstance(v, complex) for v in arr.reshape(-1).tolist()):
        raise _ComplexError(what, "object")
    if shape is not None and arr.shape != shape:
        raise _ShapeError(what, arr.shape, shape)
    if copy or arr.dtype != np.float64:
        return np.array(arr, dtype=np.float64, copy=True)
    return arr


def _builtin(plant: Any) -> bool:
    """Whether every layer of ``plant`` is an fxtc plant (fresh arrays, no copy needed)."""
    while plant is not None:
        if not type(plant).__module__.startswith("fxtc."):
            return False
        plant = getattr(plant, "__dict__", {}).get("plant")
    return True


def _declares(plant: Any) -> bool:
    """Whether ``plant`` (or the plant a FaultyPlant wraps) declares per-run attributes."""
    return bool(declared(plant) or declared(getattr(plant, "__dict__", {}).get("plant")))


class PlantView:
    """The vectorised interface of a plant, with row-by-row fallbacks.

    ``copy`` is set for a user plant: what its callbacks return is copied into arrays of
    the engine's own, so a callback may reuse one output buffer. A row-by-row fallback of a
    plant that declares ``per_run`` attributes calls the plant of each row (its row ``i``).
    """

    def __init__(self, plant: Any, warn: bool = True) -> None:
        self.plant = plant
        self.copy = not _builtin(plant)
        self._rows: dict[int, Any] | None = {} if _declares(plant) else None
        inner = getattr(plant, "plant", None)  # a FaultyPlant forwards to its plant
        many = getattr(plant, "rhs_many", None)
        self.rhs_name = "rhs_many"
        if callable(many) and (inner is None or callable(getattr(inner, "rhs_many", None))):
            self.rhs: Callable[[float, FloatArray, FloatArray], Any] = many
        else:
            scalar = getattr(plant, "rhs", plant)
            if not callable(scalar):
                raise TypeError("plant must have rhs_many(t, X, U), rhs(t, x, u) or be callable")
            if warn:
                warnings.warn(
                    f"{type(plant).__name__} has no rhs_many(t, X, U): simulate_many calls its "
                    "rhs row by row (slow)",
                    FxtcWarning,
                    stacklevel=3,
                )
            self.rhs_name = "rhs"

            def rows(t: float, X: FloatArray, U: FloatArray) -> FloatArray:
                out = np.empty(X.shape)
                width = (X.shape[1],)
                for i, (x, u) in enumerate(zip(X.tolist(), U.tolist(), strict=True)):
                    f = scalar if self._rows is None else self.row(i, "rhs")
                    out[i] = take(f(t, x, u), "rhs", width, False)
                return out

            self.rhs = rows
        self.measure, self.measure_name = self._vectorised(plant, "measure")
        self.actuate, self.actuate_name = self._vectorised(plant, "actuate")

    def row(self, i: int, name: str) -> Any:
        """Return method ``name`` of the plant of row ``i`` (its declared per-run rows ``i``)."""
        if self._rows is None:  # nothing per-run: every row is the plant itself
            return getattr(self.plant, name, self.plant)
        plant = self._rows.get(i)
        if plant is None:
            plant = self._rows[i] = of_run(self.plant, i)
        return getattr(plant, name, plant)

    def _vectorised(
        self, plant: Any, name: str
    ) -> tuple[Callable[[FloatArray], FloatArray] | None, str]:
        many = getattr(plant, f"{name}_many", None)
        if callable(many):
            return many, f"{name}_many"
        scalar = getattr(plant, name, None)
        if not callable(scalar):
            return None, name

        def f(i: int) -> Any:
            return scalar if self._rows is None else self.row(i, name)

        if name == "measure":

            def measure(X: FloatArray) -> FloatArray:
                return np.array([take(f(i)(x), name, None, True) for i, x in enumerate(X.tolist())])

            return measure, name

        def actuate(U: FloatArray) -> FloatArray:
            return np.array([take(f(i)(u), name, (), False) for i, u in enumerate(U.tolist())])

        return actuate, name
