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

from fxtc._docs import documented
from fxtc.faults._params import FloatArray, Param, _at, _check, _param, _scalars

__all__ = ["Saturation"]


class Saturation:
    """Saturated actuator: the applied input is ``clip(u, -limit, limit)`` from ``T0`` on.

    Parameters
    ----------
    limit : float or array_like
        The bound ``U > 0`` on ``|u_applied|`` (input units; ``inf`` for none), or an ``(M,)``
        array of per-run bounds for :func:`fxtc.simulate_many`.
    T0 : float or array_like, optional
        Time the limit starts to act [s], one for all runs or ``(M,)``; default ``None``:
        always (no onset).

    Raises
    ------
    fxtc.errors.ConfigError
        A limit that is not ``> 0`` (or NaN), or a non-finite ``T0``.
    """

    __slots__ = ("T0", "limit")

    def __init__(
        self, limit: Param | npt.ArrayLike, T0: Param | npt.ArrayLike | None = None
    ) -> None:
        self.limit = _param(limit, "limit", allow_inf=True)
        _check(self.limit, "limit", lambda v: v > 0.0, "must be > 0 (inf: no limit)")
        self.T0 = None if T0 is None else _param(T0, "T0")

    @property
    def onset(self) -> Param | None:
        """Float, numpy.ndarray or None: ``T0`` (``None``: the limit always acts)."""
        return self.T0

    @documented
    def apply(self, t: float, x: Sequence[float], u: float) -> float:
        """Return the applied input of one run."""
        # No onset: the limit has acted since -inf.
        lim, T0 = _scalars(self, self.limit, -math.inf if self.T0 is None else self.T0)
        if t < T0:
            return u
        return max(-lim, min(lim, u))

    @documented
    def apply_many(self, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
        """Return the applied inputs of every run."""
        U = np.asarray(U, dtype=np.float64)
        out: FloatArray = np.clip(U, -self.limit, self.limit)
        if self.T0 is None:
            return out
        return np.where(t < self.T0, U, out)

    @documented
    def select(self, i: int) -> Saturation:
        """Return the saturation of run ``i`` (scalar parameters)."""
        return Saturation(_at(self.limit, i), None if self.T0 is None else _at(self.T0, i))

    def __repr__(self) -> str:
        lim: Any = self.limit
        shown = f"array(M={lim.size})" if isinstance(lim, np.ndarray) else repr(lim)
        return f"Saturation(limit={shown}, T0={self.T0!r})"
