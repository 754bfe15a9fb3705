"""Fault models: the input the plant receives, given the commanded one."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np

from fxtc._arguments import PerRun
from fxtc._docs import documented, shared_parameters
from fxtc.faults._params import FloatArray, Param, _check, _param, _scalars, profile_many

__all__ = ["AdditiveFault", "Bias", "Fault", "LossOfEffectiveness", "PaperChi", "Stuck"]


@runtime_checkable
class Fault(Protocol):
    """Protocol of an actuator fault: ``apply(t, x, u) -> u_applied``."""

    @property
    def onset(self) -> Param | None:
        """Float, numpy.ndarray or None: the time the fault starts acting (per run)."""
        ...

    @documented
    def apply(self, t: float, x: Sequence[float], u: float) -> float:
        """Return the input the plant receives."""
        ...


class PaperChi(PerRun):
    """The paper's fault function (75): ``chi(x, u) = gain (x_1 x_2 + weight sin u) + offset``.

    Parameters
    ----------
    gain : float, optional
        Multiplier of the bracket (paper: 5).
    weight : float, optional
        Weight of ``sin u`` (paper: 0.3).
    offset : float, optional
        Constant part (paper: 5).
    """

    __slots__ = ("gain", "offset", "weight")
    _keywords = ("gain", "weight", "offset")

    def __init__(self, gain: Param = 5.0, weight: Param = 0.3, offset: Param = 5.0) -> None:
        self.gain = _param(gain, "gain")
        self.weight = _param(weight, "weight")
        self.offset = _param(offset, "offset")

    def __call__(self, x: Sequence[float], u: float) -> float:
        """Evaluate ``chi``.

        Parameters
        ----------
        x : sequence of float
            Plant state; only ``x[0]`` and ``x[1]`` are used.
        u : float
            Input entering the fault (the held command).

        Returns
        -------
        float
            ``chi(x, u)``.
        """
        g, w, o = _scalars(self, self.gain, self.weight, self.offset)
        return g * (x[0] * x[1] + w * math.sin(u)) + o

    def many(self, X: FloatArray, U: FloatArray) -> FloatArray:
        """Evaluate ``chi`` for every run.

        Parameters
        ----------
        X : numpy.ndarray
            ``(M, n)`` plant states.
        U : numpy.ndarray
            ``(M,)`` inputs.

        Returns
        -------
        numpy.ndarray
            ``(M,)`` values.
        """
        out: FloatArray = self.gain * (X[:, 0] * X[:, 1] + self.weight * np.sin(U)) + self.offset
        return out


class _ProfiledFault(PerRun):
    """Common part of the faults driven by a time profile ``kappa(t)``."""

    __slots__ = ("profile",)
    _positional: ClassVar[tuple[str, ...]] = ("profile",)

    def __init__(self, profile: Callable[[float], float]) -> None:
        if not callable(profile):
            raise TypeError(f"profile must be callable, got {type(profile).__name__}")
        self.profile = profile

    @property
    def onset(self) -> Param | None:
        """Float, numpy.ndarray or None: ``profile.T0`` if the profile has one."""
        return getattr(self.profile, "T0", None)


class AdditiveFault(_ProfiledFault):
    """Additive actuator fault: ``u_applied = u + kappa(t) chi(x, u)`` (``docs/law.md`` §1).

    Parameters
    ----------
    profile : callable
        Time profile ``kappa(t)`` (e.g. :class:`Incipient`, :class:`Abrupt`); its ``T0``
        attribute, when present, is reported as :attr:`onset`.
    chi : callable, optional
        Fault function ``chi(x, u)``; default :class:`PaperChi`.
    """

    __slots__ = ("chi",)
    _positional = ("profile", "chi")

    def __init__(
        self,
        profile: Callable[[float], float],
        chi: Callable[[Sequence[float], float], float] | None = None,
    ) -> None:
        super().__init__(profile)
        self.chi = PaperChi() if chi is None else chi
        if not callable(self.chi):
            raise TypeError(f"chi must be callable, got {type(self.chi).__name__}")

    @documented
    def apply(self, t: float, x: Sequence[float], u: float) -> float:
        """Return ``u + kappa(t) chi(x, u)``."""
        kappa = self.profile(t)
        if kappa == 0.0:
            return u
        return u + kappa * self.chi(x, u)

    @documented
    def apply_many(self, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
        """Return ``U + kappa(t) chi(X, U)`` for every run (as :meth:`apply` row by row)."""
        kappa = profile_many(self.profile, t)
        if not isinstance(kappa, np.ndarray) and kappa == 0.0:
            return U
        many = getattr(self.chi, "many", None)
        if callable(many):
            chi = np.asarray(many(X, U), dtype=np.float64)
        else:
            chi = np.array(
                [self.chi(tuple(x), u) for x, u in zip(X.tolist(), U.tolist(), strict=True)]
            )
        out: FloatArray = U + kappa * chi
        if isinstance(kappa, np.ndarray):
            out = np.where(kappa == 0.0, U, out)
        return out


@shared_parameters
class LossOfEffectiveness(_ProfiledFault):
    """Partial loss of actuator effectiveness: ``u_applied = (1 - rho kappa(t)) u``.

    Parameters
    ----------
    {profile}
    rho : float
        Fraction of effectiveness lost once the fault is fully developed, in ``[0, 1]``.

    Raises
    ------
    fxtc.errors.ConfigError
        If ``rho`` is not in ``[0, 1]``.
    """

    __slots__ = ("rho",)
    _keywords = ("rho",)

    def __init__(self, profile: Callable[[float], float], rho: Param) -> None:
        super().__init__(profile)
        self.rho = _param(rho, "rho")
        _check(self.rho, "rho", lambda v: 0.0 <= v <= 1.0, "must lie in [0, 1]")

    @documented
    def apply(self, t: float, x: Sequence[float], u: float) -> float:
        """Return ``(1 - rho kappa(t)) u``."""
        (rho,) = _scalars(self, self.rho)
        return (1.0 - rho * self.profile(t)) * u

    @documented
    def apply_many(self, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
        """Return ``(1 - rho kappa(t)) U`` for every run."""
        out: FloatArray = (1.0 - self.rho * profile_many(self.profile, t)) * U
        return out


@shared_parameters
class Bias(_ProfiledFault):
    """Actuator bias: ``u_applied = u + kappa(t) b``.

    Parameters
    ----------
    {profile}
    b : float
        Bias once the fault is fully developed (input units).
    """

    __slots__ = ("b",)
    _keywords = ("b",)

    def __init__(self, profile: Callable[[float], float], b: Param) -> None:
        super().__init__(profile)
        self.b = _param(b, "b")

    @documented
    def apply(self, t: float, x: Sequence[float], u: float) -> float:
        """Return ``u + kappa(t) b``."""
        (b,) = _scalars(self, self.b)
        return u + self.profile(t) * b

    @documented
    def apply_many(self, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
        """Return ``U + kappa(t) b`` for every run."""
        out: FloatArray = U + profile_many(self.profile, t) * self.b
        return out


class Stuck(PerRun):
    """Stuck actuator: the applied input is ``value`` from ``T0`` on, ``u`` before.

    Parameters
    ----------
    T0 : float
        Time the actuator gets stuck [s].
    value : float
        The stuck input (input units).
    """

    __slots__ = ("T0", "value")
    _keywords = ("T0", "value")

    def __init__(self, T0: Param, value: Param) -> None:
        self.T0 = _param(T0, "T0")
        self.value = _param(value, "value")

    @property
    def onset(self) -> Param | None:
        """Float or numpy.ndarray: ``T0``."""
        return self.T0

    @documented
    def apply(self, t: float, x: Sequence[float], u: float) -> float:
        """Return ``u`` before ``T0`` and ``value`` from ``T0`` on."""
        T0, value = _scalars(self, self.T0, self.value)
        return u if t < T0 else value

    @documented
    def apply_many(self, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
        """Return ``U`` before ``T0`` and ``value`` from ``T0`` on, for every run."""
        out: FloatArray = np.where(t < self.T0, U, self.value)
        return out
