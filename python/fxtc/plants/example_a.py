"""The paper's numerical example (74)-(76)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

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

    def rhs(self, t: float, x: Sequence[float], u: float) -> tuple[float, float]:
        """Right-hand side of (74).

        Parameters
        ----------
        t : float
            Time [s].
        x : sequence of float
            State ``[x1, x2]``.
        u : float
            Commanded input (before the fault).

        Returns
        -------
        tuple of float
            ``(x1_dot, x2_dot)``.
        """
        x1, x2 = x
        if self.fault is not None:
            u = self.fault.apply(t, x, u)
        return (x2 + 0.1 * x1 * x1, 0.1 * x1 * x2 - 0.2 * x1 + u)

    __call__ = rhs

    def rhs_many(self, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
        """Right-hand side of (74) for every run (row ``i`` equals ``rhs(t, X[i], U[i])``).

        Parameters
        ----------
        t : float
            Time [s].
        X : numpy.ndarray
            ``(M, 2)`` states.
        U : numpy.ndarray
            ``(M,)`` commanded inputs.

        Returns
        -------
        numpy.ndarray
            ``(M, 2)`` derivatives.
        """
        x1 = X[:, 0]
        x2 = X[:, 1]
        if self.fault is not None:
            U = apply_many(self.fault, t, X, U)
        out = np.empty_like(X)
        out[:, 0] = x2 + 0.1 * x1 * x1
        out[:, 1] = 0.1 * x1 * x2 - 0.2 * x1 + U
        return out

    def measure_many(self, X: FloatArray) -> FloatArray:
        """Return the controller coordinates of every run (the identity).

        Parameters
        ----------
        X : numpy.ndarray
            ``(M, 2)`` states.

        Returns
        -------
        numpy.ndarray
            ``X`` itself.
        """
        return X

    def actuate_many(self, U: FloatArray) -> FloatArray:
        """Return the physical inputs of every run (the identity).

        Parameters
        ----------
        U : numpy.ndarray
            ``(M,)`` controller outputs.

        Returns
        -------
        numpy.ndarray
            ``U`` itself.
        """
        return U

    def select(self, i: int) -> ExampleA:
        """Return the plant of run ``i`` (its fault with scalar parameters).

        Parameters
        ----------
        i : int
            Run index.

        Returns
        -------
        ExampleA
            The same plant for one run.
        """
        return self if self.fault is None else ExampleA(select(self.fault, i))

    def measure(self, x: Sequence[float]) -> tuple[float, ...]:
        """Return the controller coordinates (the identity for this plant).

        Parameters
        ----------
        x : sequence of float
            Physical state.

        Returns
        -------
        tuple of float
            The same values.
        """
        return tuple(x)

    def actuate(self, u: float) -> float:
        """Return the physical input for a controller output (the identity here).

        Parameters
        ----------
        u : float
            Controller output.

        Returns
        -------
        float
            ``u``.
        """
        return u

    def __repr__(self) -> str:
        return f"ExampleA(fault={self.fault!r})"
