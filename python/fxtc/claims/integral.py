"""A baseline with integral action: dynamic-surface backstepping plus a PI term per stage.

:class:`IntegralBaseline` is the counterpart of :class:`fxtc.baselines.DSCBaseline` with an
integrator on every error surface, the classical remedy for a constant input offset (the
fault of the paper, ``chi = 5 (x1 x2 + 0.3 sin u) + 5``, is mostly the offset ``5``)::

    z_1 = x_1 - xd,   z_i = x_i - s_i            (i >= 2)
    I_i(t_{k+1}) = I_i(t_k) + dt z_i(t_k),       I_i(0) = 0
    varrho_i = -k_i z_i - ki_i I_i - [i>=2] z_{i-1} + [ff] ydot_i

with the same first-order command filters as the other baselines (``tau_i s_i_dot + s_i =
varrho_{i-1}``, ``s_i(0) = varrho_{i-1}(0)``, exact zero-order-hold update) and
``ydot_1 = xd_dot``, ``ydot_i = s_i_dot``. Like every baseline it knows nothing of the
plant's ``f_i`` or of the fault. It has no barrier and no anti-windup: ``kb`` is only
reported, so that the metrics show ``kb_i - max |z_i|``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc.baselines import _Baseline
from fxtc.errors import ConfigError, NumericalError
from fxtc.protocol import StateArray

__all__ = ["EXAMPLE_A_INTEGRAL_GAINS", "IntegralBaseline"]

FloatArray = npt.NDArray[np.float64]

#: Gains of :class:`IntegralBaseline` for Example A (``k``, ``ki``, ``tau``): the DSC gains of
#: :data:`fxtc.baselines.EXAMPLE_A_DSC_GAINS` with an integrator on the last stage.
EXAMPLE_A_INTEGRAL_GAINS: dict[str, list[float]] = {
    "k": [7.0, 40.0],
    "ki": [0.0, 200.0],
    "tau": [0.01],
}


def _vector(value: object, field: str, length: int, *, allow_zero: bool) -> list[float]:
    """Validate a list of ``length`` finite numbers (``> 0``, or ``>= 0`` with allow_zero)."""
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray):
        raise ConfigError(f"{field} = {value!r}: must be a list of numbers", field=field)
    items = list(value)
    if len(items) != length:
        raise ConfigError(f"{field}: expected {length} values, got {len(items)}", field=field)
    out: list[float] = []
    for i, v in enumerate(items):
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise ConfigError(f"{field}[{i}] = {v!r}: must be a number", field=field) from None
        ok = math.isfinite(f) and (f >= 0.0 if allow_zero else f > 0.0)
        if not ok:
            rule = ">= 0" if allow_zero else "> 0"
            raise ConfigError(f"{field}[{i}] = {v!r}: must be finite and {rule}", field=field)
        out.append(f)
    return out


class IntegralBaseline(_Baseline):
    """Dynamic-surface backstepping with an integral term on every stage.

    It has no adaptive estimate: :attr:`theta_hat` reads ``(n,)`` zeros.

    Parameters
    ----------
    k : sequence of float
        ``n`` proportional gains ``k_i > 0``.
    ki : sequence of float
        ``n`` integral gains ``ki_i >= 0`` (0 switches the integrator of a stage off).
    tau : sequence of float
        ``n - 1`` filter time constants ``tau_i > 0`` [s].
    kb : sequence of float, optional
        ``n`` reported barriers (not enforced).
    feedforward : bool, optional
        Feed the known ``ydot_i`` forward (default ``True``, the counterpart of the
        compensated mode; ``False`` is the counterpart of paper mode).

    Raises
    ------
    fxtc.errors.ConfigError
        A gain list of the wrong length or a value out of range.
    """

    kind = "integral"
    _gains = ("ki", "tau")

    def __init__(
        self,
        k: Sequence[float],
        ki: Sequence[float],
        tau: Sequence[float],
        kb: Sequence[float] | None = None,
        feedforward: bool = True,
    ) -> None:
        if isinstance(k, str | bytes) or not isinstance(k, Sequence | np.ndarray):
            raise ConfigError(f"k = {k!r}: must be a list of numbers", field="k")
        n = len(k)
        if n < 1:
            raise ConfigError("k: at least one gain is required (order >= 1)", field="k")
        self._n = n
        self._k = _vector(k, "k", n, allow_zero=False)
        self._ki = _vector(ki, "ki", n, allow_zero=True)
        self._tau = _vector(tau, "tau", n - 1, allow_zero=False)
        self._kb = [math.inf] * n if kb is None else _vector(kb, "kb", n, allow_zero=False)
        if not isinstance(feedforward, bool):
            raise ConfigError(f"feedforward = {feedforward!r}: must be a bool", field="feedforward")
        self._ff = feedforward
        self.reset()

    def reset(self) -> None:
        """Return to the state right after construction (filters and integrators at zero)."""
        n = self._n
        self._initialised = False
        self._s = [0.0] * (n - 1)
        self._int = [0.0] * n
        self._theta_hat = [0.0] * n  # no adaptive estimate: theta_hat reads zeros
        self._z = [0.0] * n
        self._varrho = [0.0] * n

    integral = StateArray("_int", "``(n,)`` integrator states ``I_i`` after the last step.")

    def step(self, x: npt.ArrayLike, xd: float, xd_dot: float, xd_ddot: float, dt: float) -> float:
        """Compute the control of one sample and advance the filters and integrators.

        Parameters
        ----------
        x : array_like
            Measured state ``[x_1, ..., x_n]`` (controller coordinates), shape ``(n,)``.
        xd : float
            Reference ``xd(t_k)``.
        xd_dot : float
            Reference velocity ``xd_dot(t_k)``.
        xd_ddot : float
            Reference acceleration (checked, not used).
        dt : float
            Time to the next sample, finite and ``> 0`` [s].

        Returns
        -------
        float
            The control ``u = varrho_n``, held over ``[t_k, t_k + dt)``.

        Raises
        ------
        TypeError
            An argument that is not a number, or ``x`` not a sequence or array of numbers.
        fxtc.errors.InputError
            `x` of the wrong shape, a non-finite input or an invalid `dt`; nothing changes.
        fxtc.errors.NumericalError
            The law produced a non-finite value; nothing changes.
        """
        n = self._n
        xs, xd, xd_dot, dt = self._inputs(x, xd, xd_dot, xd_ddot, dt)
        s = list(self._s)
        z = [0.0] * n
        varrho = [0.0] * n
        z_prev = 0.0
        for i in range(n):
            zi, ydot = self._surface(i, xs, s, varrho, xd, xd_dot)
            v = -self._k[i] * zi - self._ki[i] * self._int[i]
            if i > 0:
                v -= z_prev
            if self._ff:
                v += ydot
            if not math.isfinite(v):
                raise NumericalError(f"numerical overflow: varrho_{i + 1} is not finite")
            z[i] = zi
            varrho[i] = v
            z_prev = zi
        self._s = self._filtered(s, varrho, dt)
        self._int = [self._int[i] + dt * z[i] for i in range(n)]
        self._z = z
        self._varrho = varrho
        self._initialised = True
        return varrho[n - 1]

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> IntegralBaseline:
        """Build a controller from the output of :meth:`to_config`.

        Parameters
        ----------
        cfg : mapping
            Keys ``k``, ``ki``, ``tau`` and optionally ``kb``, ``feedforward``.

        Returns
        -------
        IntegralBaseline
            The controller.

        Raises
        ------
        fxtc.errors.ConfigError
            A missing key or a bad value.
        """
        for key in ("k", "ki", "tau"):
            if key not in cfg:
                raise ConfigError(f"{key}: missing", field=key)
        kb = cfg.get("kb")
        if kb is not None and all(math.isinf(float(v)) for v in kb):
            kb = None
        return cls(cfg["k"], cfg["ki"], cfg["tau"], kb, bool(cfg.get("feedforward", True)))

    def __repr__(self) -> str:
        return f"IntegralBaseline(order={self._n}, feedforward={self._ff!r})"
