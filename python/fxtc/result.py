"""Recorded closed-loop runs: :class:`SimulationResult`, :class:`Violation` and the metrics.

:meth:`SimulationResult.metrics` computes the figures of `docs/law.md` §14:

* ``t_c[thr]`` for ``thr`` in 0.05, 0.02, 0.01: the first sample time after which
  ``|z_1| < thr`` holds until the fault onset ``T0`` (``None`` if never);
* ``max_abs_z1`` (whole run), ``max_abs_z1_1s_to_fault`` (on ``[1, T0)``),
  ``max_abs_z1_after_fault`` (on ``[T0, t_end]``);
* ``u_min``, ``u_max``: range of the physical input;
* ``state_margin``: ``kc_i - max |x_i|`` per state (physical units);
* ``barrier_margin``: ``min_t (kb_i - |z_i|)`` per stage;
* ``violation``: the run was stopped by an error or a state constraint was exceeded;
* ``finite``: every recorded signal is finite and no numerical error stopped the run.

:func:`fxtc.simulate_many` computes the same figures online, run by run.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc import errors
from fxtc.errors import BarrierViolation, FxtcError, InputError, NumericalError

__all__ = [
    "THRESHOLDS",
    "SimulationResult",
    "Violation",
    "convergence_time",
    "load_npz",
    "max_abs_in_window",
]

FloatArray = npt.NDArray[np.float64]

#: Thresholds of the convergence time ``t_c`` (see `docs/law.md` §11 item 25).
THRESHOLDS = (0.05, 0.02, 0.01)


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
        """Compute the performance figures of `docs/law.md` §14.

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


#: Read a result written by :meth:`SimulationResult.save_npz` (:meth:`SimulationResult.load_npz`).
load_npz = SimulationResult.load_npz
