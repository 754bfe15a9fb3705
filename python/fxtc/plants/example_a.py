"""The paper's numerical example (74)-(76)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from fxtc._docs import documented
from fxtc.faults import Fault, apply_many, select
from fxtc.plants.protocol import check_fault

FloatArray = npt.NDArray[np.float64]

__all__ = ["ExampleA"]


class ExampleA:
    """The paper's numerical example (74)-(76), a second-order strict-feedback system.

    ``x1_dot = x2 + 0.1 x1^2``, ``x2_dot = 0.1 x1 x2 - 0.2 x1 + u_a`` with the applied input
    ``u_a = fault.apply(t, x, u)`` (``u_a = u + kappa(t - T0) chi(x, u)`` for the paper's
    :class:`fxtc.faults.AdditiveFault`). Controller coordinates are the physical ones.

    Parameters
    ----------
    fault : Fault, optional
        Actuator fault (object with ``apply(t, x, u)``); ``None`` for a healthy actuator.
    """

    #: Number of states.
    order = 2
    #: State constraints ``|x_1| < 0.6``, ``|x_2| < 1``.
    state_bounds = (0.6, 1.0)
    state_names = ("x1", "x2")
    state_units = ("", "")
    input_name = "u"
    input_unit = ""
    #: The paper's initial state.
    x0 = (0.2, -0.3)

    def __init__(self, fault: Fault | None = None) -> None:
        self.fault = check_fault(fault)

    @documented
    def rhs(self, t: float, x: Sequence[float], u: float) -> tuple[float, float]:
        """Right-hand side of (74)."""
        x1, x2 = x
        if self.fault is not None:
            u = self.fault.apply(t, x, u)
        return (x2 + 0.1 * x1 * x1, 0.1 * x1 * x2 - 0.2 * x1 + u)

    __call__ = rhs

    @documented
    def rhs_many(self, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
        """Right-hand side of (74) for every run (row ``i`` equals ``rhs(t, X[i], U[i])``)."""
        x1 = X[:, 0]
        x2 = X[:, 1]
        if self.fault is not None:
            U = apply_many(self.fault, t, X, U)
        out = np.empty_like(X)
        out[:, 0] = x2 + 0.1 * x1 * x1
        out[:, 1] = 0.1 * x1 * x2 - 0.2 * x1 + U
        return out

    @documented
    def measure_many(self, X: FloatArray) -> FloatArray:
        """Return the controller coordinates of every run (the identity)."""
        return X

    @documented
    def actuate_many(self, U: FloatArray) -> FloatArray:
        """Return the physical inputs of every run (the identity)."""
        return U

    @documented
    def select(self, i: int) -> ExampleA:
        """Return the plant of run ``i`` (its fault with scalar parameters)."""
        return self if self.fault is None else ExampleA(select(self.fault, i))

    @documented
    def measure(self, x: Sequence[float]) -> tuple[float, ...]:
        """Return the controller coordinates (the identity for this plant)."""
        return tuple(x)

    @documented
    def actuate(self, u: float) -> float:
        """Return the physical input for a controller output (the identity here)."""
        return u

    def __repr__(self) -> str:
        return f"ExampleA(fault={self.fault!r})"
