"""Sampled-data closed-loop simulation and performance metrics.

:func:`simulate` runs the loop of spec section 8: at every sampling instant ``t_k = k dt``
the controller is called once with the measured state ``x(t_k)`` in controller coordinates
and the reference ``(xd, xd_dot, xd_ddot)(t_k)``; its output ``u_k`` is converted to the
physical input ``v_k`` and held (zero-order hold) while the plant is advanced by one classical
RK4 step of length ``dt`` (or ``substeps`` RK4 steps of ``dt/substeps``). Fault profiles are
evaluated at the RK4 stage times, with the held input.

An error of the controller (:class:`fxtc.errors.BarrierViolation` or any other
:class:`fxtc.errors.FxtcError`) does not propagate: the run stops, the result records it in
:attr:`SimulationResult.violation` and holds the samples before it.

:meth:`SimulationResult.metrics` computes the figures of spec section 14:

* ``t_c[thr]`` for ``thr`` in 0.05, 0.02, 0.01: the first sample time after which
  ``|z_1| < thr`` holds until the fault onset ``T0`` (``None`` if never);
* ``max_abs_z1`` (whole run), ``max_abs_z1_1s_to_fault`` (on ``[1, T0)``),
  ``max_abs_z1_after_fault`` (on ``[T0, t_end]``);
* ``u_min``, ``u_max``: range of the physical input;
* ``state_margin``: ``kc_i - max |x_i|`` per state (physical units);
* ``barrier_margin``: ``min_t (kb_i - |z_i|)`` per step;
* ``violation``: the run was stopped by an error or a state constraint was exceeded;
* ``finite``: every recorded signal is finite and no numerical error stopped the run.
"""

from __future__ import annotations

import json
import math
import numbers
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc import errors
from fxtc.errors import BarrierViolation, ConfigError, FxtcError, InputError, NumericalError
from fxtc.plants import plant_actuate, plant_measure, plant_rhs

__all__ = [
    "THRESHOLDS",
    "SimulationResult",
    "Sine",
    "Violation",
    "convergence_time",
    "load_npz",
    "max_abs_in_window",
    "simulate",
]

FloatArray = npt.NDArray[np.float64]

#: Thresholds of the convergence time ``t_c`` (spec 11 #25).
THRESHOLDS = (0.05, 0.02, 0.01)


class Sine:
    """Sinusoidal reference ``xd = offset + amplitude sin(omega t + phase)``.

    Parameters
    ----------
    amplitude : float
        Amplitude (Example A: 0.5, electromechanical: 1).
    omega : float
        Angular frequency [rad/s].
    phase : float, optional
        Phase [rad].
    offset : float, optional
        Constant offset.

    Raises
    ------
    fxtc.errors.ConfigError
        If a parameter is not a finite real number.
    """

    __slots__ = ("amplitude", "offset", "omega", "phase")

    def __init__(
        self, amplitude: float, omega: float, phase: float = 0.0, offset: float = 0.0
    ) -> None:
        for name, value in (
            ("amplitude", amplitude),
            ("omega", omega),
            ("phase", phase),
            ("offset", offset),
        ):
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ConfigError(f"{name} = {value!r}: must be a real number", field=name)
            if not math.isfinite(float(value)):
                raise ConfigError(f"{name} = {value!r}: must be finite", field=name)
        self.amplitude = float(amplitude)
        self.omega = float(omega)
        self.phase = float(phase)
        self.offset = float(offset)

    def __call__(self, t: float) -> tuple[float, float, float]:
        """Evaluate the reference and its first two derivatives.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        tuple of float
            ``(xd, xd_dot, xd_ddot)``.
        """
        a, w = self.amplitude, self.omega
        arg = w * t + self.phase
        sn = math.sin(arg)
        return (self.offset + a * sn, a * w * math.cos(arg), -a * w * w * sn)

    def __repr__(self) -> str:
        return (
            f"Sine(amplitude={self.amplitude!r}, omega={self.omega!r}, "
            f"phase={self.phase!r}, offset={self.offset!r})"
        )


@dataclass(frozen=True)
class Violation:
    """Why and where a simulation stopped early.

    Parameters
    ----------
    time : float
        Sample time ``t_k`` at which the error occurred [s].
    k : int
        Sample index (the result holds samples ``0 .. k-1``).
    error : fxtc.errors.FxtcError
        The exception.
    index : int or None
        1-based barrier index ``i`` for a :class:`~fxtc.errors.BarrierViolation`.
    z : float or None
        The rejected ``z_i``.
    kb : float or None
        The barrier ``kb_i``.
    """

    time: float
    k: int
    error: FxtcError
    index: int | None = None
    z: float | None = None
    kb: float | None = None

    @property
    def kind(self) -> str:
        """str: Name of the exception class (e.g. ``"BarrierViolation"``)."""
        return type(self.error).__name__

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-serialisable description.

        Returns
        -------
        dict
            Keys ``time, k, index, z, kb, kind, message``.
        """
        return {
            "time": self.time,
            "k": self.k,
            "index": self.index,
            "z": self.z,
            "kb": self.kb,
            "kind": self.kind,
            "message": str(self.error),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Violation:
        """Rebuild a violation written by :meth:`to_dict`.

        Parameters
        ----------
        d : dict
            Output of :meth:`to_dict`.

        Returns
        -------
        Violation
            An equivalent record; the exception is re-created from its class name.
        """
        err: FxtcError
        if d["kind"] == "BarrierViolation" and d["index"] is not None:
            err = BarrierViolation(int(d["index"]), float(d["z"]), float(d["kb"]))
        else:
            cls_ = getattr(errors, str(d["kind"]), FxtcError)
            if not (isinstance(cls_, type) and issubclass(cls_, FxtcError)):
                cls_ = FxtcError
            err = cls_(d["message"])
        return cls(
            time=float(d["time"]), k=int(d["k"]), error=err, index=d["index"], z=d["z"], kb=d["kb"]
        )


def convergence_time(
    t: npt.ArrayLike, e: npt.ArrayLike, threshold: float, T0: float = math.inf
) -> float | None:
    """First sample time after which ``|e| < threshold`` holds on every sample before ``T0``.

    Parameters
    ----------
    t : array_like
        Sample times, increasing.
    e : array_like
        Signal (e.g. ``z_1``), same length as ``t``.
    threshold : float
        Band half-width ``> 0``.
    T0 : float, optional
        End of the window (exclusive), typically the fault onset; default: no end.

    Returns
    -------
    float or None
        ``t[j]`` for the smallest ``j`` with ``|e[m]| < threshold`` for all ``j <= m`` with
        ``t[m] < T0``; ``None`` if the last sample before ``T0`` is outside the band or there
        is no sample before ``T0``.
    """
    tt = np.asarray(t, dtype=np.float64)
    ee = np.abs(np.asarray(e, dtype=np.float64))
    if tt.shape != ee.shape or tt.ndim != 1:
        raise ValueError(f"t and e must be 1-D of equal length, got {tt.shape} and {ee.shape}")
    m = int(np.searchsorted(tt, T0, side="left"))  # samples 0..m-1 have t < T0
    if m == 0:
        return None
    outside = np.flatnonzero(~(ee[:m] < threshold))  # NaN counts as outside
    if outside.size == 0:
        return float(tt[0])
    last = int(outside[-1])
    if last == m - 1:
        return None
    return float(tt[last + 1])


def max_abs_in_window(
    t: npt.ArrayLike, y: npt.ArrayLike, start: float = -math.inf, stop: float = math.inf
) -> float | None:
    """Maximum of ``|y|`` over the samples with ``start <= t < stop``.

    Parameters
    ----------
    t : array_like
        Sample times.
    y : array_like
        Signal, same length as ``t``.
    start : float, optional
        Window start (inclusive).
    stop : float, optional
        Window end (exclusive); ``inf`` includes the last sample.

    Returns
    -------
    float or None
        The maximum (NaN if a sample is NaN), or ``None`` when the window holds no sample.
    """
    tt = np.asarray(t, dtype=np.float64)
    yy = np.abs(np.asarray(y, dtype=np.float64))
    mask = (tt >= start) & (tt < stop)
    if not mask.any():
        return None
    return float(np.max(yy[mask]))


def _none_if_nan(v: float) -> float | None:
    return None if math.isnan(v) else float(v)


@dataclass(eq=False)
class SimulationResult:
    """Recorded signals of a closed-loop run; row ``k`` belongs to ``t_k = k dt``.

    Parameters
    ----------
    t : numpy.ndarray
        ``(K,)`` sample times [s].
    x : numpy.ndarray
        ``(K, n_x)`` physical plant state at ``t_k``.
    x_ctrl : numpy.ndarray
        ``(K, n)`` state in controller coordinates (what the controller received).
    xd : numpy.ndarray
        ``(K, 3)`` reference ``xd, xd_dot, xd_ddot``.
    u : numpy.ndarray
        ``(K,)`` controller output ``u_k``.
    v : numpy.ndarray
        ``(K,)`` physical input applied on ``[t_k, t_k + dt)`` (before any fault).
    z : numpy.ndarray
        ``(K, n)`` error surfaces.
    varrho : numpy.ndarray
        ``(K, n)`` virtual controls.
    theta_hat : numpy.ndarray
        ``(K, n)`` adaptive estimates after each step.
    s : numpy.ndarray
        ``(K, n-1)`` filter states after each step.
    kb : numpy.ndarray
        ``(n,)`` barrier bounds.
    dt : float
        Sampling period [s].
    t_end : float
        Requested final time [s].
    T0 : float or None
        Fault onset (used as the default window end of the metrics).
    state_bounds : tuple of float or None
        Physical state constraints ``kc_i``.
    violation : Violation or None
        Why the run stopped early, if it did.
    info : dict
        Free-form metadata (labels, units, mode, name).
    """

    t: FloatArray
    x: FloatArray
    x_ctrl: FloatArray
    xd: FloatArray
    u: FloatArray
    v: FloatArray
    z: FloatArray
    varrho: FloatArray
    theta_hat: FloatArray
    s: FloatArray
    kb: FloatArray
    dt: float
    t_end: float
    T0: float | None = None
    state_bounds: tuple[float, ...] | None = None
    violation: Violation | None = None
    info: dict[str, Any] = field(default_factory=dict)

    _ARRAYS = ("t", "x", "x_ctrl", "xd", "u", "v", "z", "varrho", "theta_hat", "s", "kb")

    @property
    def barrier_margin(self) -> FloatArray:
        """numpy.ndarray: ``(K, n)`` barrier margins ``kb_i - |z_i(t_k)|``."""
        return self.kb[np.newaxis, :] - np.abs(self.z)

    @property
    def completed(self) -> bool:
        """bool: The run reached ``t_end`` without an error."""
        return self.violation is None

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def metrics(
        self,
        T0: float | None = None,
        state_bounds: Sequence[float] | None = None,
        thresholds: Sequence[float] = THRESHOLDS,
    ) -> dict[str, Any]:
        """Compute the performance figures of spec section 14.

        Parameters
        ----------
        T0 : float, optional
            Fault onset; default :attr:`T0`, or the end of the run when that is ``None``.
            Pass ``math.inf`` to ignore a stored onset (no fault windows).
        state_bounds : sequence of float, optional
            Physical state constraints; default :attr:`state_bounds`.
        thresholds : sequence of float, optional
            Bands of the convergence times (default 0.05, 0.02, 0.01).

        Returns
        -------
        dict
            Keys ``t_c`` (dict ``str(thr) -> float or None``), ``max_abs_z1``,
            ``max_abs_z1_1s_to_fault``, ``max_abs_z1_after_fault``, ``u_min``, ``u_max``,
            ``state_margin`` (list or ``None``), ``barrier_margin`` (list), ``violation``
            (bool), ``finite`` (bool). A figure over an empty window is ``None``.
        """
        t0 = self.T0 if T0 is None else float(T0)
        end = math.inf if t0 is None else t0
        bounds = self.state_bounds if state_bounds is None else tuple(state_bounds)
        t = self.t
        z1 = self.z[:, 0] if self.z.shape[0] else np.zeros(0)
        # t_c is only established if the run reached the end of the window.
        reached = self.violation is None or self.violation.time >= end
        t_c: dict[str, float | None] = {}
        for thr in thresholds:
            t_c[str(thr)] = convergence_time(t, z1, thr, end) if reached else None
        empty = len(self) == 0
        state_margin: list[float | None] | None = None
        if bounds is not None:
            if len(bounds) != self.x.shape[1]:
                raise ValueError(
                    f"state_bounds has {len(bounds)} entries, the state has {self.x.shape[1]}"
                )
            if empty:
                state_margin = [None] * len(bounds)
            else:
                peak = np.max(np.abs(self.x), axis=0)
                state_margin = [_none_if_nan(b - p) for b, p in zip(bounds, peak, strict=True)]
        barrier: list[float | None]
        if empty:
            barrier = [None] * self.kb.shape[0]
        else:
            barrier = [_none_if_nan(m) for m in np.min(self.barrier_margin, axis=0)]
        arrays = (self.x, self.x_ctrl, self.u, self.v, self.z, self.varrho, self.theta_hat, self.s)
        finite = all(bool(np.isfinite(a).all()) for a in arrays)
        if self.violation is not None and isinstance(
            self.violation.error, NumericalError | InputError
        ):
            finite = False
        state_violated = state_margin is not None and any(
            m is None or m <= 0.0 for m in state_margin
        )
        return {
            "t_c": t_c,
            "max_abs_z1": max_abs_in_window(t, z1),
            "max_abs_z1_1s_to_fault": max_abs_in_window(t, z1, 1.0, end),
            "max_abs_z1_after_fault": (
                None if t0 is None else max_abs_in_window(t, z1, t0, math.inf)
            ),
            "u_min": None if empty else _none_if_nan(float(np.min(self.v))),
            "u_max": None if empty else _none_if_nan(float(np.max(self.v))),
            "state_margin": state_margin,
            "barrier_margin": barrier,
            "violation": bool(self.violation is not None or (not empty and state_violated)),
            "finite": bool(finite),
        }

    # ------------------------------------------------------------------ persistence
    def _meta(self) -> dict[str, Any]:
        return {
            "dt": self.dt,
            "t_end": self.t_end,
            "T0": self.T0,
            "state_bounds": None if self.state_bounds is None else list(self.state_bounds),
            "violation": None if self.violation is None else self.violation.to_dict(),
            "info": self.info,
        }

    def save_npz(self, path: str | Path, compressed: bool = True) -> Path:
        """Write all arrays and metadata to a NumPy ``.npz`` archive.

        Parameters
        ----------
        path : str or pathlib.Path
            Destination file.
        compressed : bool, optional
            Use :func:`numpy.savez_compressed` (default) or :func:`numpy.savez`.

        Returns
        -------
        pathlib.Path
            The path written; :func:`load_npz` reads it back.
        """
        p = Path(path)
        arrays = {name: getattr(self, name) for name in self._ARRAYS}
        meta = np.array(json.dumps(self._meta(), allow_nan=True))
        (np.savez_compressed if compressed else np.savez)(p, meta=meta, **arrays)
        return p

    @classmethod
    def load_npz(cls, path: str | Path) -> SimulationResult:
        """Read a result written by :meth:`save_npz`.

        Parameters
        ----------
        path : str or pathlib.Path
            The ``.npz`` file.

        Returns
        -------
        SimulationResult
            The stored result (the violation's exception is re-created from its class).
        """
        with np.load(Path(path), allow_pickle=False) as data:
            arrays = {name: np.array(data[name]) for name in cls._ARRAYS}
            meta = json.loads(str(data["meta"]))
        viol = meta["violation"]
        return cls(
            **arrays,
            dt=float(meta["dt"]),
            t_end=float(meta["t_end"]),
            T0=meta["T0"],
            state_bounds=None if meta["state_bounds"] is None else tuple(meta["state_bounds"]),
            violation=None if viol is None else Violation.from_dict(viol),
            info=meta["info"],
        )

    def columns(self) -> tuple[list[str], FloatArray]:
        """Flatten the signals into named columns.

        Returns
        -------
        names : list of str
            Column names (``t, x1.., x_ctrl1.., xd, xd_dot, xd_ddot, u, v, z1.., varrho1..,
            theta_hat1.., s2.., barrier_margin1..``).
        table : numpy.ndarray
            ``(K, len(names))`` values.
        """
        n = self.kb.shape[0]
        nx = self.x.shape[1]
        names = ["t"]
        names += [f"x{i + 1}" for i in range(nx)]
        names += [f"x_ctrl{i + 1}" for i in range(self.x_ctrl.shape[1])]
        names += ["xd", "xd_dot", "xd_ddot", "u", "v"]
        names += [f"z{i + 1}" for i in range(n)]
        names += [f"varrho{i + 1}" for i in range(n)]
        names += [f"theta_hat{i + 1}" for i in range(n)]
        names += [f"s{i + 2}" for i in range(self.s.shape[1])]
        names += [f"barrier_margin{i + 1}" for i in range(n)]
        table = np.column_stack(
            [
                self.t,
                self.x,
                self.x_ctrl,
                self.xd,
                self.u,
                self.v,
                self.z,
                self.varrho,
                self.theta_hat,
                self.s,
                self.barrier_margin,
            ]
        )
        return names, table

    def save_csv(self, path: str | Path) -> Path:
        """Write the signals as CSV (one header line, one row per sample).

        Parameters
        ----------
        path : str or pathlib.Path
            Destination file.

        Returns
        -------
        pathlib.Path
            The path written.
        """
        p = Path(path)
        names, table = self.columns()
        np.savetxt(p, table, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
        return p


def load_npz(path: str | Path) -> SimulationResult:
    """Read a result written by :meth:`SimulationResult.save_npz`.

    Parameters
    ----------
    path : str or pathlib.Path
        The ``.npz`` file.

    Returns
    -------
    SimulationResult
        The stored result.
    """
    return SimulationResult.load_npz(path)


def _fault_onset(plant: Any) -> float | None:
    fault = getattr(plant, "fault", None)
    if fault is None:
        return None
    onset = getattr(fault, "onset", None)
    return None if onset is None else float(onset)


def _positive_real(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{name} = {value!r}: must be a real number", field=name, value=value)
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ConfigError(f"{name} = {v!r}: must be finite and > 0", field=name, value=v)
    return v


def _use_progress(progress: bool | None) -> bool:
    if progress is None:
        isatty = getattr(sys.stderr, "isatty", None)
        return bool(isatty and isatty())
    return bool(progress)


def simulate(
    plant: Any,
    controller: Any,
    x0: Sequence[float],
    t_end: float,
    dt: float,
    reference: Callable[[float], tuple[float, float, float]],
    substeps: int = 1,
    progress: bool | None = None,
) -> SimulationResult:
    """Run a sampled-data closed loop (spec section 8).

    Parameters
    ----------
    plant : object
        Callable ``f(t, x, u) -> dx/dt`` or object with ``rhs(t, x, u)``; optional
        ``measure``, ``actuate``, ``state_bounds``, ``fault`` (see :mod:`fxtc.plants`).
    controller : object
        A :class:`fxtc.Controller` (or anything with the same ``step``, ``z``, ``varrho``,
        ``theta_hat``, ``filter_state`` and ``to_config()``). It is used as it is (not reset).
    x0 : sequence of float
        Initial physical state.
    t_end : float
        Final time ``> 0`` [s]; must be an integer multiple of ``dt``.
    dt : float
        Sampling period ``> 0`` [s].
    reference : callable
        ``reference(t) -> (xd, xd_dot, xd_ddot)``, e.g. :class:`Sine`.
    substeps : int, optional
        RK4 steps per sampling period (default 1).
    progress : bool or None, optional
        Show a progress bar on stderr; ``None`` (default) shows one only if stderr is a
        terminal.

    Returns
    -------
    SimulationResult
        Samples ``t_0 = 0, ..., t_N = t_end`` (fewer if the controller raised an error, which
        is then recorded in ``violation`` instead of propagating).

    Raises
    ------
    fxtc.errors.ConfigError
        If ``t_end``, ``dt``, ``substeps`` or ``x0`` are invalid.
    TypeError
        If ``plant``, ``controller`` or ``reference`` lack the required interface.
    """
    rhs = plant_rhs(plant)
    measure = plant_measure(plant)
    actuate = plant_actuate(plant)
    if not callable(reference):
        raise TypeError(f"reference must be callable t -> (xd, xd_dot, xd_ddot), got {reference!r}")
    to_config = getattr(controller, "to_config", None)
    if not callable(getattr(controller, "step", None)) or not callable(to_config):
        raise TypeError("controller must have step(x, xd, xd_dot, xd_ddot, dt) and to_config()")
    t_end = _positive_real(t_end, "t_end")
    dt = _positive_real(dt, "dt")
    if isinstance(substeps, bool) or not isinstance(substeps, numbers.Integral) or substeps < 1:
        raise ConfigError(f"substeps = {substeps!r}: must be an integer >= 1", field="substeps")
    substeps = int(substeps)
    steps = round(t_end / dt)
    if steps < 1 or abs(steps * dt - t_end) > 1e-9 * max(1.0, t_end):
        raise ConfigError(
            f"t_end = {t_end!r} is not an integer multiple of dt = {dt!r}", field="t_end"
        )
    try:
        x = [float(v) for v in x0]
    except (TypeError, ValueError) as err:
        raise ConfigError(f"x0 = {x0!r}: must be a sequence of numbers", field="x0") from err
    if not all(math.isfinite(v) for v in x):
        raise ConfigError(f"x0 = {x0!r}: must be finite", field="x0")

    cfg = to_config()
    kb = np.asarray(cfg["kb"], dtype=np.float64)
    n = int(kb.shape[0])
    xc0 = measure(x) if measure is not None else x
    if len(xc0) != n:
        raise ConfigError(
            f"x0 gives {len(xc0)} controller coordinates, the controller has order {n}",
            field="x0",
        )
    bounds = getattr(plant, "state_bounds", None)
    if bounds is not None:
        bounds = tuple(float(b) for b in bounds)
        if len(bounds) != len(x):
            bounds = None

    count = steps + 1
    nx = len(x)
    X = np.empty((count, nx))
    XC = np.empty((count, n))
    XD = np.empty((count, 3))
    U = np.empty(count)
    V = np.empty(count)
    Z = np.empty((count, n))
    VR = np.empty((count, n))
    TH = np.empty((count, n))
    S = np.empty((count, n - 1))

    step = controller.step
    h = dt / substeps
    h2 = 0.5 * h
    h6 = h / 6.0
    violation: Violation | None = None
    use_bar = _use_progress(progress)
    bar = None
    chunk = 2000
    if use_bar:
        from tqdm import tqdm  # type: ignore[import-untyped]

        bar = tqdm(total=count, unit="sample", file=sys.stderr, leave=False, mininterval=0.5)

    done = count
    try:
        for k in range(count):
            t = k * dt
            xc = measure(x) if measure is not None else x
            xd, xd_dot, xd_ddot = reference(t)
            try:
                u = step(xc, xd, xd_dot, xd_ddot, dt)
            except FxtcError as err:
                if isinstance(err, BarrierViolation):
                    violation = Violation(t, k, err, err.index, float(err.z), float(err.kb))
                else:
                    violation = Violation(t, k, err)
                done = k
                break
            X[k] = x
            XC[k] = xc
            XD[k] = (xd, xd_dot, xd_ddot)
            U[k] = u
            Z[k] = controller.z
            VR[k] = controller.varrho
            TH[k] = controller.theta_hat
            S[k] = controller.filter_state
            v = actuate(u) if actuate is not None else u
            V[k] = v
            if bar is not None and k % chunk == 0 and k:
                bar.update(chunk)
            if k == steps:
                break
            try:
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
            except (ArithmeticError, ValueError) as err:
                # A plant blow-up (math domain error, overflow): stop, keep sample k.
                violation = Violation(
                    (k + 1) * dt,
                    k + 1,
                    NumericalError(f"plant integration failed on [{t!r}, {t + dt!r}): {err}"),
                )
                done = k + 1
                break
    finally:
        if bar is not None:
            bar.close()

    info: dict[str, Any] = {
        "mode": cfg.get("mode"),
        "substeps": substeps,
        "plant": type(plant).__name__,
    }
    for key in ("state_names", "state_units", "input_name", "input_unit"):
        val = getattr(plant, key, None)
        if val is not None:
            info[key] = list(val) if isinstance(val, tuple | list) else val
    return SimulationResult(
        t=np.arange(done, dtype=np.float64) * dt,
        x=X[:done].copy() if done < count else X,
        x_ctrl=XC[:done].copy() if done < count else XC,
        xd=XD[:done].copy() if done < count else XD,
        u=U[:done].copy() if done < count else U,
        v=V[:done].copy() if done < count else V,
        z=Z[:done].copy() if done < count else Z,
        varrho=VR[:done].copy() if done < count else VR,
        theta_hat=TH[:done].copy() if done < count else TH,
        s=S[:done].copy() if done < count else S,
        kb=kb,
        dt=dt,
        t_end=t_end,
        T0=_fault_onset(plant),
        state_bounds=bounds,
        violation=violation,
        info=info,
    )
