"""Pure-NumPy reference implementation of the control law.

:class:`ReferenceController` is a deliberately plain transcription of the algorithm (see
``docs/law.md`` §0, §3-§6, §8 and §9) with the same interface and error semantics as the compiled
:class:`fxtc.Controller`. It is the independent oracle of the test suite and the "NumPy
implementation of the same step" used for latency comparisons; it is not meant to be fast.

Notation (1-based stage index ``i = 1..n`` in the paper, 0-based in the code):

* ``z_1 = x_1 - xd``, ``z_i = x_i - s_i`` (``i >= 2``): error surfaces, ``|z_i| < kb_i``.
* ``s_i``: state of the first-order filter ``tau_i s_i_dot + s_i = varrho_{i-1}``.
* ``D_i = kb_i^2 - z_i^2``, ``xi_i = z_i / D_i``.
* ``P_i = sum_j exp(-2 ||Z_i - mu_ij||^2 / eta_i^2)``: the squared norm of the RBF vector,
  with inputs ``Z_1 = [x_1, xd, xd_dot]`` and ``Z_i = [x_1..x_i, s_i, s_i_dot]``.
* ``varrho_i``: virtual control of stage ``i``; ``u = varrho_n``.
* ``Theta_hat_i``: the single adaptive parameter of stage ``i`` (minimal learning parameter).

Per call of :meth:`ReferenceController.step` (sampling instant ``t_k``)::

    varrho_i = - c_i1 sgn(z_i)|z_i|^alpha D_i^((1-alpha)/2)
               - c_i2 sgn(z_i)|z_i|^(2 beta - 1) D_i^(1-beta)
               - [i>=2] (D_i/D_{i-1}) z_{i-1}
               - (b Theta_hat_i / (2 a_i^2)) xi_i P_i
               - b c_i3 xi_i
               [+ ydot_i - [i<n] xi_i/2   in "compensated" mode]
    Theta_hat_i <- Theta_hat_i + dt ((gamma_i/(2 a_i^2)) xi_i^2 P_i - 2 r_i Theta_hat_i)
    s_i         <- varrho_{i-1} + (s_i - varrho_{i-1}) exp(-dt/tau_i)

with ``ydot_1 = xd_dot`` and ``ydot_i = s_i_dot = (varrho_{i-1} - s_i)/tau_i``. At the first
call ``s_i`` is set to ``varrho_{i-1}`` before ``z_i`` is formed.

With ``discretisation = "implicit"`` (``docs/law.md`` §8.1) the ``alpha`` term is evaluated
at the root ``y_i`` of ``y = z_i + dt (-c_i1 sig(y)^alpha D(y)^((1-alpha)/2) + r_i)``, ``r_i``
every other term of ``varrho_i`` that moves ``z_i`` (all but ``ydot_i``), instead of at
``z_i`` (:func:`fxtc._implicit.implicit_root`); a prediction beyond the barrier keeps the
explicit term. Every other term, the adaptive law and the next stage keep ``z_i``.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc import _checks
from fxtc._implicit import implicit_root, power_terms
from fxtc.config import validate_config
from fxtc.errors import InputError
from fxtc.protocol import PythonController

__all__ = ["ReferenceController"]

FloatArray = npt.NDArray[np.float64]


class ReferenceController(PythonController):
    """Pure-NumPy neuroadaptive fixed-time controller (reference implementation).

    Parameters
    ----------
    config : Mapping
        Configuration in the schema of :mod:`fxtc.config` (see ``docs/law.md`` §15.1). It
        is validated by the core (:func:`fxtc.config.validate_config`) and copied; later
        changes to the mapping do not affect the controller.

    Raises
    ------
    fxtc.errors.ConfigError
        If the configuration is invalid: the same error, with the same message, as
        :meth:`fxtc.Controller.from_config`.

    Notes
    -----
    The step interface, its checks and its exceptions are those of
    :class:`fxtc.protocol.PythonController`. Before the first step ``z`` and ``varrho``
    are zeros, ``theta_hat`` equals ``theta0`` and ``filter_state`` is zeros. After any
    exception raised by :meth:`step` the state is exactly what it was before the call.
    """

    def __init__(self, config: Mapping[str, Any]) -> None:
        cfg = validate_config(config)
        self._cfg = cfg
        self._compensated: bool = cfg["mode"] == "compensated"
        self._implicit: bool = cfg.get("discretisation", "explicit") == "implicit"
        self._dt = 0.0
        self._alpha: float = cfg["alpha"]
        self._beta: float = cfg["beta"]
        self._b: float = cfg["b"]
        self._kb: list[float] = list(cfg["kb"])
        self._c1: list[float] = list(cfg["c1"])
        self._c2: list[float] = list(cfg["c2"])
        self._c3: list[float] = list(cfg["c3"])
        self._a: list[float] = list(cfg["a"])
        self._gamma: list[float] = list(cfg["gamma"])
        self._r: list[float] = list(cfg["r"])
        self._centers: list[FloatArray] = [
            np.asarray(net["centers"], dtype=np.float64) for net in cfg["rbf"]
        ]
        self._eta: list[float] = [net["width"] for net in cfg["rbf"]]
        # The explicit Euler update keeps Theta_hat_i >= 0 only while 2 r_i dt <= 1: the
        # largest leakage (its first stage on a tie) bounds dt, as in the core.
        self._max_leak = 0.0
        self._max_leak_stage = 1
        for k, r in enumerate(self._r):
            if 2.0 * r > self._max_leak:
                self._max_leak, self._max_leak_stage = 2.0 * r, k + 1
        super().__init__(cfg["order"], cfg["tau"], cfg["theta0"])

    def _inputs(
        self, x: object, xd: object, xd_dot: object, xd_ddot: object, dt: object
    ) -> tuple[list[float], float, float, float]:
        """Check the inputs as the base does, then bound ``dt`` by the leakage."""
        xs, r, r_dot, h = super()._inputs(x, xd, xd_dot, xd_ddot, dt)
        self._dt = h
        if h * self._max_leak > 1.0:
            k = self._max_leak_stage
            raise InputError(
                f"dt = {_checks.show(h)}: too large for the leakage r_{k}, must be <= "
                f"1/(2 r_{k}) = {_checks.show(1.0 / self._max_leak)} "
                f"(a larger step drives theta_hat_{k} negative)",
                argument="dt",
            )
        return xs, r, r_dot, h

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> ReferenceController:
        """Build a controller from a configuration mapping.

        Parameters
        ----------
        cfg : Mapping
            Configuration in the schema of ``docs/law.md`` §15.1 (see :mod:`fxtc.config`).

        Returns
        -------
        ReferenceController
            A new controller in its initial state.

        Raises
        ------
        fxtc.errors.ConfigError
            If the configuration is invalid.
        """
        return cls(cfg)

    def to_config(self) -> dict[str, Any]:
        """Return the (normalised) configuration of this controller.

        Returns
        -------
        dict
            A deep copy; ``ReferenceController.from_config(ctrl.to_config())`` builds an
            identical controller.
        """
        return copy.deepcopy(self._cfg)

    @property
    def mode(self) -> str:
        """str: ``"paper"`` or ``"compensated"``."""
        return "compensated" if self._compensated else "paper"

    @property
    def discretisation(self) -> str:
        """str: ``"explicit"`` or ``"implicit"`` (``docs/law.md`` §8.1)."""
        return "implicit" if self._implicit else "explicit"

    def _basis_power(self, i: int, zin: Sequence[float]) -> float:
        """``P_i(Z) = sum_j exp(-2 ||Z - mu_ij||^2 / eta_i^2)`` (sum of squared RBFs)."""
        diff = np.asarray(zin, dtype=np.float64) - self._centers[i]
        sq = np.einsum("ij,ij->i", diff, diff)
        return float(np.exp(sq * (-2.0 / (self._eta[i] * self._eta[i]))).sum())

    def _law(
        self, i: int, zi: float, zin: list[float], ydot: float, z: list[float], d_prev: float
    ) -> tuple[float, float, float]:
        d = self._barrier(i, zi, self._kb[i])
        alpha, beta, b = self._alpha, self._beta, self._b
        xi = zi / d
        p = self._basis_power(i, zin)
        a2 = 2.0 * self._a[i] * self._a[i]
        coupling = -(d / d_prev) * z[i - 1] if i > 0 else 0.0
        half_xi = self._compensated and i < self._n - 1
        az = abs(zi)
        sgn = 1.0 if zi > 0.0 else (-1.0 if zi < 0.0 else 0.0)
        v_alpha = -self._c1[i] * sgn * az**alpha * d ** ((1.0 - alpha) / 2.0)
        v_beta = -self._c2[i] * sgn * az ** (2.0 * beta - 1.0) * d ** (1.0 - beta)
        v_nn = -(b * self._theta_hat[i] / a2) * xi * p
        v_robust = -b * self._c3[i] * xi
        if self._implicit:
            # The alpha term at the implicit point y_i (docs/law.md §8.1); a prediction
            # beyond the barrier keeps the explicit term.
            kb = self._kb[i]
            half = 0.5 * xi if half_xi else 0.0
            c = zi + self._dt * (coupling + v_beta + v_robust + v_nn - half)
            if abs(c) < kb:
                y = implicit_root(c, self._dt, (kb, self._c1[i], 0.0, 0.0), alpha, 1.0)
                pa_y, _, _ = power_terms(y, kb, alpha, 1.0)
                v_alpha = -self._c1[i] * math.copysign(1.0, y) * pa_y if y != 0.0 else 0.0
        v = v_alpha + v_beta
        v += coupling
        v += v_nn
        v += v_robust
        if self._compensated:
            v += ydot
            if half_xi:
                v -= 0.5 * xi
        theta_dot = (self._gamma[i] / a2) * xi * xi * p - 2.0 * self._r[i] * self._theta_hat[i]
        return v, theta_dot, d
