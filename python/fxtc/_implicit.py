"""The implicit point of one stage of the law (``docs/law.md`` §8.1), in plain Python.

The NumPy oracle's transcription of the core's safeguarded Newton solve: the root ``y`` of
``y + h g(y) = c`` with ``|y| < kb``, where

``g(y) = c1 sgn(y)|y|^alpha D^((1-alpha)/2) + c2 sgn(y)|y|^(2 beta-1) D^(1-beta) + k y/D``

and ``D = kb^2 - y^2``. The iteration, its bracket and its stopping rules are the core's.
"""

from __future__ import annotations

import math
import sys

from fxtc.errors import NumericalError

__all__ = ["MAX_ITERATIONS", "implicit_root", "power_terms"]

#: Most iterations of :func:`implicit_root`.
MAX_ITERATIONS = 128

_EPS = sys.float_info.epsilon


def power_terms(t: float, kb: float, alpha: float, e: float) -> tuple[float, float, float]:
    """Return ``(|t|^alpha D^((1-alpha)/2), |t|^e D^((1-e)/2), D)`` for ``|t| < kb``.

    Parameters
    ----------
    t : float
        The point, ``|t| < kb``.
    kb : float
        The barrier, ``> 0``.
    alpha : float
        The fractional exponent.
    e : float
        ``2 beta - 1``.

    Returns
    -------
    tuple of float
        The two (unsigned) powers and ``D = kb^2 - t^2``.
    """
    at = abs(t)
    d = (kb - at) * (kb + at)
    return at**alpha * d ** ((1.0 - alpha) / 2.0), at**e * d ** ((1.0 - e) / 2.0), d


def implicit_root(
    c: float, h: float, gains: tuple[float, float, float, float], alpha: float, e: float
) -> float:
    """Return the root ``y`` of ``y + h g(y) = c`` in ``(-kb, kb)``, with the sign of ``c``.

    Parameters
    ----------
    c : float
        The right-hand side ``z_i + h rho_i``.
    h : float
        The sampling period, ``> 0``.
    gains : tuple of float
        ``(kb, c1, c2, k)``: the barrier, the gains of the two powers and the gain of ``xi``.
    alpha : float
        The fractional exponent.
    e : float
        ``2 beta - 1``.

    Returns
    -------
    float
        The root.

    Raises
    ------
    fxtc.errors.NumericalError
        If the iteration does not converge within :data:`MAX_ITERATIONS` (or ``c`` is not
        finite).
    """
    kb, c1, c2, k = gains
    a = abs(c)
    if a == 0.0:
        return c
    if not math.isfinite(a):
        raise NumericalError(f"implicit solve: c = {c!r} is not finite")
    tol = 2.0 * _EPS
    floor = _EPS * _EPS * kb
    lo, hi = 0.0, min(a, kb)
    t = a if a < kb else 0.5 * hi
    for _ in range(MAX_ITERATIONS):
        pa, pb, d = power_terms(t, kb, alpha, e)
        g = c1 * pa + c2 * pb + k * t / d
        dg = (
            c1 * pa * (alpha / t - (1.0 - alpha) * t / d)
            + c2 * pb * (e / t + (e - 1.0) * t / d)
            + k * (kb * kb + t * t) / (d * d)
        )
        f = t + h * g - a
        if f == 0.0:
            return math.copysign(t, c)
        if f < 0.0:
            lo = t
        else:
            hi = t
        slope = 1.0 + h * dg
        step = f / slope
        newton = t - step
        if math.isfinite(slope) and math.isfinite(step) and lo < newton < hi:
            if abs(step) <= tol * t:
                return math.copysign(newton, c)
            nxt = newton
        else:
            nxt = 0.5 * (lo + hi)
        if hi - lo <= tol * hi or hi <= floor:
            return math.copysign(nxt, c)
        t = nxt
    raise NumericalError(
        f"numerical failure: the implicit solve did not converge in {MAX_ITERATIONS} iterations"
    )
