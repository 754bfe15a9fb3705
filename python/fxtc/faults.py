"""Actuator-fault models.

A *time profile* is a callable ``kappa(t)`` in ``[0, 1]`` with an onset time ``T0``
(attribute ``T0``): :class:`Incipient` (the paper's (2)/(76)) and :class:`Abrupt` (its limit
``nu -> inf``, implemented as an exact unit step).

A *fault* is any object with ``apply(t, x, u) -> u_applied``: it maps the commanded input
``u`` (held by the zero-order hold) to the input the plant actually receives, given the time
``t`` and the plant state ``x`` (both at the RK4 stage being evaluated). Faults also expose
``onset`` (the time the fault starts, or ``None``). Available models:

=========================  =================================================================
class                      applied input
=========================  =================================================================
:class:`AdditiveFault`     ``u + kappa(t) chi(x, u)`` (the paper's fault, ``docs/law.md`` §1)
:class:`LossOfEffectiveness` ``(1 - rho kappa(t)) u``
:class:`Bias`              ``u + kappa(t) b``
:class:`Stuck`             ``u`` before ``T0``, a constant ``value`` from ``T0`` on
:class:`CompositeFault`    the faults applied one after the other
=========================  =================================================================

For a plant in the strict-feedback form (1) with unit input gain, substituting the applied
input for ``u`` gives exactly ``x_n_dot = u + f_n(x) + kappa chi(x, u)``. For the
electromechanical plant the fault acts on the voltage, ``V_a = V + kappa chi(x, V)``
(``docs/law.md`` §11 item 19). :func:`with_fault` wraps any plant; :class:`fxtc.plants.ExampleA` and
:class:`fxtc.plants.Electromechanical` also accept ``fault=`` directly.
"""

from __future__ import annotations

import copy
import math
import numbers
from collections.abc import Callable, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from fxtc.errors import ConfigError

__all__ = [
    "Abrupt",
    "AdditiveFault",
    "Bias",
    "CompositeFault",
    "Fault",
    "FaultyPlant",
    "Incipient",
    "LossOfEffectiveness",
    "PaperChi",
    "Profile",
    "Stuck",
    "with_fault",
]

FloatArray = npt.NDArray[np.float64]
#: A fault parameter: one value for every run, or one per run (shape ``(M,)``).
Param = float | FloatArray


def _finite(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{name} = {value!r}: must be a real number", field=name, value=value)
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f"{name} = {v!r}: must be finite", field=name, value=v)
    return v


def _param(value: object, name: str) -> Param:
    """Check a finite real number, or a 1-D array of them (one per run)."""
    if not isinstance(value, np.ndarray | list | tuple):
        return _finite(value, name)
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{name}: must be real numbers ({err})", field=name) from err
    if arr.ndim != 1 or arr.size == 0:
        raise ConfigError(
            f"{name}: expected a number or an array of shape (M,), got shape {arr.shape}",
            field=name,
        )
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        i = int(bad[0])
        raise ConfigError(f"{name}[{i}] = {float(arr[i])!r}: must be finite", field=name)
    arr.setflags(write=False)
    return arr


def _check(value: Param, name: str, ok: Callable[[float], bool], rule: str) -> None:
    flat = np.atleast_1d(value)
    for i, v in enumerate(flat.tolist()):
        if not ok(v):
            where = name if flat.ndim == 1 and np.ndim(value) == 0 else f"{name}[{i}]"
            raise ConfigError(f"{where} = {v!r}: {rule}", field=name, value=v)


def _at(value: Param, i: int) -> float:
    return float(value[i]) if isinstance(value, np.ndarray) else value


def _scalar(*values: Param) -> bool:
    return not any(isinstance(v, np.ndarray) for v in values)


def _per_run_error(obj: object) -> TypeError:
    return TypeError(
        f"{obj!r} has per-run parameters: call select(i) for run i, or use rhs_many/apply_many"
    )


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
    """
    many = getattr(fault, "apply_many", None)
    if callable(many):
        return np.asarray(many(t, X, U), dtype=np.float64)
    return np.array(
        [fault.apply(t, tuple(x), u) for x, u in zip(X.tolist(), U.tolist(), strict=True)],
        dtype=np.float64,
    )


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


def select(obj: Any, i: int) -> Any:
    """Return the object of run ``i`` (``obj.select(i)`` when it has one, else ``obj``).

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
    f = getattr(obj, "select", None)
    return f(i) if callable(f) else obj


@runtime_checkable
class Profile(Protocol):
    """Protocol of a fault time profile ``kappa(t)`` with onset ``T0``."""

    T0: float

    def __call__(self, t: float) -> float:
        """Return ``kappa(t - T0)``.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        float
            The profile value in ``[0, 1]``.
        """
        ...


@runtime_checkable
class Fault(Protocol):
    """Protocol of an actuator fault: ``apply(t, x, u) -> u_applied``."""

    @property
    def onset(self) -> Param | None:
        """Float, numpy.ndarray or None: the time the fault starts acting (per run)."""
        ...

    def apply(self, t: float, x: Sequence[float], u: float) -> float:
        """Return the input the plant receives.

        Parameters
        ----------
        t : float
            Time [s] (an RK4 stage time).
        x : sequence of float
            Plant state at that stage.
        u : float
            Commanded (held) input.

        Returns
        -------
        float
            The applied input.
        """
        ...


class Incipient:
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

    def __init__(self, T0: Param, nu: Param) -> None:
        self.T0 = _param(T0, "T0")
        self.nu = _param(nu, "nu")
        _check(self.nu, "nu", lambda v: v > 0.0, "must be > 0")

    def __call__(self, t: float) -> float:
        """Evaluate the profile.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        float
            ``kappa(t - T0)`` in ``[0, 1)``.
        """
        T0, nu = self.T0, self.nu
        if isinstance(T0, np.ndarray) or isinstance(nu, np.ndarray):
            raise _per_run_error(self)
        if t < T0:
            return 0.0
        return 1.0 - math.exp(-nu * (t - T0))

    def many(self, t: float) -> Param:
        """Evaluate the profile for every run (per-run ``T0``/``nu`` allowed).

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        float or numpy.ndarray
            ``kappa``; an ``(M,)`` array when a parameter is per-run.
        """
        if _scalar(self.T0, self.nu):
            return self(t)
        from fxtc._fxtc import _libm_exp  # math.exp's bits (NumPy's exp may differ)

        arg = np.broadcast_to(-self.nu * (t - self.T0), np.shape(self.T0 + self.nu))
        kappa = 1.0 - _libm_exp(np.ascontiguousarray(arg, dtype=np.float64))
        out: FloatArray = np.where(t < self.T0, 0.0, kappa)
        return out

    def select(self, i: int) -> Incipient:
        """Return the profile of run ``i``.

        Parameters
        ----------
        i : int
            Run index.

        Returns
        -------
        Incipient
            Scalar parameters.
        """
        return Incipient(_at(self.T0, i), _at(self.nu, i))

    def __repr__(self) -> str:
        return f"Incipient(T0={self.T0!r}, nu={self.nu!r})"


class Abrupt:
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

    def __init__(self, T0: Param) -> None:
        self.T0 = _param(T0, "T0")

    def __call__(self, t: float) -> float:
        """Evaluate the profile.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        float
            ``0.0`` before ``T0``, ``1.0`` from ``T0`` on.
        """
        T0 = self.T0
        if isinstance(T0, np.ndarray):
            raise _per_run_error(self)
        return 0.0 if t < T0 else 1.0

    def many(self, t: float) -> Param:
        """Evaluate the profile for every run (per-run ``T0`` allowed).

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        float or numpy.ndarray
            ``kappa``; an ``(M,)`` array when ``T0`` is per-run.
        """
        if isinstance(self.T0, np.ndarray):
            return np.where(t < self.T0, 0.0, 1.0)
        return self(t)

    def select(self, i: int) -> Abrupt:
        """Return the profile of run ``i``.

        Parameters
        ----------
        i : int
            Run index.

        Returns
        -------
        Abrupt
            Scalar ``T0``.
        """
        return Abrupt(_at(self.T0, i))

    def __repr__(self) -> str:
        return f"Abrupt(T0={self.T0!r})"


class PaperChi:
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
        g, w, o = self.gain, self.weight, self.offset
        if isinstance(g, np.ndarray) or isinstance(w, np.ndarray) or isinstance(o, np.ndarray):
            raise _per_run_error(self)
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

    def select(self, i: int) -> PaperChi:
        """Return the fault function of run ``i``.

        Parameters
        ----------
        i : int
            Run index.

        Returns
        -------
        PaperChi
            Scalar parameters.
        """
        return PaperChi(_at(self.gain, i), _at(self.weight, i), _at(self.offset, i))

    def __repr__(self) -> str:
        return f"PaperChi(gain={self.gain!r}, weight={self.weight!r}, offset={self.offset!r})"


class _ProfiledFault:
    """Common part of the faults driven by a time profile ``kappa(t)``."""

    __slots__ = ("profile",)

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

    def __init__(
        self,
        profile: Callable[[float], float],
        chi: Callable[[Sequence[float], float], float] | None = None,
    ) -> None:
        super().__init__(profile)
        self.chi = PaperChi() if chi is None else chi
        if not callable(self.chi):
            raise TypeError(f"chi must be callable, got {type(self.chi).__name__}")

    def apply(self, t: float, x: Sequence[float], u: float) -> float:
        """Return ``u + kappa(t) chi(x, u)``.

        Parameters
        ----------
        t : float
            Time [s].
        x : sequence of float
            Plant state.
        u : float
            Commanded input.

        Returns
        -------
        float
            The applied input.
        """
        kappa = self.profile(t)
        if kappa == 0.0:
            return u
        return u + kappa * self.chi(x, u)

    def apply_many(self, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
        """Return ``U + kappa(t) chi(X, U)`` for every run (as :meth:`apply` row by row).

        Parameters
        ----------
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
        """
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

    def select(self, i: int) -> AdditiveFault:
        """Return the fault of run ``i``.

        Parameters
        ----------
        i : int
            Run index.

        Returns
        -------
        AdditiveFault
            Scalar parameters.
        """
        return AdditiveFault(select(self.profile, i), select(self.chi, i))

    def __repr__(self) -> str:
        return f"AdditiveFault({self.profile!r}, {self.chi!r})"


class LossOfEffectiveness(_ProfiledFault):
    """Partial loss of actuator effectiveness: ``u_applied = (1 - rho kappa(t)) u``.

    Parameters
    ----------
    profile : callable
        Time profile ``kappa(t)``.
    rho : float
        Fraction of effectiveness lost once the fault is fully developed, in ``[0, 1]``.

    Raises
    ------
    fxtc.errors.ConfigError
        If ``rho`` is not in ``[0, 1]``.
    """

    __slots__ = ("rho",)

    def __init__(self, profile: Callable[[float], float], rho: Param) -> None:
        super().__init__(profile)
        self.rho = _param(rho, "rho")
        _check(self.rho, "rho", lambda v: 0.0 <= v <= 1.0, "must lie in [0, 1]")

    def apply(self, t: float, x: Sequence[float], u: float) -> float:
        """Return ``(1 - rho kappa(t)) u``.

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
            The applied input.
        """
        rho = self.rho
        if isinstance(rho, np.ndarray):
            raise _per_run_error(self)
        return (1.0 - rho * self.profile(t)) * u

    def apply_many(self, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
        """Return ``(1 - rho kappa(t)) U`` for every run.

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
        out: FloatArray = (1.0 - self.rho * profile_many(self.profile, t)) * U
        return out

    def select(self, i: int) -> LossOfEffectiveness:
        """Return the fault of run ``i``.

        Parameters
        ----------
        i : int
            Run index.

        Returns
        -------
        LossOfEffectiveness
            Scalar parameters.
        """
        return LossOfEffectiveness(select(self.profile, i), _at(self.rho, i))

    def __repr__(self) -> str:
        return f"LossOfEffectiveness({self.profile!r}, rho={self.rho!r})"


class Bias(_ProfiledFault):
    """Actuator bias: ``u_applied = u + kappa(t) b``.

    Parameters
    ----------
    profile : callable
        Time profile ``kappa(t)``.
    b : float
        Bias once the fault is fully developed (input units).
    """

    __slots__ = ("b",)

    def __init__(self, profile: Callable[[float], float], b: Param) -> None:
        super().__init__(profile)
        self.b = _param(b, "b")

    def apply(self, t: float, x: Sequence[float], u: float) -> float:
        """Return ``u + kappa(t) b``.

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
            The applied input.
        """
        b = self.b
        if isinstance(b, np.ndarray):
            raise _per_run_error(self)
        return u + self.profile(t) * b

    def apply_many(self, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
        """Return ``U + kappa(t) b`` for every run.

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
        out: FloatArray = U + profile_many(self.profile, t) * self.b
        return out

    def select(self, i: int) -> Bias:
        """Return the fault of run ``i``.

        Parameters
        ----------
        i : int
            Run index.

        Returns
        -------
        Bias
            Scalar parameters.
        """
        return Bias(select(self.profile, i), _at(self.b, i))

    def __repr__(self) -> str:
        return f"Bias({self.profile!r}, b={self.b!r})"


class Stuck:
    """Stuck actuator: the applied input is ``value`` from ``T0`` on, ``u`` before.

    Parameters
    ----------
    T0 : float
        Time the actuator gets stuck [s].
    value : float
        The stuck input (input units).
    """

    __slots__ = ("T0", "value")

    def __init__(self, T0: Param, value: Param) -> None:
        self.T0 = _param(T0, "T0")
        self.value = _param(value, "value")

    @property
    def onset(self) -> Param | None:
        """Float or numpy.ndarray: ``T0``."""
        return self.T0

    def apply(self, t: float, x: Sequence[float], u: float) -> float:
        """Return ``u`` before ``T0`` and ``value`` from ``T0`` on.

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
            The applied input.
        """
        T0, value = self.T0, self.value
        if isinstance(T0, np.ndarray) or isinstance(value, np.ndarray):
            raise _per_run_error(self)
        return u if t < T0 else value

    def apply_many(self, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
        """Return ``U`` before ``T0`` and ``value`` from ``T0`` on, for every run.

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
        out: FloatArray = np.where(t < self.T0, U, self.value)
        return out

    def select(self, i: int) -> Stuck:
        """Return the fault of run ``i``.

        Parameters
        ----------
        i : int
            Run index.

        Returns
        -------
        Stuck
            Scalar parameters.
        """
        return Stuck(_at(self.T0, i), _at(self.value, i))

    def __repr__(self) -> str:
        return f"Stuck(T0={self.T0!r}, value={self.value!r})"


class CompositeFault:
    """Several faults applied in sequence: ``u -> f_1 -> f_2 -> ... -> u_applied``.

    Parameters
    ----------
    *faults : Fault
        Objects with ``apply(t, x, u)``; the first one sees the command ``u``, each next one
        the output of the previous.
    """

    __slots__ = ("faults",)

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

    def apply(self, t: float, x: Sequence[float], u: float) -> float:
        """Apply every component fault in order.

        Parameters
        ----------
        t : float
            Time [s].
        x : sequence of float
            Plant state.
        u : float
            Commanded input.

        Returns
        -------
        float
            The applied input.
        """
        for f in self.faults:
            u = f.apply(t, x, u)
        return u

    def apply_many(self, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
        """Apply every component fault in order, for every run.

        Parameters
        ----------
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
        """
        for f in self.faults:
            U = apply_many(f, t, X, U)
        return U

    def select(self, i: int) -> CompositeFault:
        """Return the fault of run ``i``.

        Parameters
        ----------
        i : int
            Run index.

        Returns
        -------
        CompositeFault
            Components with scalar parameters.
        """
        return CompositeFault(*(select(f, i) for f in self.faults))

    def __repr__(self) -> str:
        return f"CompositeFault({', '.join(repr(f) for f in self.faults)})"


class FaultyPlant:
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

    def rhs(self, t: float, x: Sequence[float], u: float) -> Sequence[float]:
        """Right-hand side with the faulty input.

        Parameters
        ----------
        t : float
            Time [s].
        x : sequence of float
            Plant state.
        u : float
            Commanded input.

        Returns
        -------
        sequence of float
            ``dx/dt``.
        """
        return self._rhs(t, x, self._apply(t, x, u))

    __call__ = rhs

    def rhs_many(self, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
        """Right-hand side of every run with the faulty inputs.

        The wrapped plant must have ``rhs_many``.

        Parameters
        ----------
        t : float
            Time [s].
        X : numpy.ndarray
            ``(M, n)`` plant states.
        U : numpy.ndarray
            ``(M,)`` commanded inputs.

        Returns
        -------
        numpy.ndarray
            ``(M, n)`` derivatives.
        """
        return np.asarray(
            self.plant.rhs_many(t, X, apply_many(self.fault, t, X, U)), dtype=np.float64
        )

    def select(self, i: int) -> FaultyPlant:
        """Return the plant of run ``i`` (the fault with scalar parameters).

        Parameters
        ----------
        i : int
            Run index.

        Returns
        -------
        FaultyPlant
            Same plant, scalar fault.
        """
        return FaultyPlant(select(self.plant, i), select(self.fault, i))

    def __repr__(self) -> str:
        return f"FaultyPlant({self.plant!r}, {self.fault!r})"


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
