"""Many closed loops at once through :func:`fxtc.simulate_many`, and the metric definitions.

:func:`run_batch` runs ``M`` closed loops of one controller configuration on one plant
through :func:`fxtc.ensemble.simulate_many`, with per-run ``overrides``: the law
(``Controller.to_config()``) or a baseline (``{"kind": "dsc" | "blf" | "integral", ...}``,
the ``to_config()`` of :mod:`fxtc.baselines` and :class:`fxtc.claims.integral.IntegralBaseline`),
both lanes of the compiled bank. It returns a :class:`RunTable`, so every controller family
is compared on the same footing, with the sampled-data semantics of :func:`fxtc.simulate`.

Metric definitions (every controller, every study of :mod:`fxtc.claims`):

``error_after_fault``
    ``max |z_1|`` over ``t >= T0`` (the fault onset), ``z_1`` as the controller computes it
    from its measurement.
``tracking_error_after_fault``
    ``max |x_1 - xd|`` over ``t >= T0`` from the true state (differs from ``error_after_fault``
    only under measurement noise).
``error_before_fault``
    ``max |z_1|`` over ``1 s <= t < T0``.
``peak_u``
    ``max |u|`` over every sample, physical input units.
``rms_u``, ``total_variation``
    ``sqrt(mean u_k^2)`` and ``sum |u_k - u_{k-1}|`` over the samples with ``t_k >= 1 s``
    (:data:`TV_START`), so the initial transient, which ``peak_u`` measures, does not
    dominate them (the ``rms_u`` and ``tv_u`` metrics of :func:`fxtc.simulate_many`, computed
    online with ``effort_from = 1``).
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
    "RunTable",
    "effort",
    "run_batch",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: Start of the window of the total variation [s].
TV_START = 1.0

#: Baseline kinds (``config["kind"]``) and the gain fields each one needs.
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

    :data:`COLUMNS` names the columns.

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
    """Peak ``|u|``, and RMS and total variation from :data:`TV_START`, of recorded inputs.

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
        sel = np.asarray(t) >= TV_START - 1e-12
        tail = u[:, sel]
        rms = np.sqrt(np.nanmean(tail * tail, axis=1))
    d = np.abs(np.diff(tail, axis=1))
    tv = np.nansum(d, axis=1) if tail.shape[1] > 1 else np.zeros(u.shape[0])
    return peak, rms, tv


@shared_parameters
def run_batch(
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
    """Run one controller configuration ``M`` times through :func:`fxtc.ensemble.simulate_many`.

    Parameters
    ----------
    {plant/many}
    config : mapping
        The controller configuration: the law's (``Controller.to_config()``) or a
        baseline's (``{"kind": "dsc", "k": [...], "tau": [...], ...}``).
    {x0/many, horizon, reference/ensemble}
    overrides : mapping, optional
        Per-run configuration fields, as for ``simulate_many``.
    m : int, optional
        Number of runs when `x0` is one state and there are no overrides (default 1).
    T0 : float, optional
        Fault onset of the error windows; default the plant's.
    chunk : int, optional
        Runs per ``simulate_many`` call when trajectories are recorded (`keep_z1`, or a
        plant with ``noisy_measurement = True``, whose true tracking error needs the true
        states); otherwise one call runs every run, in O(M) memory.
    threads : int, optional
        Worker threads of the bank.
    {keep_z1}

    Returns
    -------
    RunTable
        The metrics of every run (the columns of :data:`COLUMNS`).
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
    # The true state is recorded only where the measured x_1 may differ from it (noise).
    truth = bool(getattr(plant, "noisy_measurement", False))
    record = keep_z1 or truth
    if _has_per_run(plant) or not record:
        chunk = total  # per-run plant parameters cannot be split here; O(M) without records
    for lo in range(0, total, chunk):
        hi = min(total, lo + chunk)
        sub = {k: v[lo:hi] for k, v in ovr.items()}
        res = simulate_many(
            plant, dict(config), np.ascontiguousarray(X0[lo:hi]), t_end, dt, reference,
            T0=T0, overrides=sub or None, record_every=int(record), threads=threads,
            progress=False, effort_from=TV_START,
        )  # fmt: skip
        met = res.metrics
        col = {k: met[k].to_numpy(dtype=np.float64) for k in _ENGINE_COLUMNS}
        if keep_z1:
            assert res.z is not None
            z1s.append(res.z[:, :, 0])
        after = col["max_abs_z1_after_fault"]
        if truth:
            after = _true_error_after(res, reference, _onset_of(plant) if T0 is None else T0)
        with np.errstate(invalid="ignore"):
            peak = np.fmax(np.abs(col["u_min"]), np.abs(col["u_max"]))
        parts.append(
            {
                "error_after_fault": col["max_abs_z1_after_fault"],
                "tracking_error_after_fault": after,
                "error_before_fault": col["max_abs_z1_1s_to_fault"],
                "peak_u": peak,
                "rms_u": col["rms_u"],
                "total_variation": np.nan_to_num(col["tv_u"], nan=0.0),
                "state_margin": col["state_margin_min"],
                "barrier_margin": col["barrier_margin_min"],
                "stopped": ~np.asarray(res.ok, dtype=bool),
            }
        )
    cols = {k: np.concatenate([p[k] for p in parts]) for k in COLUMNS}
    info: dict[str, Any] = {"dt": dt, "t_end": t_end, "T0": T0}
    if keep_z1:
        info["z1"] = np.concatenate(z1s, axis=0)
        info["t"] = res.t
    return RunTable(cols, info)


#: The metrics of :func:`fxtc.simulate_many` a :class:`RunTable` is made of.
_ENGINE_COLUMNS = (
    "max_abs_z1_after_fault",
    "max_abs_z1_1s_to_fault",
    "u_min",
    "u_max",
    "rms_u",
    "tv_u",
    "state_margin_min",
    "barrier_margin_min",
)


def _true_error_after(res: Any, reference: Callable[[float], Any], onset: float | None) -> Any:
    """``max |x_1 - xd|`` over ``t >= onset`` from the recorded true states."""
    assert res.x is not None and res.t is not None
    xd = np.array([float(np.asarray(reference(float(s))[0]).ravel()[0]) for s in res.t])
    sel = res.t >= (math.inf if onset is None else onset)
    if not sel.any():
        return np.full(len(res), np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmax(np.abs(res.x[:, sel, 0] - xd[None, sel]), axis=1)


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
