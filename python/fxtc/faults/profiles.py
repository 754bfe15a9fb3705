"""Fault time profiles ``kappa(t)``: :class:`Incipient` and :class:`Abrupt`."""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np

from fxtc._arguments import PerRun
from fxtc._docs import documented, documented_as
from fxtc._fxtc import _libm_exp  # math.exp's bits (NumPy's exp may differ)
from fxtc.faults._params import FloatArray, Param, _check, _param, _scalar, _scalars

__all__ = ["Abrupt", "Incipient", "Profile"]


@runtime_checkable
class Profile(Protocol):
    """Protocol of a fault time profile ``kappa(t)`` with onset ``T0``."""

    T0: float

    @documented_as("profile")
    def __call__(self, t: float) -> float:
        """Return ``kappa(t - T0)``."""
        ...


class Incipient(PerRun):
    """Incipient fault profile ``kappa = 1 - exp(-nu (t - T0))`` for ``t >= T0``, else 0.

    Parameters
    ----------
    T0 : float
        Onset time [s].
    nu : float
        Evolution rate ``> 0`` [1/s] (the paper uses ``nu = 8``).

    Raises
    ------
    fxtc.errors.ConfigError
        If ``T0`` is not finite or ``nu`` is not finite and ``> 0``.
    """

    __slots__ = ("T0", "nu")
    _keywords = ("T0", "nu")

    def __init__(self, T0: Param, nu: Param) -> None:
        self.T0 = _param(T0, "T0")
        self.nu = _param(nu, "nu")
        _check(self.nu, "nu", lambda v: v > 0.0, "must be > 0")

    @documented_as("profile")
    def __call__(self, t: float) -> float:
        """Evaluate the profile."""
        T0, nu = _scalars(self, self.T0, self.nu)
        if t < T0:
            return 0.0
        return 1.0 - math.exp(-nu * (t - T0))

    @documented
    def many(self, t: float) -> Param:
        """Evaluate the profile for every run (per-run ``T0``/``nu`` allowed)."""
        if _scalar(self.T0, self.nu):
            return self(t)
        arg = np.broadcast_to(-self.nu * (t - self.T0), np.shape(self.T0 + self.nu))
        kappa = 1.0 - _libm_exp(np.ascontiguousarray(arg, dtype=np.float64))
        out: FloatArray = np.where(t < self.T0, 0.0, kappa)
        return out


class Abrupt(PerRun):
    """Abrupt fault profile: the exact unit step ``kappa = 1`` for ``t >= T0``, else 0.

    Parameters
    ----------
    T0 : float
        Onset time [s].

    Raises
    ------
    fxtc.errors.ConfigError
        If ``T0`` is not finite.
    """

    __slots__ = ("T0",)
    _keywords = ("T0",)

    def __init__(self, T0: Param) -> None:
        self.T0 = _param(T0, "T0")

    @documented_as("profile")
    def __call__(self, t: float) -> float:
        """Evaluate the profile."""
        (T0,) = _scalars(self, self.T0)
        return 0.0 if t < T0 else 1.0

    @documented
    def many(self, t: float) -> Param:
        """Evaluate the profile for every run (per-run ``T0`` allowed)."""
        if isinstance(self.T0, np.ndarray):
            return np.where(t < self.T0, 0.0, 1.0)
        return self(t)
