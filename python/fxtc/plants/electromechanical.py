"""The electromechanical example (a DC motor driving a link), ``docs/law.md`` §10.2."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from fxtc import _checks, _fxtc
from fxtc._docs import documented
from fxtc.faults import Fault, apply_many, select
from fxtc.plants.protocol import check_fault

FloatArray = npt.NDArray[np.float64]


#: The paper's motor constants (the defaults of :class:`Electromechanical`), defined once in
#: the compiled core.
_MOTOR: dict[str, float] = dict(_fxtc.ELECTROMECHANICAL)
__all__ = ["Electromechanical"]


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
        self.fault = check_fault(fault)
        self._disturbances = bool(disturbances)
        self._p = {
            name: _checks.positive(value, name)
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

    @documented
    def rhs(self, t: float, x: Sequence[float], u: float) -> tuple[float, float, float]:
        """Right-hand side of (77) in physical units."""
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

    @documented
    def rhs_many(self, t: float, X: FloatArray, U: FloatArray) -> FloatArray:
        """Right-hand side of (77) for every run (row ``i`` equals ``rhs(t, X[i], U[i])``)."""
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

    @documented
    def measure_many(self, X: FloatArray) -> FloatArray:
        """Return the controller coordinates ``[x1, x2, x3/Dm]`` of every run."""
        out = X.copy()
        out[:, 2] = X[:, 2] * self._inv_dm
        return out

    @documented
    def actuate_many(self, U: FloatArray) -> FloatArray:
        """Return the voltages ``V = L Dm u`` of every run."""
        out: FloatArray = self._l_dm * U
        return out

    @documented
    def select(self, i: int) -> Electromechanical:
        """Return the plant of run ``i`` (its fault with scalar parameters)."""
        if self.fault is None:
            return self
        return Electromechanical(select(self.fault, i), disturbances=self._disturbances, **self._p)

    @documented
    def measure(self, x: Sequence[float]) -> tuple[float, float, float]:
        """Return the controller coordinates ``[x1, x2, x3/Dm]``."""
        return (x[0], x[1], x[2] * self._inv_dm)

    @documented
    def actuate(self, u: float) -> float:
        """Return the physical voltage for a controller output: ``V = L Dm u``."""
        return self._l_dm * u

    def __repr__(self) -> str:
        return f"Electromechanical(fault={self.fault!r}, disturbances={self._disturbances!r})"
