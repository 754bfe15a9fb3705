"""Reference signals ``t -> (xd, xd_dot, xd_ddot)`` for :func:`fxtc.simulate` and scenario files.

Every reference is a callable object: ``ref(t)`` returns the reference ``xd(t)`` and its first
two derivatives as a tuple of three floats. The classes validate their parameters when they are
built: a parameter of the wrong type raises :class:`TypeError`, a value out of range (not
finite, a non-positive duration, lists of different lengths) raises
:class:`fxtc.errors.ConfigError` whose ``field`` names the parameter.

=====================  ===================================================================
class                  signal
=====================  ===================================================================
:class:`Constant`      ``xd = value``
:class:`Sine`          ``xd = offset + amplitude sin(omega t + phase)``
:class:`SumOfSines`    ``xd = offset + sum_j amplitudes[j] sin(omegas[j] t + phases[j])``
:class:`Polynomial`    ``xd = sum_j coefficients[j] t^j``
:class:`SmoothStep`    quintic transition from ``initial`` to ``final`` over
                       ``[start, start + duration]``, constant outside (``C^2``)
:class:`PythonReference`  any callable ``t -> (xd, xd_dot, xd_ddot)``, e.g. from
                       ``"package.module:attribute"``
=====================  ===================================================================

:func:`from_spec` builds one of them from a mapping (a ``[reference]`` table of a scenario
file). :class:`Sine` is also
``fxtc.Sine`` and ``fxtc.simulation.Sine``, and the compiled loop of :func:`fxtc.simulate_many`
recognises it.
"""

from __future__ import annotations

import importlib
import inspect
import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from fxtc import _checks
from fxtc._arguments import Arguments
from fxtc._docs import documented_as
from fxtc.errors import ConfigError

__all__ = [
    "REFERENCE_TYPES",
    "Constant",
    "Polynomial",
    "PythonReference",
    "Reference",
    "Sine",
    "SmoothStep",
    "SumOfSines",
    "from_spec",
]

#: The signature of a reference: ``t -> (xd, xd_dot, xd_ddot)``.
Reference = Callable[[float], tuple[float, float, float]]


def _reals(values: object, name: str) -> tuple[float, ...]:
    """Return a non-empty sequence of finite real numbers."""
    out = _checks.vector(values, name)
    if not out:
        raise _checks.fail(name, [], "must hold at least one number")
    return tuple(out)


class _FiniteReals(Arguments):
    """:class:`Arguments` of a dataclass whose fields are finite real numbers.

    A subclass is a ``@dataclass(slots=True, eq=False, repr=False)``: its fields are its
    constructor's arguments, named in order in ``_keywords``, and each one is checked with
    :func:`fxtc._checks.finite` (``TypeError``, or ``ConfigError`` naming the field) and kept
    as a float when the object is built.
    """

    __slots__ = ()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        own = inspect.get_annotations(cls)
        if own:  # a subclass without fields of its own keeps its parent's
            cls._keywords = tuple(own)

    def __post_init__(self) -> None:
        for name in self._keywords:
            setattr(self, name, _checks.finite(getattr(self, name), name))


@dataclass(slots=True, eq=False, repr=False)
class Constant(_FiniteReals):
    """Constant reference ``xd = value`` (set-point regulation).

    Parameters
    ----------
    value : float
        The set point.

    Raises
    ------
    TypeError
        If ``value`` is not a real number.
    fxtc.errors.ConfigError
        If ``value`` is not finite (``field = "value"``).
    """

    value: float

    @documented_as("reference")
    def __call__(self, t: float) -> tuple[float, float, float]:
        """Evaluate the reference."""
        return (self.value, 0.0, 0.0)


@dataclass(slots=True, eq=False, repr=False)
class Sine(_FiniteReals):
    """Sinusoidal reference ``xd = offset + amplitude sin(omega t + phase)``.

    Parameters
    ----------
    amplitude : float
        Amplitude.
    omega : float
        Angular frequency [rad/s].
    phase : float, optional
        Phase [rad] (default 0).
    offset : float, optional
        Constant offset (default 0).

    Raises
    ------
    TypeError
        If a parameter is not a real number.
    fxtc.errors.ConfigError
        If a parameter is not finite (``field`` names it).
    """

    amplitude: float
    omega: float
    phase: float = 0.0
    offset: float = 0.0

    @documented_as("reference")
    def __call__(self, t: float) -> tuple[float, float, float]:
        """Evaluate the reference and its first two derivatives."""
        a, w = self.amplitude, self.omega
        arg = w * t + self.phase
        sn = math.sin(arg)
        return (self.offset + a * sn, a * w * math.cos(arg), -a * w * w * sn)


class SumOfSines(Arguments):
    """Multi-sine reference ``xd = offset + sum_j amplitudes[j] sin(omegas[j] t + phases[j])``.

    Parameters
    ----------
    amplitudes : sequence of float
        Amplitudes, at least one.
    omegas : sequence of float
        Angular frequencies [rad/s], as many as ``amplitudes``.
    phases : sequence of float, optional
        Phases [rad], as many as ``amplitudes`` (default all 0).
    offset : float, optional
        Constant offset (default 0).

    Raises
    ------
    TypeError
        If a parameter is not a number or a sequence of numbers.
    fxtc.errors.ConfigError
        If a value is not finite, a list is empty, or the lists differ in length
        (``field`` names the parameter, ``index`` the entry).
    """

    __slots__ = ("amplitudes", "offset", "omegas", "phases")
    _keywords = ("amplitudes", "omegas", "phases", "offset")

    def __init__(
        self,
        amplitudes: Sequence[float],
        omegas: Sequence[float],
        phases: Sequence[float] | None = None,
        offset: float = 0.0,
    ) -> None:
        self.amplitudes = _reals(amplitudes, "amplitudes")
        self.omegas = _reals(omegas, "omegas")
        m = len(self.amplitudes)
        self.phases = (0.0,) * m if phases is None else _reals(phases, "phases")
        for name, vals in (("omegas", self.omegas), ("phases", self.phases)):
            if len(vals) != m:
                raise ConfigError(
                    f"{name} has {len(vals)} entries, amplitudes has {m}: must be equal",
                    field=name,
                    value=list(vals),
                )
        self.offset = _checks.finite(offset, "offset")

    @documented_as("reference")
    def __call__(self, t: float) -> tuple[float, float, float]:
        """Evaluate the reference and its first two derivatives."""
        x, xdot, xddot = self.offset, 0.0, 0.0
        for a, w, p in zip(self.amplitudes, self.omegas, self.phases, strict=True):
            arg = w * t + p
            sn = math.sin(arg)
            x += a * sn
            xdot += a * w * math.cos(arg)
            xddot -= a * w * w * sn
        return (x, xdot, xddot)


class Polynomial(Arguments):
    """Polynomial reference ``xd = c_0 + c_1 t + ... + c_m t^m``.

    Parameters
    ----------
    coefficients : sequence of float
        ``c_0, c_1, ..., c_m`` in increasing powers of ``t`` (at least one).

    Raises
    ------
    TypeError
        If ``coefficients`` is not a sequence of numbers.
    fxtc.errors.ConfigError
        If it is empty or holds a non-finite entry (``field = "coefficients"``).

    Notes
    -----
    A polynomial of degree >= 1 grows without bound: a bounded tracking error needs the
    constraint ``kb_1`` to hold over the horizon of the run only.
    """

    __slots__ = ("coefficients",)
    _keywords = ("coefficients",)

    def __init__(self, coefficients: Sequence[float]) -> None:
        self.coefficients = _reals(coefficients, "coefficients")

    @documented_as("reference")
    def __call__(self, t: float) -> tuple[float, float, float]:
        """Evaluate the polynomial and its first two derivatives (Horner's scheme)."""
        p, dp, ddp = 0.0, 0.0, 0.0
        for c in reversed(self.coefficients):
            ddp = ddp * t + 2.0 * dp
            dp = dp * t + p
            p = p * t + c
        return (p, dp, ddp)


@dataclass(slots=True, eq=False, repr=False)
class SmoothStep(_FiniteReals):
    """Step from ``initial`` to ``final`` with a quintic blend, twice continuously differentiable.

    ``xd = initial + (final - initial) (10 s^3 - 15 s^4 + 6 s^5)`` with
    ``s = (t - start) / duration`` clipped to ``[0, 1]``: velocity and acceleration are zero
    at both ends of the transition.

    Parameters
    ----------
    initial : float
        Value before ``start``.
    final : float
        Value after ``start + duration``.
    start : float, optional
        Beginning of the transition [s] (default 0).
    duration : float, optional
        Length of the transition [s], ``> 0`` (default 1).

    Raises
    ------
    TypeError
        If a parameter is not a real number.
    fxtc.errors.ConfigError
        If a parameter is not finite or ``duration <= 0`` (``field`` names it).
    """

    initial: float
    final: float
    start: float = 0.0
    duration: float = 1.0

    def __post_init__(self) -> None:
        duration = self.duration
        _FiniteReals.__post_init__(self)  # not super(): a slotted dataclass is a new class
        if self.duration <= 0.0:
            raise ConfigError(
                f"duration = {self.duration!r}: must be > 0", field="duration", value=duration
            )

    @documented_as("reference")
    def __call__(self, t: float) -> tuple[float, float, float]:
        """Evaluate the reference and its first two derivatives."""
        s = (t - self.start) / self.duration
        if s <= 0.0:
            return (self.initial, 0.0, 0.0)
        if s >= 1.0:
            return (self.final, 0.0, 0.0)
        h = self.final - self.initial
        s2 = s * s
        blend = s2 * s * (10.0 + s * (-15.0 + 6.0 * s))
        dblend = 30.0 * s2 * (1.0 - s) * (1.0 - s)
        ddblend = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s)
        d = self.duration
        return (self.initial + h * blend, h * dblend / d, h * ddblend / (d * d))


def default_reference(reference: Reference | None) -> Reference:
    """Return `reference`, or Example A's ``Sine(0.5, 1.0)`` if it is ``None``.

    Parameters
    ----------
    reference : callable or None
        A reference, or ``None``.

    Returns
    -------
    callable
        ``reference`` itself, or a new ``Sine(0.5, 1.0)``.
    """
    return Sine(0.5, 1.0) if reference is None else reference


def _split_path(path: object) -> tuple[str, str]:
    """Check the form ``"module:attribute"`` without importing anything."""
    if not isinstance(path, str):
        raise TypeError(f"function = {_checks.show(path)}: expected a string 'module:attribute'")
    module_name, sep, attr = path.partition(":")
    if not sep or not module_name or not attr:
        raise ConfigError(
            f'function = {_checks.show(path)}: expected "module:attribute"',
            field="function",
            value=path,
        )
    return module_name, attr


def _resolve(path: str) -> Any:
    module_name, attr = _split_path(path)
    try:
        obj: Any = importlib.import_module(module_name)
    except ImportError as err:
        raise ConfigError(
            f"function = {path!r}: cannot import module {module_name!r} ({err})",
            field="function",
            value=path,
        ) from err
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ConfigError(
                f"function = {path!r}: module {module_name!r} has no attribute {attr!r}",
                field="function",
                value=path,
            ) from None
    return obj


class PythonReference:
    """A user's callable ``t -> (xd, xd_dot, xd_ddot)``, given directly or as ``"module:attr"``.

    Each call checks that the function returned three finite real numbers.

    Parameters
    ----------
    function : callable or str
        The function, or the dotted path ``"package.module:attribute"`` of one (the attribute
        may itself be dotted, ``"module:Class.method"``). The module must be importable.

    Raises
    ------
    TypeError
        If ``function`` is neither callable nor a string, or the path names something that is
        not callable.
    fxtc.errors.ConfigError
        If the path is malformed, its module cannot be imported or lacks the attribute
        (``field = "function"``).
    """

    __slots__ = ("function", "name")

    def __init__(self, function: Callable[[float], Sequence[float]] | str) -> None:
        if isinstance(function, str):
            name = function
            obj = _resolve(function)
        else:
            obj = function
            name = getattr(function, "__qualname__", repr(function))
        if not callable(obj):
            raise TypeError(f"function = {name!r}: must be callable t -> (xd, xd_dot, xd_ddot)")
        self.function: Callable[[float], Sequence[float]] = obj
        self.name = name

    @documented_as("checked_reference")
    def __call__(self, t: float) -> tuple[float, float, float]:
        """Evaluate the user's function."""
        out = self.function(t)
        try:
            xd, xd_dot, xd_ddot = out
        except (TypeError, ValueError):
            raise TypeError(
                f"reference {self.name!r} returned {out!r} at t = {t!r}: "
                "expected three numbers (xd, xd_dot, xd_ddot)"
            ) from None
        vals: list[float] = []
        for label, v in (("xd", xd), ("xd_dot", xd_dot), ("xd_ddot", xd_ddot)):
            if isinstance(v, bool) or not isinstance(v, numbers.Real):
                raise TypeError(f"reference {self.name!r}: {label} = {v!r} at t = {t!r}: not real")
            f = float(v)
            if not math.isfinite(f):
                raise ValueError(f"reference {self.name!r}: {label} = {f!r} at t = {t!r}")
            vals.append(f)
        return (vals[0], vals[1], vals[2])

    def __repr__(self) -> str:
        return f"PythonReference({self.name!r})"


#: ``type`` values of :func:`from_spec`, each with its (required, optional) keys.
REFERENCE_TYPES: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "constant": (("value",), ()),
    "sine": (("amplitude", "omega"), ("phase", "offset")),
    "sum_of_sines": (("amplitudes", "omegas"), ("phases", "offset")),
    "polynomial": (("coefficients",), ()),
    "smooth_step": (("initial", "final"), ("start", "duration")),
    "python": (("function",), ()),
}

_CLASSES: dict[str, Callable[..., Reference]] = {
    "constant": Constant,
    "sine": Sine,
    "sum_of_sines": SumOfSines,
    "polynomial": Polynomial,
    "smooth_step": SmoothStep,
    "python": PythonReference,
}


def from_spec(
    spec: Mapping[str, Any], *, section: str = "reference", allow_code: bool = False
) -> Reference:
    """Build a reference from a mapping, e.g. the ``[reference]`` table of a scenario file.

    The key ``type`` selects the signal; the other keys are the parameters of its class:

    ================  ==============================  =======================
    ``type``          required keys                   optional keys (default)
    ================  ==============================  =======================
    ``constant``      ``value``
    ``sine``          ``amplitude``, ``omega``        ``phase`` (0), ``offset`` (0)
    ``sum_of_sines``  ``amplitudes``, ``omegas``      ``phases`` (0...), ``offset`` (0)
    ``polynomial``    ``coefficients`` (``c_0`` first)
    ``smooth_step``   ``initial``, ``final``          ``start`` (0), ``duration`` (1)
    ``python``        ``function`` (``"module:attr"``)
    ================  ==============================  =======================

    In TOML::

        [reference]
        type = "sum_of_sines"
        amplitudes = [0.3, 0.1]
        omegas = [1.0, 3.0]

    Parameters
    ----------
    spec : Mapping
        The table. ``type`` defaults to ``"sine"`` when absent.
    section : str, optional
        Prefix of the field names in error messages (default ``"reference"``).
    allow_code : bool, optional
        Whether ``type = "python"`` may import its module and call its attribute (default
        ``False``: a table from a file runs no code unless its reader consents; the command
        line's ``--allow-code``). Without it such a table raises a ``ConfigError`` before
        anything is imported.

    Returns
    -------
    callable
        ``t -> (xd, xd_dot, xd_ddot)``: a :class:`Constant`, :class:`Sine`, :class:`SumOfSines`,
        :class:`Polynomial`, :class:`SmoothStep` or :class:`PythonReference`.

    Raises
    ------
    TypeError
        If ``spec`` is not a mapping, or a parameter has the wrong type.
    fxtc.errors.ConfigError
        If ``type`` is unknown, a key is unknown or missing, or a value is out of range; the
        ``field`` is ``"<section>.<key>"`` (e.g. ``"reference.omega"``); ``type = "python"``
        without ``allow_code`` (``field = "<section>.function"``).
    """
    if not isinstance(spec, Mapping):
        raise TypeError(f"{section} must be a mapping, not {type(spec).__name__}")
    kind = spec.get("type", "sine")
    if not isinstance(kind, str) or kind not in REFERENCE_TYPES:
        raise ConfigError(
            f"{section}.type = {kind!r}: unknown (expected one of {', '.join(REFERENCE_TYPES)})",
            field=f"{section}.type",
            value=kind,
        )
    required, optional = REFERENCE_TYPES[kind]
    params = {k: v for k, v in spec.items() if k != "type"}
    for key in params:
        if key not in required and key not in optional:
            raise ConfigError(
                f"{section}.{key}: unknown key for type {kind!r} "
                f"(expected {', '.join(required + optional)})",
                field=f"{section}.{key}",
            )
    for key in required:
        if key not in params:
            raise ConfigError(
                f"{section}.{key}: missing (required for type {kind!r})", field=f"{section}.{key}"
            )
    if kind == "python" and not allow_code:
        path = params["function"]
        try:
            _split_path(path)
        except ConfigError as err:
            raise ConfigError(f"{section}.{err}", field=f"{section}.function", value=path) from None
        except TypeError as err:
            raise TypeError(f"{section}.{err}") from None
        raise ConfigError(
            f"{section}.function = {_checks.show(path)}: a file names code to import; "
            "refused without consent (allow_code=True, --allow-code)",
            field=f"{section}.function",
            value=path,
        )
    try:
        return _CLASSES[kind](**params)
    except ConfigError as err:
        name = f"{section}.{err.field}" if err.field else section
        raise ConfigError(
            f"{section}.{err}", field=name, index=err.index, value=err.value
        ) from None
    except TypeError as err:
        raise TypeError(f"{section}.{err}") from None
