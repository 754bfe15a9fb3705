"""Plant models of the paper's examples.

A *plant* is anything with a right-hand side ``dx/dt = f(t, x, u)``: either a callable
``f(t, x, u)`` or an object with a method ``rhs(t, x, u)``. ``x`` is the physical state (a
sequence of floats), ``u`` the physical input, and the return value a sequence of floats.
Optional members used by :func:`fxtc.simulate` and the plots:

* ``measure(x)``: physical state -> controller coordinates (identity if absent);
* ``actuate(u)``: controller output -> physical input (identity if absent);
* ``state_bounds``: the state constraints ``|x_i| < kc_i`` (physical units);
* ``state_names``, ``state_units``, ``input_name``, ``input_unit``: labels;
* ``x0``: a default initial state.

The right-hand sides use plain Python floats and :mod:`math` (no per-call NumPy arrays),
because the simulator calls them four times per sample.

For :func:`fxtc.simulate_many` a plant also has the vectorised forms ``rhs_many(t, X, U)``
(``X`` of shape ``(M, n)``, ``U`` of shape ``(M,)``, result ``(M, n)``), ``measure_many(X)``
and ``actuate_many(U)``, computing for every row exactly what the scalar forms compute
(the same operations in the same order), and ``select(i)``, the plant of run ``i`` when its
fault has per-run parameters.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from fxtc import _fxtc
from fxtc.errors import ConfigError
from fxtc.faults import Fault, apply_many, select

FloatArray = npt.NDArray[np.float64]

#: The paper's motor constants (the defaults of :class:`Electromechanical`), defined once in
#: the compiled core.
_MOTOR: dict[str, float] = dict(_fxtc.ELECTROMECHANICAL)

__all__ = [
    "Electromechanical",
    "ExampleA",
    "Plant",
    "plant_actuate",
    "plant_measure",
    "plant_rhs",
]


@runtime_checkable
class Plant(Protocol):
    """Protocol of a plant object: ``rhs(t, x, u) -> dx/dt``."""

    def rhs(self, t: float, x: Sequence[float], u: float) -> Sequence[float]:
        """Return the state derivative.

        Parameters
        ----------
        t : float
            Time [s].
        x : sequence of float
            Physical state.
        u : float
            Physical input (held by the zero-order hold).

        Returns
        -------
        sequence of float
            ``dx/dt``.
        """
        ...


def _check_fault(fault: object) -> Fault | None:
    if fault is None:
        return None
    if not callable(getattr(fault, "apply", None)):
        raise TypeError(f"fault must have an apply(t, x, u) method, got {fault!r}")
    return fault  # type: ignore[return-value]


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
        self.fault = _check_fault(fault)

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


def _positive(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{name} = {value!r}: must be a real number", field=name, value=value)
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ConfigError(f"{name} = {v!r}: must be finite and > 0", field=name, value=v)
    return v


class Electromechanical:
    """Single link driven by a brush DC motor (paper (77), Dawson-Carroll-Schneider model).

    Physical coordinates ``x = [q (rad), q_dot (rad/s), I (A)]``, input the voltage ``V``::

        x1_dot = x2 + d1(x1, t)
        x2_dot = (x3 - Bm x2 - Nm sin x1) / Dm + d2(x2, t)
        x3_dot = (V_a - KB x2 - R x3) / L + d3(x3, t),    V_a = fault.apply(t, x, V)

    with ``d1 = 0.5 sin(x1^2) + 0.01 cos(0.1 x1 t)``, ``d2 = 0.02 cos(x2 t)``,
    ``d3 = 0.03 sin(x3 t)`` and ``Dm = J/Kt + m L0^2/(3 Kt) + M0 L0^2/Kt + 2 M0 R0^2/(5 Kt)``,
    ``Bm = B0/Kt``, ``Nm = m L0 G/(2 Kt) + M0 L0 G/Kt``.

    The exact change of coordinates to the unit-gain form (1) is built in:
    :meth:`measure` gives ``[x1, x2, x3/Dm]`` and :meth:`actuate` gives ``V = L Dm u``.

    Parameters
    ----------
    fault : Fault, optional
        Voltage fault (object with ``apply(t, x, V)``), e.g.
        ``AdditiveFault(Abrupt(10.0))`` for ``V_a = V + kappa chi(x, V)``.
    disturbances : bool, optional
        Include ``d1``, ``d2``, ``d3`` (default ``True``).
    J : float, optional
        Rotor inertia [kg m^2].
    m : float, optional
        Link mass [kg].
    M0 : float, optional
        Load mass [kg].
    L0 : float, optional
        Link length [m].
    R0 : float, optional
        Radius of the load [m].
    B0 : float, optional
        Viscous friction coefficient [N m s/rad].
    L : float, optional
        Armature inductance [H].
    R : float, optional
        Armature resistance [Ohm].
    Kt : float, optional
        Torque constant [N m/A].
    KB : float, optional
        Back-emf constant [N m/A].
    G : float, optional
        Gravity [m/s^2].

    Raises
    ------
    fxtc.errors.ConfigError
        If a physical parameter is not finite and positive.
    """

    order = 3
    #: State constraints ``|q| < 1.2 rad``, ``|q_dot| < 5 rad/s``, ``|I| < 20 A``.
    state_bounds = (1.2, 5.0, _MOTOR["I_max"])
    state_names = ("q", "q_dot", "I")
    state_units = ("rad", "rad/s", "A")
    input_name = "V"
    input_unit = "V"
    #: Offset start used in the reproduction (the paper gives none).
    x0 = (0.2, 0.0, 0.0)

    def __init__(
        self,
        fault: Fault | None = None,
        *,
        disturbances: bool = True,
        J: float = _MOTOR["J"],
        m: float = _MOTOR["m"],
        M0: float = _MOTOR["M0"],
        L0: float = _MOTOR["L0"],
        R0: float = _MOTOR["R0"],
        B0: float = _MOTOR["B0"],
        L: float = _MOTOR["L"],
        R: float = _MOTOR["R"],
        Kt: float = _MOTOR["Kt"],
        KB: float = _MOTOR["KB"],
        G: float = _MOTOR["G"],
    ) -> None:
        self.fault = _check_fault(fault)
        self._disturbances = bool(disturbances)
        self._p = {
            name: _positive(value, name)
            for name, value in (
                ("J", J),
                ("m", m),
                ("M0", M0),
                ("L0", L0),
                ("R0", R0),
                ("B0", B0),
                ("L", L),
                ("R", R),
                ("Kt", Kt),
                ("KB", KB),
                ("G", G),
            )
        }
        # Constants of the hot path (the parameters are read-only, so these never go stale).
        self._inv_dm = 1.0 / self.Dm
        self._bm = self.Bm
        self._nm = self.Nm
        self._inv_l = 1.0 / self._p["L"]
        self._kb_emf = self._p["KB"]
        self._r = self._p["R"]
        self._l_dm = self._p["L"] * self.Dm

    # Physical parameters (read-only).
    J = property(lambda self: self._p["J"], doc="float: Rotor inertia [kg m^2].")
    m = property(lambda self: self._p["m"], doc="float: Link mass [kg].")
    M0 = property(lambda self: self._p["M0"], doc="float: Load mass [kg].")
    L0 = property(lambda self: self._p["L0"], doc="float: Link length [m].")
    R0 = property(lambda self: self._p["R0"], doc="float: Load radius [m].")
    B0 = property(lambda self: self._p["B0"], doc="float: Viscous friction [N m s/rad].")
    L = property(lambda self: self._p["L"], doc="float: Armature inductance [H].")
    R = property(lambda self: self._p["R"], doc="float: Armature resistance [Ohm].")
    Kt = property(lambda self: self._p["Kt"], doc="float: Torque constant [N m/A].")
    KB = property(lambda self: self._p["KB"], doc="float: Back-emf constant [N m/A].")
    G = property(lambda self: self._p["G"], doc="float: Gravity [m/s^2].")

    @property
    def disturbances(self) -> bool:
        """bool: Whether ``d1``, ``d2``, ``d3`` are included."""
        return self._disturbances

    @property
    def Dm(self) -> float:
        """float: ``J/Kt + m L0^2/(3 Kt) + M0 L0^2/Kt + 2 M0 R0^2/(5 Kt)`` (0.0642)."""
        p = self._p
        kt = p["Kt"]
        return (
            p["J"] / kt
            + p["m"] * p["L0"] ** 2 / (3 * kt)
            + p["M0"] * p["L0"] ** 2 / kt
            + 2 * p["M0"] * p["R0"] ** 2 / (5 * kt)
        )

    @property
    def Bm(self) -> float:
        """float: ``B0/Kt`` (0.01806)."""
        return self._p["B0"] / self._p["Kt"]

    @property
    def Nm(self) -> float:
        """float: ``m L0 G/(2 Kt) + M0 L0 G/Kt`` (2.2816)."""
        p = self._p
        return p["m"] * p["L0"] * p["G"] / (2 * p["Kt"]) + p["M0"] * p["L0"] * p["G"] / p["Kt"]

    @property
    def current_bound_ctrl(self) -> float:
        """float: The current bound 20 A in controller units, ``20/Dm`` (= ``kb_3``)."""
        return self.state_bounds[2] / self.Dm

    def rhs(self, t: float, x: Sequence[float], u: float) -> tuple[float, float, float]:
        """Right-hand side of (77) in physical units.

        Parameters
        ----------
        t : float
            Time [s].
        x : sequence of float
            State ``[q, q_dot, I]``.
        u : float
            Commanded voltage ``V`` [V] (before the fault).

        Returns
        -------
        tuple of float
            ``(q_dot, q_ddot, I_dot)``.
        """
        x1, x2, x3 = x
        if self.fault is not None:
            u = self.fault.apply(t, x, u)
        dx1 = x2
        dx2 = (x3 - self._bm * x2 - self._nm * math.sin(x1)) * self._inv_dm
        dx3 = (u - self._kb_emf * x2 - self._r * x3) * self._inv_l
        if self._disturbances:
            dx1 += 0.5 * math.sin(x1 * x1) + 0.01 * math.cos(0.1 * x1 * t)
            dx2 += 0.02 * math.cos(x2 * t)
            dx3 += 0.03 * math.sin(x3 * t)
        return (dx1, dx2, dx3)

    __call__ = rhs

    def rhs_many(self, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
        """Right-hand side of (77) for every run (row ``i`` equals ``rhs(t, X[i], U[i])``).

        Parameters
        ----------
        t : float
            Time [s].
        X : numpy.ndarray
            ``(M, 3)`` states ``[q, q_dot, I]``.
        U : numpy.ndarray
            ``(M,)`` commanded voltages.

        Returns
        -------
        numpy.ndarray
            ``(M, 3)`` derivatives.
        """
        x1 = X[:, 0]
        x2 = X[:, 1]
        x3 = X[:, 2]
        if self.fault is not None:
            U = apply_many(self.fault, t, X, U)
        out = np.empty_like(X)
        dx2 = (x3 - self._bm * x2 - self._nm * np.sin(x1)) * self._inv_dm
        dx3 = (U - self._kb_emf * x2 - self._r * x3) * self._inv_l
        if self._disturbances:
            out[:, 0] = x2 + (0.5 * np.sin(x1 * x1) + 0.01 * np.cos(0.1 * x1 * t))
            out[:, 1] = dx2 + 0.02 * np.cos(x2 * t)
            out[:, 2] = dx3 + 0.03 * np.sin(x3 * t)
        else:
            out[:, 0] = x2
            out[:, 1] = dx2
            out[:, 2] = dx3
        return out

    def measure_many(self, X: FloatArray) -> FloatArray:
        """Return the controller coordinates ``[x1, x2, x3/Dm]`` of every run.

        Parameters
        ----------
        X : numpy.ndarray
            ``(M, 3)`` physical states.

        Returns
        -------
        numpy.ndarray
            ``(M, 3)`` controller coordinates.
        """
        out = X.copy()
        out[:, 2] = X[:, 2] * self._inv_dm
        return out

    def actuate_many(self, U: FloatArray) -> FloatArray:
        """Return the voltages ``V = L Dm u`` of every run.

        Parameters
        ----------
        U : numpy.ndarray
            ``(M,)`` controller outputs.

        Returns
        -------
        numpy.ndarray
            ``(M,)`` voltages [V].
        """
        out: FloatArray = self._l_dm * U
        return out

    def select(self, i: int) -> Electromechanical:
        """Return the plant of run ``i`` (its fault with scalar parameters).

        Parameters
        ----------
        i : int
            Run index.

        Returns
        -------
        Electromechanical
            The same plant for one run.
        """
        if self.fault is None:
            return self
        return Electromechanical(select(self.fault, i), disturbances=self._disturbances, **self._p)

    def measure(self, x: Sequence[float]) -> tuple[float, float, float]:
        """Return the controller coordinates ``[x1, x2, x3/Dm]``.

        Parameters
        ----------
        x : sequence of float
            Physical state ``[q, q_dot, I]``.

        Returns
        -------
        tuple of float
            ``(q, q_dot, I/Dm)``.
        """
        return (x[0], x[1], x[2] * self._inv_dm)

    def actuate(self, u: float) -> float:
        """Return the physical voltage for a controller output: ``V = L Dm u``.

        Parameters
        ----------
        u : float
            Controller output (unit-gain coordinates).

        Returns
        -------
        float
            Voltage ``V`` [V].
        """
        return self._l_dm * u

    def __repr__(self) -> str:
        return f"Electromechanical(fault={self.fault!r}, disturbances={self._disturbances!r})"


def plant_rhs(plant: Any) -> Callable[[float, Sequence[float], float], Sequence[float]]:
    """Return the right-hand-side callable of a plant.

    Parameters
    ----------
    plant : object
        An object with ``rhs(t, x, u)`` or a callable ``f(t, x, u)``.

    Returns
    -------
    callable
        ``f(t, x, u) -> dx/dt``.

    Raises
    ------
    TypeError
        If ``plant`` is neither.
    """
    rhs = getattr(plant, "rhs", None)
    if callable(rhs):
        return rhs  # type: ignore[no-any-return]
    if callable(plant):
        return plant  # type: ignore[no-any-return]
    raise TypeError(f"plant must be callable or have an rhs(t, x, u) method, got {plant!r}")


def plant_measure(plant: Any) -> Callable[[Sequence[float]], Sequence[float]] | None:
    """Return the plant's ``measure`` method, or ``None`` for the identity.

    Parameters
    ----------
    plant : object
        Any plant.

    Returns
    -------
    callable or None
        ``measure(x) -> controller coordinates``.
    """
    f = getattr(plant, "measure", None)
    return f if callable(f) else None


def plant_actuate(plant: Any) -> Callable[[float], float] | None:
    """Return the plant's ``actuate`` method, or ``None`` for the identity.

    Parameters
    ----------
    plant : object
        Any plant.

    Returns
    -------
    callable or None
        ``actuate(u) -> physical input``.
    """
    f = getattr(plant, "actuate", None)
    return f if callable(f) else None
