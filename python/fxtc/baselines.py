"""Baseline controllers to compare the neuroadaptive fixed-time law against.

Both baselines drive the same strict-feedback plants, use the same coordinates and the same
first-order command filters as :class:`fxtc.Controller` (``tau_i s_i_dot + s_i =
varrho_{i-1}``, ``s_i(0) = varrho_{i-1}(0)``, exact zero-order-hold update), and have the
same step interface (``step(x, xd, xd_dot, xd_ddot, dt) -> u``, ``reset()``,
``to_config()`` and the read-only arrays ``z``, ``varrho``, ``theta_hat``,
``filter_state``), so :func:`fxtc.simulate` and :mod:`fxtc.analysis` accept them unchanged.
They know nothing of the plant's nonlinearities ``f_i`` or of the fault, exactly like the
fixed-time law.

:class:`DSCBaseline`
    Classical dynamic-surface backstepping with linear gains, no barrier, no neural
    network and no fractional or high powers::

        z_1 = x_1 - xd,   z_i = x_i - s_i
        varrho_i = -k_i z_i - [i>=2] z_{i-1} + [ff] ydot_i

:class:`BLFBaseline`
    The barrier backstepping of the fixed-time law with its fixed-time and neural terms
    removed: the power terms ``c_i1 q^((alpha-1)/2) z + c_i2 q^(beta-1) z`` are replaced
    by the linear term ``k_i z_i`` (their ``alpha = 1`` limit) and the adaptive term is
    dropped; the barrier coupling and the robust term linear in ``xi_i`` are kept::

        D_i = kb_i^2 - z_i^2,   xi_i = z_i / D_i
        varrho_i = -k_i z_i - c_i xi_i - [i>=2] (D_i/D_{i-1}) z_{i-1}
                   + [ff] (ydot_i - [i<n] xi_i/2)

    With ``V = sum_i (1/2) ln(kb_i^2/D_i)`` the ``k_i``-terms give ``-k_i q_i <=
    -2 k_i V_{z,i}``: an asymptotic (exponential) law, not a fixed-time one.

Here ``ydot_1 = xd_dot`` and ``ydot_i = s_i_dot`` (``i >= 2``) are known signals and
``[ff]`` is the ``feedforward`` switch (default on, the counterpart of the ``"compensated"``
mode of :class:`fxtc.Controller`; off, the counterpart of ``"paper"`` mode).

The default gains (:data:`EXAMPLE_A_DSC_GAINS`, :data:`EXAMPLE_A_BLF_GAINS`) are tuned for
Example A: stable, with a peak control effort comparable to the fixed-time law's (see
``docs/analysis.md``). They are plain Python, about 10 us per step for ``n = 2``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

from fxtc import _checks
from fxtc.errors import ConfigError
from fxtc.protocol import PythonController

__all__ = [
    "BASELINES",
    "EXAMPLE_A_BLF_GAINS",
    "EXAMPLE_A_DSC_GAINS",
    "BLFBaseline",
    "DSCBaseline",
    "baseline_from_config",
    "example_a_baseline",
]

#: Gains of :class:`DSCBaseline` for Example A (``k``, ``tau``).
EXAMPLE_A_DSC_GAINS: dict[str, list[float]] = {"k": [7.0, 40.0], "tau": [0.01]}

#: Gains of :class:`BLFBaseline` for Example A (``k``, ``c``, ``kb``, ``tau``).
EXAMPLE_A_BLF_GAINS: dict[str, list[float]] = {
    "k": [5.0, 40.0],
    "c": [0.03, 0.2],
    "kb": [0.6, 1.0],
    "tau": [0.01],
}


class _Baseline(PythonController):
    """A baseline controller: named by its ``kind``, with or without feedforward."""

    #: Value of ``to_config()["kind"]`` (and ``mode``).
    kind: ClassVar[str] = ""
    #: The gain lists of ``to_config()`` after ``kb`` and ``k``, each stored as ``_<name>``.
    _gains: ClassVar[tuple[str, ...]] = ("tau",)
    _ff: bool

    @property
    def mode(self) -> str:
        """str: The baseline's name, its ``kind`` (``"dsc"``, ``"blf"`` or ``"integral"``)."""
        return self.kind

    @property
    def feedforward(self) -> bool:
        """bool: Whether the known signals ``ydot_i`` are fed forward."""
        return self._ff

    def to_config(self) -> dict[str, Any]:
        """Return the configuration as a plain dict.

        Returns
        -------
        dict
            Keys ``kind``, ``mode`` (both the baseline's name), ``order``, ``kb``, ``k``, the
            baseline's other gains (``ki`` for ``"integral"``), ``tau``, ``feedforward``
            and, for :class:`BLFBaseline`, ``c``. :func:`baseline_from_config` (or the
            class's ``from_config``) builds an identical controller from it.
        """
        cfg: dict[str, Any] = {"kind": self.kind, "mode": self.kind, "order": self._n}
        for name in ("kb", "k", *self._gains):
            cfg[name] = list(getattr(self, f"_{name}"))
        cfg["feedforward"] = self._ff
        return cfg


class _FilteredBackstepping(_Baseline):
    """Shared machinery of the baselines: gain checks, configuration, feedforward."""

    def __init__(
        self,
        k: Sequence[float],
        tau: Sequence[float],
        kb: Sequence[float] | None,
        feedforward: bool,
    ) -> None:
        gains = _checks.items(k, "k")
        n = len(gains)
        if n < 1:
            raise ConfigError("k: at least one gain is required (order >= 1)", field="k")
        self._k = _checks.vector(gains, "k", n, check=_checks.positive)
        taus = _checks.vector(tau, "tau", n - 1, check=_checks.positive)
        self._kb = (
            [math.inf] * n if kb is None else _checks.vector(kb, "kb", n, check=_checks.positive)
        )
        self._ff = _checks.boolean(feedforward, "feedforward")
        super().__init__(n, taus)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(order={self._n}, feedforward={self._ff!r})"


class DSCBaseline(_FilteredBackstepping):
    """Classical dynamic-surface backstepping with linear gains (no barrier, no NN).

    ``varrho_1 = -k_1 z_1 + xd_dot`` and ``varrho_i = -k_i z_i - z_{i-1} + s_i_dot``
    (``i >= 2``), ``u = varrho_n``, with the command filters of :class:`fxtc.Controller`.
    With ``V = sum_i z_i^2/2`` and exact filters this gives ``V_dot = -sum_i k_i z_i^2``
    plus the unknown ``f_i`` and the filter errors, which only the gains reject.

    Parameters
    ----------
    k : sequence of float
        ``n`` gains ``k_i > 0``; their number sets the order.
    tau : sequence of float
        ``n - 1`` filter time constants ``tau_i > 0`` [s].
    kb : sequence of float, optional
        ``n`` reporting bounds: they are returned by :meth:`to_config` so that
        :meth:`fxtc.SimulationResult.metrics` reports ``kb_i - max |z_i|``; they are *not*
        enforced (default: infinite).
    feedforward : bool, optional
        Feed the known ``xd_dot`` and ``s_i_dot`` forward (default ``True``).

    Raises
    ------
    fxtc.errors.ConfigError
        A list of the wrong length, or a gain that is not finite and ``> 0``.
    TypeError
        A gain that is not a number, or a `feedforward` that is not a bool.

    Notes
    -----
    It never raises :class:`~fxtc.errors.BarrierViolation`: it has no barrier.
    """

    kind = "dsc"

    def __init__(
        self,
        k: Sequence[float],
        tau: Sequence[float],
        kb: Sequence[float] | None = None,
        feedforward: bool = True,
    ) -> None:
        super().__init__(k, tau, kb, feedforward)

    def _law(
        self, i: int, zi: float, zin: list[float], ydot: float, z: list[float], d_prev: float
    ) -> tuple[float, float, float]:
        v = -self._k[i] * zi
        if i > 0:
            v -= z[i - 1]
        if self._ff:
            v += ydot
        return v, 0.0, 1.0

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> DSCBaseline:
        """Build a controller from the output of :meth:`to_config`.

        Parameters
        ----------
        cfg : Mapping
            Keys ``k``, ``tau`` and optionally ``kb``, ``feedforward`` (``kind``, ``mode``
            and ``order`` are accepted and checked).

        Returns
        -------
        DSCBaseline
            A new controller in its initial state.

        Raises
        ------
        fxtc.errors.ConfigError
            An invalid or unknown key.
        """
        kb = cfg.get("kb")
        if kb is not None and all(v == math.inf for v in kb):
            kb = None
        return cls(**_baseline_kwargs(cfg, cls.kind, ("k", "tau", "kb", "feedforward"), kb))


class BLFBaseline(_FilteredBackstepping):
    """Barrier backstepping without the fixed-time and neural terms (an asymptotic law).

    ``varrho_i = -k_i z_i - c_i xi_i - [i>=2] (D_i/D_{i-1}) z_{i-1} + [ff] (ydot_i -
    [i<n] xi_i/2)`` with ``D_i = kb_i^2 - z_i^2`` and ``xi_i = z_i/D_i``: the law of
    :class:`fxtc.Controller` with ``alpha = 1`` in the first power term, without the
    ``beta`` term and without the adaptive term ``(b Theta_hat_i/(2 a_i^2)) xi_i P_i``.

    Parameters
    ----------
    k : sequence of float
        ``n`` linear gains ``k_i > 0``; their number sets the order.
    c : sequence of float
        ``n`` gains ``c_i > 0`` of the barrier term ``xi_i`` (the ``b c_i3`` of the law).
    kb : sequence of float
        ``n`` barriers ``kb_i > 0`` on ``|z_i|``.
    tau : sequence of float
        ``n - 1`` filter time constants ``tau_i > 0`` [s].
    feedforward : bool, optional
        Add the known ``ydot_i - [i<n] xi_i/2`` (default ``True``, as the ``"compensated"``
        mode of :class:`fxtc.Controller`).

    Raises
    ------
    fxtc.errors.ConfigError
        A gain list of the wrong length or a non-positive or non-finite value.

    Notes
    -----
    Like :class:`fxtc.Controller`, :meth:`step` raises
    :class:`~fxtc.errors.BarrierViolation` when ``|z_i| >= kb_i`` and leaves the state as
    it was.
    """

    kind = "blf"

    def __init__(
        self,
        k: Sequence[float],
        c: Sequence[float],
        kb: Sequence[float],
        tau: Sequence[float],
        feedforward: bool = True,
    ) -> None:
        super().__init__(k, tau, kb, feedforward)
        self._c = _checks.vector(c, "c", self._n, check=_checks.positive)

    def _law(
        self, i: int, zi: float, zin: list[float], ydot: float, z: list[float], d_prev: float
    ) -> tuple[float, float, float]:
        d = self._barrier(i, zi, self._kb[i])
        xi = zi / d
        v = -self._k[i] * zi - self._c[i] * xi
        if i > 0:
            v -= (d / d_prev) * z[i - 1]
        if self._ff:
            v += ydot
            if i < self._n - 1:
                v -= 0.5 * xi
        return v, 0.0, d

    def to_config(self) -> dict[str, Any]:
        """Return the configuration as a plain dict.

        Returns
        -------
        dict
            Keys ``kind``, ``mode``, ``order``, ``kb``, ``k``, ``tau``, ``feedforward``,
            ``c``.
        """
        cfg = super().to_config()
        cfg["c"] = list(self._c)
        return cfg

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> BLFBaseline:
        """Build a controller from the output of :meth:`to_config`.

        Parameters
        ----------
        cfg : Mapping
            Keys ``k``, ``c``, ``kb``, ``tau`` and optionally ``feedforward`` (``kind``,
            ``mode`` and ``order`` are accepted and checked).

        Returns
        -------
        BLFBaseline
            A new controller in its initial state.

        Raises
        ------
        fxtc.errors.ConfigError
            An invalid, missing or unknown key.
        """
        return cls(
            **_baseline_kwargs(cfg, cls.kind, ("k", "c", "kb", "tau", "feedforward"), cfg.get("kb"))
        )


def _baseline_kwargs(
    cfg: Mapping[str, Any], kind: str, keys: tuple[str, ...], kb: Any
) -> dict[str, Any]:
    """Check the common keys of a baseline configuration and return the constructor kwargs."""
    if not isinstance(cfg, Mapping):
        raise TypeError(f"cfg: expected a mapping, got {type(cfg).__name__}")
    unknown = sorted(set(cfg) - {*keys, "kind", "mode", "order"})
    if unknown:
        raise ConfigError(f"unknown key {unknown[0]!r} for a {kind!r} baseline", field=unknown[0])
    for key in ("kind", "mode"):
        if key in cfg and cfg[key] != kind:
            raise ConfigError(f"{key} = {cfg[key]!r}: expected {kind!r}", field=key, value=cfg[key])
    missing = [key for key in keys if key not in cfg and key not in ("kb", "feedforward")]
    if kind == "blf" and "kb" not in cfg:
        missing.append("kb")
    if missing:
        raise ConfigError(f"missing key {missing[0]!r}", field=missing[0])
    kwargs = {key: cfg[key] for key in keys if key in cfg}
    kwargs["kb"] = kb
    if "order" in cfg and cfg["order"] != len(cfg["k"]):
        raise ConfigError(
            f"order = {cfg['order']!r} but k has {len(cfg['k'])} gains",
            field="order",
            value=cfg["order"],
        )
    return kwargs


#: Baseline name -> class.
BASELINES: dict[str, type[DSCBaseline] | type[BLFBaseline]] = {
    "dsc": DSCBaseline,
    "blf": BLFBaseline,
}


def baseline_from_config(cfg: Mapping[str, Any]) -> DSCBaseline | BLFBaseline:
    """Build the baseline named by ``cfg["kind"]`` from a :meth:`to_config` dict.

    Parameters
    ----------
    cfg : Mapping
        A configuration with ``kind`` ``"dsc"`` or ``"blf"``.

    Returns
    -------
    DSCBaseline or BLFBaseline
        A new controller in its initial state.

    Raises
    ------
    fxtc.errors.ConfigError
        An unknown ``kind`` or an invalid configuration.
    """
    kind = _checks.choice(cfg.get("kind"), "kind", tuple(BASELINES))
    return BASELINES[kind].from_config(cfg)


def example_a_baseline(kind: str, feedforward: bool = True) -> DSCBaseline | BLFBaseline:
    """Build a baseline with the Example A gains.

    Parameters
    ----------
    kind : {"dsc", "blf"}
        :class:`DSCBaseline` (with reporting bounds ``kb = [0.6, 1]``) or
        :class:`BLFBaseline`.
    feedforward : bool, optional
        Feed the known signals forward (default ``True``).

    Returns
    -------
    DSCBaseline or BLFBaseline
        A new controller.

    Raises
    ------
    fxtc.errors.ConfigError
        For an unknown ``kind``.
    """
    if kind == "dsc":
        g = EXAMPLE_A_DSC_GAINS
        return DSCBaseline(g["k"], g["tau"], kb=[0.6, 1.0], feedforward=feedforward)
    if kind == "blf":
        g = EXAMPLE_A_BLF_GAINS
        return BLFBaseline(g["k"], g["c"], g["kb"], g["tau"], feedforward=feedforward)
    raise _checks.fail("kind", kind, "expected one of 'dsc', 'blf'")
