"""Fault parameters that hold one value for every run or one per run, and run selection."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc import _checks
from fxtc._arguments import of_run
from fxtc.errors import ConfigError

__all__ = ["FloatArray", "Param", "apply_many", "profile_many", "select"]

FloatArray = npt.NDArray[np.float64]
#: A fault parameter: one value for every run, or one per run (shape ``(M,)``).
Param = float | FloatArray


def _finite(value: object, name: str, *, allow_inf: bool = False) -> float:
    """Check a real number; a value of the wrong type is a parameter error too."""
    try:
        v = _checks.real(value, name)
    except TypeError:
        raise _checks.fail(name, value, "must be a real number") from None
    if not (math.isfinite(v) or (allow_inf and math.isinf(v))):
        raise _checks.fail(name, v, "must be finite")
    return v


def _param(value: object, name: str, *, allow_inf: bool = False) -> Param:
    """Check a finite real number, or a 1-D array of them (one per run)."""
    if not isinstance(value, np.ndarray | list | tuple):
        return _finite(value, name, allow_inf=allow_inf)
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{name}: must be real numbers ({err})", field=name) from err
    if arr.ndim != 1 or arr.size == 0:
        raise ConfigError(
            f"{name}: expected a number or an array of shape (M,), got shape {arr.shape}",
            field=name,
        )
    bad = np.flatnonzero(np.isnan(arr) if allow_inf else ~np.isfinite(arr))
    if bad.size:
        i = int(bad[0])
        raise _checks.fail(name, float(arr[i]), "must be finite", index=i)
    arr.setflags(write=False)
    return arr


def _check(value: Param, name: str, ok: Callable[[float], bool], rule: str) -> None:
    per_run = isinstance(value, np.ndarray)
    for i, v in enumerate(np.atleast_1d(value).tolist()):
        if not ok(v):
            raise _checks.fail(name, v, rule, index=i if per_run else None)


def _at(value: Param, i: int) -> float:
    return float(value[i]) if isinstance(value, np.ndarray) else value


def _scalar(*values: Param | None) -> bool:
    return not any(isinstance(v, np.ndarray) for v in values)


def _scalars(obj: object, *values: Param) -> tuple[float, ...]:
    """``values`` if none holds per-run values, for the one-run methods of ``obj``.

    On the hot path of :func:`fxtc.simulate` (every right-hand side): one type test per
    value, no conversion (a scalar parameter is stored as a ``float`` by :func:`_param`).
    """
    for v in values:
        if isinstance(v, np.ndarray):
            raise TypeError(
                f"{obj!r} has per-run parameters: call select(i) for run i, "
                "or use rhs_many/apply_many"
            )
    return values  # type: ignore[return-value]  # (no per-run value: every one is a float)


def profile_many(profile: Callable[[float], float], t: float) -> Param:
    """Evaluate a time profile for every run: ``profile.many(t)`` if it has one.

    Parameters
    ----------
    profile : callable
        A profile ``kappa(t)``.
    t : float
        Time [s].

    Returns
    -------
    float or numpy.ndarray
        A float for a profile with scalar parameters, else ``(M,)`` values.
    """
    many = getattr(profile, "many", None)
    if callable(many):
        return many(t)  # type: ignore[no-any-return]
    return float(profile(t))


def apply_many(fault: Any, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
    """Apply a fault to every run: ``fault.apply_many`` if it has one, else row by row.

    Parameters
    ----------
    fault : Fault
        Object with ``apply(t, x, u)`` and optionally ``apply_many(t, X, U)``.
    t : float
        Time [s].
    X : numpy.ndarray
        ``(M, n)`` plant states.
    U : numpy.ndarray
        ``(M,)`` commanded inputs.

    Returns
    -------
    numpy.ndarray
        ``(M,)`` applied inputs.

    Raises
    ------
    TypeError
        If the fault returns complex values (never truncated to their real part).
    """
    many = getattr(fault, "apply_many", None)
    if callable(many):
        out = np.asarray(many(t, X, U))
    else:
        out = np.array(
            [fault.apply(t, tuple(x), u) for x, u in zip(X.tolist(), U.tolist(), strict=True)]
        )
    if out.dtype.kind == "c":
        raise TypeError(
            f"{type(fault).__name__}.apply: returned complex values (dtype {out.dtype}): "
            "expected real numbers"
        )
    return np.asarray(out, dtype=np.float64)


def select(obj: Any, i: int) -> Any:
    """Return the object of run ``i`` (``obj.select(i)`` when it has one, else ``obj``).

    A user plant without ``select`` that declares ``per_run`` attributes gives a shallow
    copy holding row ``i`` of each (:func:`fxtc._arguments.of_run`).

    Parameters
    ----------
    obj : object
        A profile, fault, fault function or plant.
    i : int
        Run index.

    Returns
    -------
    object
        An equivalent object with scalar parameters.
    """
    return of_run(obj, i)
