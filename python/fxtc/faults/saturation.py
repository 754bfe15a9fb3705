"""Actuator saturation ``|u_applied| <= U`` as a plant-side fault model.

:class:`Saturation` is a fault model like the others of :mod:`fxtc.faults` (``apply``,
``apply_many``, ``onset``, ``select``, per-run limits), so it composes with them through
:class:`fxtc.faults.CompositeFault` and :func:`fxtc.faults.with_fault`. Placed last in a
composite, it limits what the actuator delivers after the other faults::

    from fxtc import faults, plants

    fault = faults.CompositeFault(
        faults.AdditiveFault(faults.Abrupt(10.0)), faults.Saturation(15.0)
    )
    plant = plants.ExampleA(fault)

The controller is not told about the limit: its command is clipped by the plant.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc.errors import ConfigError
from fxtc.faults._params import FloatArray, Param

__all__ = ["Saturation"]


def _limit(value: object) -> Param:
    if isinstance(value, np.ndarray | list | tuple):
        arr = np.asarray(value, dtype=np.float64)
        if arr.ndim != 1 or arr.size == 0:
            raise ConfigError(f"limit: expected a number or a 1-D array, got shape {arr.shape}")
        bad = np.flatnonzero(~(arr > 0.0))
        if bad.size:
            i = int(bad[0])
            raise ConfigError(f"limit[{i}] = {arr[i]!r}: must be > 0", field="limit", index=i)
        return arr
    try:
        f = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"limit = {value!r}: must be a number", field="limit") from None
    if not f > 0.0:
        raise ConfigError(f"limit = {value!r}: must be > 0 (inf: no limit)", field="limit")
    return f


class Saturation:
    """Saturated actuator: the applied input is ``clip(u, -limit, limit)`` from ``T0`` on.

    Parameters
    ----------
    limit : float or array_like
        The bound ``U > 0`` on ``|u_applied|`` (input units; ``inf`` for none), or an ``(M,)``
        array of per-run bounds for :func:`fxtc.ensemble.simulate_many`.
    T0 : float, optional
        Time the limit starts to act [s]; default ``None``: always (no onset).

    Raises
    ------
    fxtc.errors.ConfigError
        A limit that is not ``> 0`` or a non-finite `T0`.
    """

    __slots__ = ("T0", "limit")

    def __init__(self, limit: float | npt.ArrayLike, T0: float | None = None) -> None:
        self.limit = _limit(limit)
        if T0 is not None and not (isinstance(T0, int | float) and math.isfinite(T0)):
            raise ConfigError(f"T0 = {T0!r}: must be a finite number or None", field="T0")
        self.T0 = None if T0 is None else float(T0)

    @property
    def onset(self) -> float | None:
        """Float or None: ``T0`` (``None``: the limit always acts and is no fault onset)."""
        return self.T0

    def apply(self, t: float, x: Sequence[float], u: float) -> float:
        """Return the applied input of one run.

        Parameters
        ----------
        t : float
            Time [s].
        x : sequence of float
            Plant state (unused).
        u : float
            Commanded input.

        Returns
        -------
        float
            ``clip(u, -limit, limit)`` (``u`` before ``T0``).

        Raises
        ------
        TypeError
            If the limit holds per-run values (use :meth:`select` or :meth:`apply_many`).
        """
        if isinstance(self.limit, np.ndarray):
            raise TypeError("Saturation has per-run limits: use apply_many or select(i)")
        if self.T0 is not None and t < self.T0:
            return u
        lim = self.limit
        return max(-lim, min(lim, u))

    def apply_many(self, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
        """Return the applied inputs of every run.

        Parameters
        ----------
        t : float
            Time [s].
        X : numpy.ndarray
            ``(M, n)`` plant states (unused).
        U : numpy.ndarray
            ``(M,)`` commanded inputs.

        Returns
        -------
        numpy.ndarray
            ``(M,)`` applied inputs.
        """
        if self.T0 is not None and t < self.T0:
            return np.asarray(U, dtype=np.float64)
        lim = self.limit
        out: FloatArray = np.clip(U, -lim, lim)
        return out

    def select(self, i: int) -> Saturation:
        """Return the saturation of run ``i`` (scalar limit).

        Parameters
        ----------
        i : int
            Run index.

        Returns
        -------
        Saturation
            The same model with ``limit[i]``.
        """
        lim = self.limit
        return Saturation(float(lim[i]) if isinstance(lim, np.ndarray) else lim, self.T0)

    def __repr__(self) -> str:
        lim: Any = self.limit
        shown = f"array(M={lim.size})" if isinstance(lim, np.ndarray) else repr(lim)
        return f"Saturation(limit={shown}, T0={self.T0!r})"
