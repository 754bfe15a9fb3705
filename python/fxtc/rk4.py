"""One sampling period of classical RK4 with a held input, as :func:`fxtc.simulate` uses it."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["stepper"]


def stepper(rhs: Any, n: int, h: float, substeps: int) -> Callable[[float, Any, float], Any]:
    """Return ``advance(t, x, v)``: one sampling period of RK4 (``substeps`` steps of ``h``).

    Unrolled for n = 2 and 3.

    Every variant computes ``x + h/2 k1`` etc. and ``x + h/6 (k1 + 2 (k2 + k3) + k4)``
    with the same operations in the same order, so the results are identical bits.

    Parameters
    ----------
    rhs : callable
        ``rhs(t, x, u) -> dx/dt``.
    n : int
        State dimension.
    h : float
        RK4 step ``dt / substeps`` [s].
    substeps : int
        RK4 steps per period.

    Returns
    -------
    callable
        ``advance(t, x, v) -> x(t + dt)`` (a list), ``v`` held.
    """
    h2 = 0.5 * h
    h6 = h / 6.0

    def two(t: float, x: Any, v: float) -> Any:
        for m in range(substeps):
            ts = t + m * h
            a, b = x
            p1, q1 = rhs(ts, x, v)
            p2, q2 = rhs(ts + h2, [a + h2 * p1, b + h2 * q1], v)
            p3, q3 = rhs(ts + h2, [a + h2 * p2, b + h2 * q2], v)
            p4, q4 = rhs(ts + h, [a + h * p3, b + h * q3], v)
            x = [a + h6 * (p1 + 2.0 * (p2 + p3) + p4), b + h6 * (q1 + 2.0 * (q2 + q3) + q4)]
        return x

    def three(t: float, x: Any, v: float) -> Any:
        for m in range(substeps):
            ts = t + m * h
            a, b, c = x
            p1, q1, r1 = rhs(ts, x, v)
            p2, q2, r2 = rhs(ts + h2, [a + h2 * p1, b + h2 * q1, c + h2 * r1], v)
            p3, q3, r3 = rhs(ts + h2, [a + h2 * p2, b + h2 * q2, c + h2 * r2], v)
            p4, q4, r4 = rhs(ts + h, [a + h * p3, b + h * q3, c + h * r3], v)
            x = [
                a + h6 * (p1 + 2.0 * (p2 + p3) + p4),
                b + h6 * (q1 + 2.0 * (q2 + q3) + q4),
                c + h6 * (r1 + 2.0 * (r2 + r3) + r4),
            ]
        return x

    def general(t: float, x: Any, v: float) -> Any:
        for m in range(substeps):
            ts = t + m * h
            k1 = rhs(ts, x, v)
            k2 = rhs(ts + h2, [a + h2 * b for a, b in zip(x, k1, strict=True)], v)
            k3 = rhs(ts + h2, [a + h2 * b for a, b in zip(x, k2, strict=True)], v)
            k4 = rhs(ts + h, [a + h * b for a, b in zip(x, k3, strict=True)], v)
            x = [
                a + h6 * (b1 + 2.0 * (b2 + b3) + b4)
                for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True)
            ]
        return x

    return two if n == 2 else three if n == 3 else general
