"""Argument checkers shared by the Python modules of fxtc.

One set of rules and one message format, the same as the compiled core's:

* a value of the wrong type raises :class:`TypeError`, ``"name[index]: expected a real
  number, got str"``;
* a value of the right type that is out of range raises the error class passed as
  ``error`` (:class:`fxtc.errors.ConfigError` by default, or
  :class:`fxtc.errors.InputError`), ``"name[index] = value: reason"``.

Numbers are printed as Python's ``repr`` (the shortest form that round-trips: ``1e-320``,
``1e+308``); huge integers and long objects are abbreviated (:func:`show`), so a message
stays under 200 characters. Exceptions raised by a value's own ``__float__`` or
``__index__`` propagate unchanged.

The type rules are the compiled core's: a real number is a ``float``, an ``int`` or a NumPy
integer or floating scalar; ``bool``, ``complex``, ``str``, ``bytes``, ``Decimal``,
``Fraction``, 0-d arrays and NumPy ``bool_`` are refused with a :class:`TypeError`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import numpy as np

from fxtc._docs import shared_parameters
from fxtc.errors import ConfigError, FxtcError, InputError

__all__ = [
    "boolean",
    "choice",
    "fail",
    "finite",
    "integer",
    "items",
    "location",
    "positive",
    "real",
    "show",
    "text",
    "thread_count",
    "vector",
]

#: Most worker threads per core that any ``threads`` argument starts (a larger count is capped).
THREADS_PER_CORE = 4
#: The largest thread count accepted at all (an int32); a larger one is a mistake, refused.
MAX_THREADS = 2**31 - 1

#: Longest ``repr`` of a value quoted in a message.
_MAX_SHOWN = 60

ErrorClass = type[ConfigError] | type[InputError]


def show(value: object) -> str:
    """Return a short printable form of ``value`` for a message.

    Parameters
    ----------
    value : object
        Anything.

    Returns
    -------
    str
        ``repr(value)`` for numbers (``1e-320``, ``-1``), the size of an integer of more
        than 100 bits (``<int of 1329 bits>``, as the core writes it), and a ``repr`` cut to
        60 characters otherwise.
    """
    if isinstance(value, bool):
        return repr(value)
    if isinstance(value, int | np.integer):
        big = int(value)
        if big.bit_length() > 100:
            return f"<int of {big.bit_length()} bits>"
        return repr(big)
    if isinstance(value, float | np.floating):
        return repr(float(value))
    try:
        text_ = repr(value)
    except Exception:
        text_ = f"<{type(value).__name__}>"
    if len(text_) > _MAX_SHOWN:
        text_ = text_[: _MAX_SHOWN - 3] + "..."
    return text_


@shared_parameters
def location(name: str, index: int | None = None) -> str:
    """Return ``"name"`` or ``"name[index]"``.

    Parameters
    ----------
    {name/check, index/check}

    Returns
    -------
    str
        The location as it appears in messages.
    """
    return name if index is None else f"{name}[{index}]"


@shared_parameters
def fail(
    name: str,
    value: object,
    reason: str,
    *,
    index: int | None = None,
    error: ErrorClass = ConfigError,
) -> FxtcError:
    """Build the value error ``"name[index] = value: reason"``.

    Parameters
    ----------
    {name/check}
    value : object
        The offending value (printed with :func:`show`).
    reason : str
        Why it is refused (``"must be > 0"``).
    {index/check, error/check}

    Returns
    -------
    fxtc.errors.FxtcError
        The exception, to be raised by the caller; ``ConfigError`` carries ``field``,
        ``index`` and ``value``, ``InputError`` carries ``argument``.
    """
    message = f"{location(name, index)} = {show(value)}: {reason}"
    if error is InputError:
        return InputError(message, argument=name)
    return ConfigError(message, field=name, index=index, value=value)


def _type_error(name: str, index: int | None, expected: str, value: object) -> TypeError:
    return TypeError(f"{location(name, index)}: expected {expected}, got {type(value).__name__}")


_SECTIONS = """
    Parameters
    ----------
    value : object
        {value}
    {{name/check, index/check}}{extra_params}
    {{error/check}}

    Returns
    -------
    {returns}
        The value.

    Raises
    ------
    TypeError
        {type_error}
    fxtc.errors.ConfigError or fxtc.errors.InputError
        {value_error}
"""

_F = TypeVar("_F", bound=Callable[..., Any])


def _documented(
    returns: str, value: str, type_error: str, value_error: str, extra: str = ""
) -> Callable[[_F], _F]:
    """Append the sections shared by the checkers to a one-line docstring."""

    def decorate(fn: _F) -> _F:
        fn.__doc__ = (
            (fn.__doc__ or "").rstrip()
            + "\n"
            + _SECTIONS.format(
                returns=returns,
                value=value,
                type_error=type_error,
                value_error=value_error,
                extra_params=extra,
            )
        )
        return shared_parameters(fn)

    return decorate


_REAL = "A real number: a ``float``, an ``int``, a NumPy integer or floating scalar."

#: The types of a real number (``bool`` excluded), as in the compiled core.
_REAL_TYPES = (float, int, np.integer, np.floating)


@_documented(
    "float",
    _REAL,
    "Not a real number (``bool``, text, complex), or an ``int`` too large for a float.",
    "Never: the parameter keeps the signature of the other checkers.",
)
def real(
    value: object, name: str, *, index: int | None = None, error: ErrorClass = ConfigError
) -> float:
    """Return ``value`` as a float: any real number, NaN and infinities included."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, _REAL_TYPES):
        raise _type_error(name, index, "a real number", value)
    try:
        return float(value)
    except OverflowError:
        bits = int(value).bit_length()
        raise TypeError(
            f"{location(name, index)}: expected a real number, got int"
            f" (too large for a float, {bits} bits)"
        ) from None


@_documented("float", _REAL, "Not a real number.", 'Not finite (``"must be finite"``).')
def finite(
    value: object, name: str, *, index: int | None = None, error: ErrorClass = ConfigError
) -> float:
    """Return ``value`` as a finite float (:func:`real`, then NaN and infinities refused)."""
    v = real(value, name, index=index, error=error)
    if not math.isfinite(v):
        raise fail(name, v, "must be finite", index=index, error=error)
    return v


@_documented("float", _REAL, "Not a real number.", 'Not finite, or ``<= 0`` (``"must be > 0"``).')
def positive(
    value: object, name: str, *, index: int | None = None, error: ErrorClass = ConfigError
) -> float:
    """Return ``value`` as a finite float ``> 0``."""
    v = finite(value, name, index=index, error=error)
    if not v > 0.0:
        raise fail(name, v, "must be > 0", index=index, error=error)
    return v


@_documented(
    "int",
    "An integer: an ``int`` or a NumPy integer (not ``bool``, not a float).",
    "Not an integer.",
    'Outside the bounds (``"must be >= 1"``, ``"must be <= 64"``).',
    extra="\n    minimum : int, optional\n        Inclusive lower bound."
    "\n    maximum : int, optional\n        Inclusive upper bound.",
)
def integer(
    value: object,
    name: str,
    *,
    index: int | None = None,
    minimum: int | None = None,
    maximum: int | None = None,
    error: ErrorClass = ConfigError,
) -> int:
    """Return ``value`` as an ``int`` within ``[minimum, maximum]``."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise _type_error(name, index, "an integer", value)
    v = int(value)
    if minimum is not None and v < minimum:
        raise fail(name, v, f"must be >= {minimum}", index=index, error=error)
    if maximum is not None and v > maximum:
        raise fail(name, v, f"must be <= {maximum}", index=index, error=error)
    return v


def thread_count(value: object, name: str, runs: int) -> int:
    """Return the worker-thread count for ``runs`` independent runs.

    ``None`` means one thread per core. A count is an integer from 1 to :data:`MAX_THREADS`;
    it is capped at :data:`THREADS_PER_CORE` times the number of cores (more would only
    start idle threads) and at ``runs``. Neither cap changes a result.

    Parameters
    ----------
    value : object
        ``None`` or the count asked for.
    name : str
        The argument's name, for the message.
    runs : int
        Number of runs (or blocks) to share out; at least one thread is returned.

    Returns
    -------
    int
        The number of threads to start.

    Raises
    ------
    TypeError
        ``value`` is not ``None`` or an integer.
    ConfigError
        ``value`` is below 1 or above :data:`MAX_THREADS`.
    """
    cores = os.cpu_count() or 1
    if value is None:
        count = cores
    else:
        count = integer(value, name, minimum=1, maximum=MAX_THREADS)
    return max(1, min(count, THREADS_PER_CORE * cores, runs))


@shared_parameters
def boolean(value: object, name: str) -> bool:
    """Return ``value`` if it is a ``bool`` (NumPy's included).

    Parameters
    ----------
    value : object
        ``True`` or ``False``.
    {name/check}

    Returns
    -------
    bool
        The value.

    Raises
    ------
    TypeError
        Anything else (``1``, ``"yes"``).
    """
    if not isinstance(value, bool | np.bool_):
        raise _type_error(name, None, "true or false", value)
    return bool(value)


@shared_parameters
def text(value: object, name: str) -> str:
    """Return ``value`` if it is a ``str``.

    Parameters
    ----------
    value : object
        A string.
    {name/check}

    Returns
    -------
    str
        The value.

    Raises
    ------
    TypeError
        Anything else.
    """
    if not isinstance(value, str):
        raise _type_error(name, None, "a string", value)
    return value


@shared_parameters
def choice(
    value: object, name: str, choices: Sequence[str], *, error: ErrorClass = ConfigError
) -> str:
    """Return ``value`` if it is one of ``choices``.

    Parameters
    ----------
    value : object
        The name given.
    {name/check}
    choices : sequence of str
        The accepted values.
    {error/check}

    Returns
    -------
    str
        One of ``choices``.

    Raises
    ------
    TypeError
        Not a ``str``.
    fxtc.errors.ConfigError or fxtc.errors.InputError
        Not one of ``choices`` (``"name = 'x': expected one of 'a', 'b'"``).
    """
    v = text(value, name)
    if v not in choices:
        expected = ", ".join(repr(c) for c in choices)
        raise fail(name, v, f"expected one of {expected}", error=error)
    return v


@shared_parameters
def items(
    value: object, name: str, *, length: int | None = None, error: ErrorClass = ConfigError
) -> list[Any]:
    """Return the entries of a list-like value, its length checked before it is read.

    Parameters
    ----------
    value : object
        A sequence (not a string or bytes) or an array with at least one dimension.
    {name/check}
    length : int, optional
        Required number of entries.
    {error/check}

    Returns
    -------
    list
        The entries (an array's rows or elements as Python objects).

    Raises
    ------
    TypeError
        Not list-like.
    fxtc.errors.ConfigError or fxtc.errors.InputError
        The wrong number of entries (``"name: expected 3 entries, got 2"``).
    """
    if isinstance(value, np.ndarray):
        if value.ndim == 0:
            raise _type_error(name, None, "a list", value)
        size = int(value.shape[0])
    elif isinstance(value, str | bytes | bytearray) or not isinstance(value, Sequence):
        raise _type_error(name, None, "a list", value)
    else:
        size = len(value)
    if length is not None and size != length:
        message = f"{name}: expected {length} entries, got {size}"
        if error is InputError:
            raise InputError(message, argument=name)
        raise ConfigError(message, field=name, value=size)
    return value.tolist() if isinstance(value, np.ndarray) else list(value)


@shared_parameters
def vector(
    value: object,
    name: str,
    length: int | None = None,
    *,
    check: Callable[..., float] = finite,
    error: ErrorClass = ConfigError,
) -> list[float]:
    """Return a list of floats, each checked by ``check`` (default :func:`finite`).

    Parameters
    ----------
    value : object
        A sequence or a 1-D array of real numbers.
    {name/check}
    length : int, optional
        Required number of entries (checked before any entry is read).
    check : callable, optional
        :func:`real`, :func:`finite` (default), :func:`positive`, or any function of the
        same signature.
    {error/check}

    Returns
    -------
    list of float
        The values.

    Raises
    ------
    TypeError
        Not list-like, or an entry that is not a real number (named ``name[i]``).
    fxtc.errors.ConfigError or fxtc.errors.InputError
        The wrong length, or an entry refused by ``check`` (named ``name[i]``).
    """
    entries = items(value, name, length=length, error=error)
    return [check(v, name, index=i, error=error) for i, v in enumerate(entries)]
