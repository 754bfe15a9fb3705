"""Many closed loops at once: vectorised baselines, the law through the ensemble engine, metrics.

The baselines of :mod:`fxtc.baselines` and :class:`fxtc.claims.integral.IntegralBaseline`
are plain Python, one run at a time. :class:`BaselineBank` steps ``M`` of them of one kind
(``"dsc"``, ``"blf"`` or ``"integral"``) with per-run gains as NumPy arrays, with exactly
the arithmetic of the scalar classes, and :func:`run_baselines` closes the loop with the
sampled-data semantics of :func:`fxtc.simulate` (zero-order hold, one RK4 step per sample,
``measure``/``actuate`` maps). :func:`run_law` does the same for the compiled law through
:func:`fxtc.ensemble.simulate_many` with per-run ``overrides``. Both return a
:class:`RunTable` with the same columns, so the controller families are compared on the
same footing.

Metric definitions (every controller, every study of :mod:`fxtc.claims`):

``error_after_fault``
    ``max |z_1|`` over ``t >= T0`` (the fault onset), ``z_1`` as the controller computes it
    from its measurement.
``tracking_error_after_fault``
    ``max |x_1 - xd|`` over ``t >= T0`` from the true state (differs from ``error_after_fault``
    only under measurement noise).
``error_before_fault``
    ``max |z_1|`` over ``1 s <= t < T0``.
``peak_u``, ``rms_u``
    ``max |u|`` and ``sqrt(mean u^2)`` over every sample, physical input units.
``total_variation``
    ``sum |u_k - u_{k-1}|`` over the samples with ``t_k >= 1 s`` (:data:`TV_START`), so the
    initial transient, which ``peak_u`` measures, does not dominate it.
``state_margin``
    ``min_i (kc_i - max_t |x_i|)`` in physical units (``> 0``: the state constraints hold).
``barrier_margin``
    ``min_{i,t} (kb_i - |z_i|)`` (``inf`` for a controller without barrier and without a
    reported ``kb``).
``stopped``
    The run was stopped by the controller (barrier violation or non-finite value).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc._docs import shared_parameters
from fxtc.ensemble import simulate_many

__all__ = [
    "KINDS",
    "TV_START",
    "BaselineBank",
    "RunTable",
    "effort",
    "run_baselines",
    "run_law",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: Start of the window of the total variation [s].
TV_START = 1.0

#: Baseline kinds of :class:`BaselineBank` and the gain fields each one needs.
KINDS: dict[str, tuple[str, ...]] = {
    "dsc": ("k", "tau"),
    "blf": ("k", "c", "kb", "tau"),
    "integral": ("k", "ki", "tau"),
}

COLUMNS = (
    "error_after_fault",
    "tracking_error_after_fault",
    "error_before_fault",
    "peak_u",
    "rms_u",
    "total_variation",
    "state_margin",
    "barrier_margin",
    "stopped",
)


@dataclass
class RunTable:
    """Per-run metrics of a batch of closed loops (definitions: module docstring).

    Parameters
    ----------
    columns : dict of str to numpy.ndarray
        ``(M,)`` arrays named as in :data:`COLUMNS`.
    info : dict, optional
        Metadata (dt, t_end, T0, the wall time).
    """

    columns: dict[str, npt.NDArray[Any]]
    info: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.columns["stopped"].shape[0])

    def __getitem__(self, name: str) -> npt.NDArray[Any]:
        return self.columns[name]

    def feasible(self, u_limit: float) -> BoolArray:
        """Return the runs that satisfy the common constraints.

        Parameters
        ----------
        u_limit : float
            The input limit: ``peak_u <= u_limit``.

        Returns
        -------
        numpy.ndarray
            ``(M,)`` bool: not stopped, every margin ``> 0`` and ``peak_u <= u_limit``.
        """
        c = self.columns
        with np.errstate(invalid="ignore"):
            ok = (
                ~c["stopped"].astype(bool)
                & (c["state_margin"] > 0.0)
                & (c["barrier_margin"] > 0.0)
                & (c["peak_u"] <= u_limit)
                & np.isfinite(c["error_after_fault"])
            )
        return np.asarray(ok, dtype=bool)

    def row(self, i: int) -> dict[str, Any]:
        """Return run ``i`` as a dict of plain Python values.

        Parameters
        ----------
        i : int
            Run index.

        Returns
        -------
        dict
            One entry per column (NaN as ``None``).
        """
        out: dict[str, Any] = {}
        for k, v in self.columns.items():
            val = v[i].item() if hasattr(v[i], "item") else v[i]
            if isinstance(val, float) and math.isnan(val):
                val = None
            out[k] = val
        return out


def effort(t: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Peak ``|u|``, RMS ``u`` and total variation (from :data:`TV_START`) of recorded inputs.

    Parameters
    ----------
    t : numpy.ndarray
        ``(K,)`` sample times [s].
    u : numpy.ndarray
        ``(M, K)`` inputs; NaN samples (after a run stopped) are ignored.

    Returns
    -------
    tuple of numpy.ndarray
        ``(M,)`` peak, RMS and total variation.
    """
    u = np.atleast_2d(np.asarray(u, dtype=np.float64))
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        peak = np.nanmax(np.abs(u), axis=1)
        rms = np.sqrt(np.nanmean(u * u, axis=1))
    sel = np.asarray(t) >= TV_START - 1e-12
    tail = u[:, sel]
    d = np.abs(np.diff(tail, axis=1))
    tv = np.nansum(d, axis=1) if tail.shape[1] > 1 else np.zeros(u.shape[0])
    return peak, rms, tv


class BaselineBank:
    """``M`` baselines of one kind, stepped together (the arithmetic of the scalar classes).

    Parameters
    ----------
    kind : {"dsc", "blf", "integral"}
        The family: :class:`fxtc.baselines.DSCBaseline`, :class:`fxtc.baselines.BLFBaseline`
        or :class:`fxtc.claims.integral.IntegralBaseline`.
    gains : mapping of str to array_like
        Per-run gains, each ``(M, len)``: ``k`` ``(M, n)``, ``tau`` ``(M, n-1)``, and
        ``c``, ``kb`` (``"blf"``) or ``ki`` (``"integral"``) ``(M, n)``. ``kb`` is optional
        for ``"dsc"``/``"integral"`` (reported only).
    feedforward : bool, optional
        Feed ``ydot_i`` forward (default ``True``).

    Raises
    ------
    ValueError
        An unknown kind, a missing gain or gains of inconsistent shapes.
    """

    def __init__(
        self, kind: str, gains: Mapping[str, npt.ArrayLike], feedforward: bool = True
    ) -> None:
        if kind not in KINDS:
            raise ValueError(f"kind = {kind!r}: must be one of {sorted(KINDS)}")
        self.kind = kind
        g = {k: np.atleast_2d(np.asarray(v, dtype=np.float64)) for k, v in gains.items()}
        for name in KINDS[kind]:
            if name not in g:
                raise ValueError(f"gains.{name}: missing for kind {kind!r}")
        k = g["k"]
        self.m, self.n = k.shape
        self.k = k
        self.tau = g["tau"].reshape(self.m, self.n - 1)
        inf = np.full((self.m, self.n), np.inf)
        self.kb = g["kb"].reshape(self.m, self.n) if "kb" in g else inf
        self.c = g["c"].reshape(self.m, self.n) if "c" in g else np.zeros((self.m, self.n))
        self.ki = g["ki"].reshape(self.m, self.n) if "ki" in g else np.zeros((self.m, self.n))
        self.ff = bool(feedforward)
        self.reset()

    def reset(self) -> None:
        """Set the filters, integrators and the initialisation flag back to zero."""
        self.s = np.zeros((self.m, self.n - 1))
        self.integ = np.zeros((self.m, self.n))
        self.initialised = False

    def step(
        self, X: FloatArray, xd: Any, xd_dot: Any, dt: float
    ) -> tuple[FloatArray, FloatArray, BoolArray]:
        """One sample of every run.

        Parameters
        ----------
        X : numpy.ndarray
            ``(M, n)`` measured states (controller coordinates).
        xd, xd_dot : float or numpy.ndarray
            Reference and its velocity, scalars or ``(M,)``.
        dt : float
            Sampling period [s].

        Returns
        -------
        tuple
            ``u`` ``(M,)``, ``z`` ``(M, n)`` and ``bad`` ``(M,)`` (a barrier ``|z_i| >= kb_i``
            of :class:`~fxtc.baselines.BLFBaseline`, or a non-finite value). The state of a
            bad run is advanced anyway; the caller stops using it.
        """
        m, n = self.m, self.n
        z = np.empty((m, n))
        varrho = np.empty((m, n))
        bad = np.zeros(m, dtype=bool)
        s = self.s
        if not self.initialised:
            s = s.copy()
        z_prev = np.zeros(m)
        d_prev = np.ones(m)
        blf = self.kind == "blf"
        with np.errstate(all="ignore"):
            for i in range(n):
                if i == 0:
                    zi = X[:, 0] - xd
                    ydot = np.broadcast_to(np.asarray(xd_dot, dtype=np.float64), (m,))
                else:
                    if not self.initialised:
                        s[:, i - 1] = varrho[:, i - 1]
                    ydot = (varrho[:, i - 1] - s[:, i - 1]) / self.tau[:, i - 1]
                    zi = X[:, i] - s[:, i - 1]
                if blf:
                    kb = self.kb[:, i]
                    bad |= ~(np.abs(zi) < kb)
                    d = kb * kb - zi * zi
                    xi = zi / d
                    v = -self.k[:, i] * zi - self.c[:, i] * xi
                    if i > 0:
                        v = v - (d / d_prev) * z_prev
                    if self.ff:
                        v = v + ydot
                        if i < n - 1:
                            v = v - 0.5 * xi
                    d_prev = d
                else:
                    v = -self.k[:, i] * zi - self.ki[:, i] * self.integ[:, i]
                    if i > 0:
                        v = v - z_prev
                    if self.ff:
                        v = v + ydot
                z[:, i] = zi
                varrho[:, i] = v
                z_prev = zi
            bad |= ~np.isfinite(varrho).all(axis=1)
            self.s = varrho[:, : n - 1] + (s - varrho[:, : n - 1]) * np.exp(-dt / self.tau)
            if self.kind == "integral":
                self.integ = self.integ + dt * z
        self.initialised = True
        return varrho[:, n - 1].copy(), z, bad


def _rk4(rhs: Callable[..., Any], t: float, X: FloatArray, V: FloatArray, dt: float) -> FloatArray:
    h2 = 0.5 * dt
    k1 = np.asarray(rhs(t, X, V), dtype=np.float64)
    k2 = np.asarray(rhs(t + h2, X + h2 * k1, V), dtype=np.float64)
    k3 = np.asarray(rhs(t + h2, X + h2 * k2, V), dtype=np.float64)
    k4 = np.asarray(rhs(t + dt, X + dt * k3, V), dtype=np.float64)
    out: FloatArray = X + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
    return out


@shared_parameters
def run_baselines(
    plant: Any,
    bank: BaselineBank,
    x0: npt.ArrayLike,
    t_end: float,
    dt: float,
    reference: Callable[[float], Any],
    *,
    T0: float = math.inf,
    keep_z1: bool = False,
) -> RunTable:
    """Close the loop of every run of `bank` on `plant` (the semantics of :func:`fxtc.simulate`).

    Parameters
    ----------
    {plant/many}
    bank : BaselineBank
        The controllers (reset here).
    {x0/many}
    t_end : float
        Final time [s] (rounded to a multiple of `dt`).
    {dt, reference}
    T0 : float, optional
        Fault onset of the error windows (default ``inf``: no "after" window).
    {keep_z1}

    Returns
    -------
    RunTable
        The metrics of every run.
    """
    m = bank.m
    x0a = np.asarray(x0, dtype=np.float64)
    X0 = np.broadcast_to(x0a, (m, x0a.shape[-1])).copy()
    X = X0.copy()
    steps = round(t_end / dt)
    bank.reset()
    rhs = plant.rhs_many
    measure = getattr(plant, "measure_many", None)
    actuate = getattr(plant, "actuate_many", None)
    bounds = getattr(plant, "state_bounds", None)
    alive = np.ones(m, dtype=bool)
    after = np.full(m, np.nan)
    true_after = np.full(m, np.nan)
    before = np.full(m, np.nan)
    peak = np.zeros(m)
    sumsq = np.zeros(m)
    count = np.zeros(m)
    tv = np.zeros(m)
    v_prev: FloatArray | None = None
    xpeak = np.zeros_like(X)
    bmin = np.full(m, np.inf)
    z1s: list[FloatArray] = []
    for k in range(steps + 1):
        t = k * dt
        xd, xd_dot, _ = reference(t)
        XC = np.asarray(measure(X), dtype=np.float64) if callable(measure) else X
        U, Z, bad = bank.step(XC, xd, xd_dot, dt)
        alive &= ~bad
        U[~alive] = 0.0
        V = np.asarray(actuate(U), dtype=np.float64) if callable(actuate) else U
        a1 = np.abs(Z[:, 0])
        if keep_z1:
            z1s.append(np.where(alive, Z[:, 0], np.nan))
        if t >= T0:
            after = np.where(alive, np.fmax(after, a1), after)
            e1 = np.abs(X[:, 0] - xd)
            true_after = np.where(alive, np.fmax(true_after, e1), true_after)
        elif t >= 1.0:
            before = np.where(alive, np.fmax(before, a1), before)
        absv = np.abs(V)
        peak = np.where(alive, np.maximum(peak, absv), peak)
        with np.errstate(over="ignore", invalid="ignore"):
            sumsq = np.where(alive, sumsq + V * V, sumsq)
        count += alive
        if t >= TV_START - 1e-12:
            if v_prev is not None:
                with np.errstate(over="ignore", invalid="ignore"):
                    tv = np.where(alive, tv + np.abs(V - v_prev), tv)
            v_prev = V.copy()
        xpeak = np.where(alive[:, None], np.maximum(xpeak, np.abs(X)), xpeak)
        with np.errstate(invalid="ignore"):
            bm = np.min(bank.kb - np.abs(Z), axis=1)
        bmin = np.where(alive, np.minimum(bmin, bm), bmin)
        if k == steps or not alive.any():
            break
        with np.errstate(all="ignore"):
            Xn = _rk4(rhs, t, X, V, dt)
        alive &= np.isfinite(Xn).all(axis=1)
        X = np.where(alive[:, None], Xn, X0)
    if bounds is not None:
        smargin = np.min(np.asarray(bounds, dtype=np.float64)[None, :] - xpeak, axis=1)
    else:
        smargin = np.full(m, np.inf)
    cols: dict[str, npt.NDArray[Any]] = {
        "error_after_fault": after,
        "tracking_error_after_fault": true_after,
        "error_before_fault": before,
        "peak_u": peak,
        "rms_u": np.sqrt(sumsq / np.maximum(count, 1)),
        "total_variation": tv,
        "state_margin": smargin,
        "barrier_margin": bmin,
        "stopped": ~alive,
    }
    info: dict[str, Any] = {"dt": dt, "t_end": steps * dt, "T0": T0}
    if keep_z1:
        info["z1"] = np.stack(z1s, axis=1)
        info["t"] = np.arange(len(z1s)) * dt
    return RunTable(cols, info)


@shared_parameters
def run_law(
    plant: Any,
    config: Mapping[str, Any],
    x0: npt.ArrayLike,
    t_end: float,
    dt: float,
    reference: Callable[[float], Any],
    *,
    overrides: Mapping[str, npt.ArrayLike] | None = None,
    m: int | None = None,
    T0: float | None = None,
    chunk: int = 100,
    threads: int | None = None,
    keep_z1: bool = False,
) -> RunTable:
    """Run the compiled law ``M`` times through :func:`fxtc.ensemble.simulate_many`.

    Parameters
    ----------
    {plant/many}
    config : mapping
        The controller configuration (``Controller.to_config()``).
    {x0/many, horizon, reference/ensemble}
    overrides : mapping, optional
        Per-run configuration fields, as for ``simulate_many``.
    m : int, optional
        Number of runs when `x0` is one state and there are no overrides (default 1).
    T0 : float, optional
        Fault onset of the error windows; default the plant's.
    chunk : int, optional
        Runs per ``simulate_many`` call (the inputs of every sample are recorded to measure
        the total variation, so memory grows with the chunk).
    threads : int, optional
        Worker threads of the bank.
    {keep_z1}

    Returns
    -------
    RunTable
        The metrics of every run, in the columns of :func:`run_baselines`.
    """
    x0a = np.asarray(x0, dtype=np.float64)
    ovr = {k: np.asarray(v, dtype=np.float64) for k, v in (overrides or {}).items()}
    if x0a.ndim == 2:
        total = x0a.shape[0]
    elif ovr:
        total = int(next(iter(ovr.values())).shape[0])
    else:
        total = int(m or 1)
    X0 = np.broadcast_to(x0a, (total, x0a.shape[-1])) if x0a.ndim == 1 else x0a
    parts: list[dict[str, npt.NDArray[Any]]] = []
    z1s: list[FloatArray] = []
    per_run_plant = _has_per_run(plant)
    if per_run_plant:
        chunk = total  # per-run plant parameters cannot be split here
    for lo in range(0, total, chunk):
        hi = min(total, lo + chunk)
        sub = {k: v[lo:hi] for k, v in ovr.items()}
        res = simulate_many(
            plant, dict(config), np.ascontiguousarray(X0[lo:hi]), t_end, dt, reference,
            T0=T0, overrides=sub or None, record_every=1, threads=threads, progress=False,
        )  # fmt: skip
        met = res.metrics
        assert res.u is not None and res.t is not None
        peak, rms, tv = effort(res.t, res.u)
        assert res.x is not None and res.z is not None
        if keep_z1:
            z1s.append(res.z[:, :, 0])
        onset = _onset_of(plant) if T0 is None else T0
        xd = np.array([float(np.asarray(reference(float(s))[0]).ravel()[0]) for s in res.t])
        sel = res.t >= (math.inf if onset is None else onset)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            true_after = (
                np.nanmax(np.abs(res.x[:, sel, 0] - xd[None, sel]), axis=1)
                if sel.any()
                else np.full(hi - lo, np.nan)
            )
        parts.append(
            {
                "error_after_fault": met["max_abs_z1_after_fault"].to_numpy(dtype=np.float64),
                "tracking_error_after_fault": true_after,
                "error_before_fault": met["max_abs_z1_1s_to_fault"].to_numpy(dtype=np.float64),
                "peak_u": peak,
                "rms_u": rms,
                "total_variation": tv,
                "state_margin": met["state_margin_min"].to_numpy(dtype=np.float64),
                "barrier_margin": met["barrier_margin_min"].to_numpy(dtype=np.float64),
                "stopped": ~np.asarray(res.ok, dtype=bool),
            }
        )
    cols = {k: np.concatenate([p[k] for p in parts]) for k in COLUMNS}
    info: dict[str, Any] = {"dt": dt, "t_end": t_end, "T0": T0}
    if keep_z1:
        info["z1"] = np.concatenate(z1s, axis=0)
        info["t"] = res.t
    return RunTable(cols, info)


def _onset_of(plant: Any) -> float | None:
    fault = getattr(plant, "fault", None)
    onset = getattr(fault, "onset", None) if fault is not None else None
    return None if onset is None else float(onset)


def _has_per_run(plant: Any) -> bool:
    """Whether a plant (or its fault) carries per-run parameter arrays."""
    seen: set[int] = set()

    def walk(obj: Any, depth: int) -> bool:
        if obj is None or depth > 6 or id(obj) in seen:
            return False
        seen.add(id(obj))
        if isinstance(obj, np.ndarray) and obj.ndim >= 1:
            return True
        if isinstance(obj, list | tuple):
            return any(walk(o, depth + 1) for o in obj)
        names: list[str] = list(getattr(obj, "__slots__", ()))
        names += [k for k in getattr(obj, "__dict__", {}) if not k.startswith("__")]
        return any(walk(getattr(obj, k, None), depth + 1) for k in names if k != "_p")

    return walk(plant, 0)
