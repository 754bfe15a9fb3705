"""Pure-NumPy reference implementation of the control law.

:class:`ReferenceController` is a deliberately plain transcription of the algorithm (spec
sections 0, 3-6, 8 and 9) with the same interface and error semantics as the compiled
:class:`fxtc.Controller`. It is the independent oracle of the test suite and the "NumPy
implementation of the same step" used for latency comparisons; it is not meant to be fast.

Notation (1-based step index ``i = 1..n`` in the paper, 0-based in the code):

* ``z_1 = x_1 - xd``, ``z_i = x_i - s_i`` (``i >= 2``): error surfaces, ``|z_i| < kb_i``.
* ``s_i``: state of the first-order filter ``tau_i s_i_dot + s_i = varrho_{i-1}``.
* ``D_i = kb_i^2 - z_i^2``, ``xi_i = z_i / D_i``.
* ``P_i = sum_j exp(-2 ||Z_i - mu_ij||^2 / eta_i^2)``: the squared norm of the RBF vector,
  with inputs ``Z_1 = [x_1, xd, xd_dot]`` and ``Z_i = [x_1..x_i, s_i, s_i_dot]``.
* ``varrho_i``: virtual control of step ``i``; ``u = varrho_n``.
* ``Theta_hat_i``: the single adaptive parameter of step ``i`` (minimal learning parameter).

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
"""

from __future__ import annotations

import copy
import math
import numbers
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc.config import validate_config
from fxtc.errors import BarrierViolation, InputError, NumericalError

__all__ = ["ReferenceController"]

FloatArray = npt.NDArray[np.float64]


def _scalar(value: object, name: str) -> float:
    """Convert a scalar step input to a finite float (TypeError / InputError otherwise)."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value.item()
    if not isinstance(value, numbers.Real) or isinstance(value, bool):
        raise TypeError(f"{name}: expected a real number, got {type(value).__name__}")
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"{name} = {v!r}: inputs must be finite", argument=name)
    return v


class ReferenceController:
    """Pure-NumPy neuroadaptive fixed-time controller (reference implementation).

    Parameters
    ----------
    config : Mapping
        Configuration in the schema of :mod:`fxtc.config` (spec 15.1). It is validated and
        copied; later changes to the mapping do not affect the controller.

    Raises
    ------
    fxtc.errors.ConfigError
        If the configuration is invalid (the error names the field, index and value).

    Notes
    -----
    Use :meth:`from_config` for symmetry with :class:`fxtc.Controller`. Before the first
    step ``z`` and ``varrho`` are zeros, ``theta_hat`` equals ``theta0`` and
    ``filter_state`` is zeros. After any exception raised by :meth:`step` the state is
    exactly what it was before the call.
    """

    def __init__(self, config: Mapping[str, Any]) -> None:
        cfg = validate_config(config)
        self._cfg = cfg
        self._n: int = cfg["order"]
        self._compensated: bool = cfg["mode"] == "compensated"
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
        self._tau: list[float] = list(cfg["tau"])
        self._theta0: list[float] = list(cfg["theta0"])
        self._centers: list[FloatArray] = [
            np.asarray(net["centers"], dtype=np.float64) for net in cfg["rbf"]
        ]
        self._eta: list[float] = [net["width"] for net in cfg["rbf"]]
        self.reset()

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> ReferenceController:
        """Build a controller from a configuration mapping.

        Parameters
        ----------
        cfg : Mapping
            Configuration in the schema of spec 15.1 (see :mod:`fxtc.config`).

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

    def reset(self) -> None:
        """Return to the state right after construction (filters uninitialised)."""
        n = self._n
        self._initialised = False
        self._s: list[float] = [0.0] * (n - 1)
        self._theta_hat: list[float] = list(self._theta0)
        self._z: list[float] = [0.0] * n
        self._varrho: list[float] = [0.0] * n

    @property
    def order(self) -> int:
        """int: The system order ``n``."""
        return self._n

    @property
    def mode(self) -> str:
        """str: ``"paper"`` or ``"compensated"``."""
        return "compensated" if self._compensated else "paper"

    @property
    def z(self) -> FloatArray:
        """numpy.ndarray: ``(n,)`` error surfaces ``z_i`` of the last successful step."""
        return np.array(self._z, dtype=np.float64)

    @property
    def varrho(self) -> FloatArray:
        """numpy.ndarray: ``(n,)`` virtual controls ``varrho_i`` of the last successful step."""
        return np.array(self._varrho, dtype=np.float64)

    @property
    def theta_hat(self) -> FloatArray:
        """numpy.ndarray: ``(n,)`` adaptive estimates ``Theta_hat_i`` after the last step."""
        return np.array(self._theta_hat, dtype=np.float64)

    @property
    def filter_state(self) -> FloatArray:
        """numpy.ndarray: ``(n-1,)`` filter states ``s_2..s_n`` after the last step."""
        return np.array(self._s, dtype=np.float64)

    def _measurement(self, x: object) -> list[float]:
        """Validate ``x`` (a sequence or 1-D array of n reals) and return floats."""
        n = self._n
        if isinstance(x, str | bytes) or not (isinstance(x, Sequence | np.ndarray)):
            # Same contract as the compiled Controller: a wrong type is a TypeError.
            raise TypeError(f"x: expected a sequence of {n} floats, got {type(x).__name__}")
        try:
            arr = np.asarray(x, dtype=np.float64)
        except (TypeError, ValueError) as err:
            raise TypeError(f"x: cannot convert to floats ({err})") from err
        if arr.shape != (n,):
            raise InputError(f"x: expected shape ({n},), got {arr.shape}", argument="x")
        values = [float(v) for v in arr]
        for i, v in enumerate(values):
            if not math.isfinite(v):
                raise InputError(f"x[{i}] = {v!r}: inputs must be finite", argument="x")
        return values

    def _basis_power(self, i: int, zin: Sequence[float]) -> float:
        """``P_i(Z) = sum_j exp(-2 ||Z - mu_ij||^2 / eta_i^2)`` (sum of squared RBFs)."""
        diff = np.asarray(zin, dtype=np.float64) - self._centers[i]
        sq = np.einsum("ij,ij->i", diff, diff)
        return float(np.exp(sq * (-2.0 / (self._eta[i] * self._eta[i]))).sum())

    def step(
        self,
        x: Sequence[float] | FloatArray,
        xd: float,
        xd_dot: float,
        xd_ddot: float,
        dt: float,
    ) -> float:
        """Compute the control at one sampling instant and advance the internal state.

        Parameters
        ----------
        x : sequence of float or numpy.ndarray
            Measured state ``[x_1, ..., x_n]`` (controller coordinates), shape ``(n,)``.
        xd : float
            Reference ``xd(t_k)``.
        xd_dot : float
            Reference derivative ``xd_dot(t_k)``.
        xd_ddot : float
            Second derivative of the reference (validated, not used by the law).
        dt : float
            Sampling period until the next call, ``> 0`` [s].

        Returns
        -------
        float
            The control ``u_k = varrho_n``, to be held on ``[t_k, t_k + dt)``.

        Raises
        ------
        fxtc.errors.InputError
            Non-finite input, ``dt`` not finite and ``> 0``, or ``x`` of the wrong shape.
        fxtc.errors.BarrierViolation
            ``|z_i| >= kb_i`` (or ``z_i`` not finite) for some step ``i`` (1-based).
        fxtc.errors.NumericalError
            A virtual control, estimate or filter state came out non-finite.
        """
        n = self._n
        xs = self._measurement(x)
        xd = _scalar(xd, "xd")
        xd_dot = _scalar(xd_dot, "xd_dot")
        _scalar(xd_ddot, "xd_ddot")
        if isinstance(dt, np.ndarray) and dt.ndim == 0:
            dt = dt.item()
        if not isinstance(dt, numbers.Real) or isinstance(dt, bool):
            raise TypeError(f"dt: expected a real number, got {type(dt).__name__}")
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0.0):
            raise InputError(f"dt = {dt!r}: must be finite and > 0", argument="dt")

        alpha, beta, b = self._alpha, self._beta, self._b
        # Everything is computed into locals; the state is committed only at the end.
        s = list(self._s)
        z = [0.0] * n
        varrho = [0.0] * n
        theta_dot = [0.0] * n
        d_prev = 1.0
        for i in range(n):
            if i == 0:
                zi = xs[0] - xd
                zin: list[float] = [xs[0], xd, xd_dot]
                ydot = xd_dot
            else:
                if not self._initialised:
                    s[i - 1] = varrho[i - 1]  # s_i(0) = varrho_{i-1}(0)
                w = s[i - 1] - varrho[i - 1]
                s_dot = -w / self._tau[i - 1]
                zi = xs[i] - s[i - 1]
                zin = [*xs[: i + 1], s[i - 1], s_dot]
                ydot = s_dot
            kb = self._kb[i]
            if not abs(zi) < kb:
                raise BarrierViolation(i + 1, zi, kb)
            d = kb * kb - zi * zi
            xi = zi / d
            p = self._basis_power(i, zin)
            az = abs(zi)
            sgn = 1.0 if zi > 0.0 else (-1.0 if zi < 0.0 else 0.0)
            a2 = 2.0 * self._a[i] * self._a[i]
            v = -self._c1[i] * sgn * az**alpha * d ** ((1.0 - alpha) / 2.0)
            v -= self._c2[i] * sgn * az ** (2.0 * beta - 1.0) * d ** (1.0 - beta)
            if i > 0:
                v -= (d / d_prev) * z[i - 1]
            v -= (b * self._theta_hat[i] / a2) * xi * p
            v -= b * self._c3[i] * xi
            if self._compensated:
                v += ydot
                if i < n - 1:
                    v -= 0.5 * xi
            if not math.isfinite(v):
                raise NumericalError(
                    f"numerical overflow: varrho_{i + 1} is not finite (too close to a barrier)"
                )
            z[i] = zi
            varrho[i] = v
            theta_dot[i] = (self._gamma[i] / a2) * xi * xi * p - 2.0 * self._r[i] * self._theta_hat[
                i
            ]
            d_prev = d

        theta_new = [th + dt * thd for th, thd in zip(self._theta_hat, theta_dot, strict=True)]
        for i, th in enumerate(theta_new):
            if not math.isfinite(th):
                raise NumericalError(
                    f"numerical overflow: theta_hat_{i + 1} is not finite (too close to a barrier)"
                )
        s_new = [
            varrho[j] + (s[j] - varrho[j]) * math.exp(-dt / self._tau[j]) for j in range(n - 1)
        ]
        for j, sj in enumerate(s_new):
            if not math.isfinite(sj):
                raise NumericalError(f"numerical overflow: s_{j + 2} is not finite")

        self._z = z
        self._varrho = varrho
        self._theta_hat = theta_new
        self._s = s_new
        self._initialised = True
        return varrho[n - 1]

    def __repr__(self) -> str:
        return f"ReferenceController(order={self._n}, mode={self.mode!r})"
