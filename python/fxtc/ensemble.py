"""Many closed-loop runs at compiled speed: :func:`simulate_many` and :class:`EnsembleResult`.

``simulate_many`` runs ``M`` independent closed loops of one plant and one controller
configuration (per-run initial states, per-run gain overrides, per-run fault parameters).
The controllers are a compiled bank (``fxtc._fxtc._ControllerBank``) stepped in one call per
sample with the GIL released; the plant is advanced for every run at once by its vectorised
right-hand side ``rhs_many(t, X, U)``. The sampled-data semantics are those of
:func:`fxtc.simulate` (see `docs/law.md` §8): zero-order hold, classical RK4, ``substeps``
RK4 steps per period; run ``i`` gives the same samples, to the last bit, as ``simulate`` of
run ``i``.

Metrics are computed online (peaks, last exit from a band, margins, total variation and
RMS of the input), so memory is O(M) unless ``record_every`` asks for trajectories. A run
that fails (barrier violation, numerical error, plant error) stops alone; the others go on.
Runs are independent, so the result does not depend on the thread count or on how the runs
are split into blocks.
"""

from __future__ import annotations

import math
import os
import sys
import threading
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc import _checks, _fxtc
from fxtc._docs import shared_parameters
from fxtc.ensemble_cluster import shard
from fxtc.ensemble_loop import PlantView as _Plant
from fxtc.ensemble_loop import Spec as _Spec
from fxtc.ensemble_loop import compiled_spec as _compiled_spec
from fxtc.ensemble_loop import engine_spec as _engine_spec
from fxtc.ensemble_loop import run_block as _run_block
from fxtc.errors import ConfigError
from fxtc.simulation import THRESHOLDS, check_memory, sample_count, use_progress

__all__ = ["METRIC_COLUMNS", "EnsembleResult", "simulate_many"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: Names of the numeric configuration fields that may be overridden per run.
SCALAR_FIELDS = ("alpha", "beta", "b")
LIST_FIELDS = ("kb", "c1", "c2", "c3", "a", "gamma", "r", "tau", "theta0")
#: The same for a baseline configuration (``{"kind": "dsc" | "blf" | "integral", ...}``).
BASELINE_LIST_FIELDS = ("k", "tau", "kb", "c", "ki")
BASELINE_KINDS = ("dsc", "blf", "integral")

#: Bytes of one run besides recorded trajectories (controller, metrics, NumPy work arrays),
#: an upper estimate used by the memory check.
_RUN_BYTES = 12_000

#: The metric columns of :attr:`EnsembleResult.metrics`, after ``run``, the ``x0_i`` and the
#: override columns.
METRIC_COLUMNS = (
    "max_abs_z1",
    "max_abs_z1_1s_to_fault",
    "max_abs_z1_after_fault",
    *(f"t_c_{thr}" for thr in THRESHOLDS),
    "u_min",
    "u_max",
    "state_margin_min",
    "barrier_margin_min",
    "violation",
    "violation_stage",
    "violation_k",
    "finite",
    "tv_u",
    "rms_u",
)


@dataclass(eq=False)
class EnsembleResult:
    """Results of :func:`simulate_many`: one metrics row per run, trajectories on request.

    Parameters
    ----------
    metrics : pandas.DataFrame
        One row per run, sorted by run index, with the columns ``run``, ``x0_1..x0_n``,
        one column per overridden entry (``c1_1``, ``alpha``, ...), ``max_abs_z1``,
        ``max_abs_z1_1s_to_fault``, ``max_abs_z1_after_fault``, ``t_c_0.05``, ``t_c_0.02``,
        ``t_c_0.01``, ``u_min``, ``u_max``, ``state_margin_min``, ``barrier_margin_min``,
        ``violation`` (``None`` or the error's text), ``violation_stage``, ``violation_k``,
        ``finite``, ``tv_u`` and ``rms_u``. The definitions are those of
        :meth:`fxtc.SimulationResult.metrics`; ``tv_u`` is ``sum |u_k - u_(k-1)|`` and
        ``rms_u`` is ``sqrt(mean u_k^2)`` over the samples ``t_k >= effort_from`` of the
        physical input; a figure over an empty window is NaN.
    ok : numpy.ndarray
        ``(M,)`` bool: the run reached ``t_end`` without an error.
    complete : bool
        ``False`` if the simulation was interrupted (Ctrl-C): runs still going then are
        marked ``"interrupted ..."`` in ``violation``.
    dt : float
        Sampling period [s].
    t_end : float
        Final time [s].
    t : numpy.ndarray or None
        ``(K,)`` times of the recorded samples (``record_every > 0``).
    x : numpy.ndarray or None
        ``(M, K, n_x)`` physical states at the recorded samples (NaN after a run stopped).
    u : numpy.ndarray or None
        ``(M, K)`` physical inputs.
    z : numpy.ndarray or None
        ``(M, K, n)`` error surfaces.
    info : dict
        Metadata (plant, mode, substeps, threads).
    """

    metrics: Any
    ok: BoolArray
    complete: bool
    dt: float
    t_end: float
    t: FloatArray | None = None
    x: FloatArray | None = None
    u: FloatArray | None = None
    z: FloatArray | None = None
    info: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.ok.shape[0])

    @property
    def done(self) -> BoolArray:
        """numpy.ndarray: ``(M,)`` bool, the run has finished (reached ``t_end`` or stopped)."""
        if self.complete:
            return np.ones(len(self), dtype=bool)
        viol = self.metrics["violation"]
        interrupted = np.array(
            [isinstance(v, str) and v.startswith("interrupted") for v in viol], dtype=bool
        )
        return np.asarray(~interrupted, dtype=bool)

    def save(self, path: str | Path) -> Path:
        """Write the metrics table as Parquet (``.parquet``, ``.pq``) or CSV (``.csv``).

        Parameters
        ----------
        path : str or pathlib.Path
            Destination; the suffix chooses the format.

        Returns
        -------
        pathlib.Path
            The path written.

        Raises
        ------
        ValueError
            For another suffix.
        """
        p = Path(path)
        suffix = p.suffix.lower()
        if suffix in (".parquet", ".pq"):
            self.metrics.to_parquet(p, index=False)
        elif suffix == ".csv":
            self.metrics.to_csv(p, index=False)
        else:
            raise ValueError(f"{p.name}: unknown suffix {p.suffix!r} (use .parquet or .csv)")
        return p


# ---------------------------------------------------------------------------------- inputs
def _config_of(controller: Any) -> dict[str, Any]:
    if isinstance(controller, Mapping):
        return dict(controller)
    to_config = getattr(controller, "to_config", None)
    if not callable(to_config):
        raise TypeError("controller must be a fxtc.Controller or a configuration dict")
    cfg = to_config()
    if not isinstance(cfg, dict):
        raise TypeError("controller.to_config() must return a dict")
    return cfg


def _read_x0(x0: object) -> FloatArray:
    try:
        arr = np.array(x0, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"x0: must be an array of numbers of shape (M, n) ({err})") from err
    if arr.ndim != 2:
        raise ConfigError(f"x0: expected shape (M, n), got {arr.shape}", field="x0")
    if arr.shape[0] == 0:
        raise ConfigError("x0: M = 0 runs; at least one is needed", field="x0")
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        i, j = (int(v) for v in bad[0])
        v = float(arr[i, j])
        raise ConfigError(f"x0[{i}, {j}] = {_checks.show(v)}: must be finite", field="x0", value=v)
    return arr


def _read_overrides(
    overrides: Mapping[str, npt.ArrayLike] | None, cfg: Mapping[str, Any], m: int
) -> tuple[dict[str, FloatArray], dict[str, FloatArray]]:
    """Per-run overrides: flat arrays for the bank and named columns for the table."""
    flat: dict[str, FloatArray] = {}
    columns: dict[str, FloatArray] = {}
    if not overrides:
        return flat, columns
    scalars, lists = _fields(cfg)
    for name, values in overrides.items():
        if name in scalars:
            width = 1
        elif name in lists:
            width = _width(cfg, name)
        else:
            raise ConfigError(
                f"overrides.{name}: not a numeric configuration field "
                f"(one of {', '.join(scalars + lists)})",
                field=str(name),
            )
        try:
            arr = np.array(values, dtype=np.float64)
        except (TypeError, ValueError) as err:
            raise ConfigError(f"overrides.{name}: must be numbers ({err})", field=name) from err
        expected = (m,) if width == 1 and name in scalars else (m, width)
        if arr.shape == (m,) and name in lists and width == 1:
            arr = arr.reshape(m, 1)
        if arr.shape != expected:
            raise ConfigError(
                f"overrides.{name}: expected shape {expected}, got {arr.shape}", field=name
            )
        flat[name] = np.ascontiguousarray(arr.reshape(-1))
        if arr.ndim == 1:
            columns[name] = arr
        else:
            for j in range(width):
                columns[f"{name}_{j + 1}"] = arr[:, j]
    return flat, columns


def _fields(cfg: Mapping[str, Any]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Return the scalar and list fields of `cfg` (the law or a baseline) to override."""
    if cfg.get("kind") in BASELINE_KINDS:
        return (), BASELINE_LIST_FIELDS
    return SCALAR_FIELDS, LIST_FIELDS


def _width(cfg: Mapping[str, Any], name: str) -> int:
    """Return the values per run of the list field `name` (a baseline's may be absent)."""
    value = cfg.get(name)
    if value is None and cfg.get("kind") in BASELINE_KINDS:
        k = cfg.get("k")
        n = len(k) if isinstance(k, Sequence) else 0
        return n - 1 if name == "tau" else n
    return len(value) if isinstance(value, Sequence) else 0


def _per_run(value: object, m: int, name: str) -> FloatArray:
    arr = np.array(value, dtype=np.float64)
    if arr.ndim == 0:
        return np.full(m, float(arr))
    if arr.shape != (m,):
        raise ConfigError(f"{name}: expected a number or shape ({m},), got {arr.shape}")
    return arr


def _effort_sample(effort_from: object, dt: float) -> int:
    """Return the first sample ``k`` with ``k dt >= effort_from`` (to a relative 1e-9)."""
    value = _checks.finite(effort_from, "effort_from")
    if not value >= 0.0:
        raise _checks.fail("effort_from", value, "must be >= 0")
    return max(0, math.ceil(value / dt - 1e-9))


def _onset(plant: Any) -> object | None:
    fault = getattr(plant, "fault", None)
    return None if fault is None else getattr(fault, "onset", None)


# ---------------------------------------------------------------------------------- public
def _prepare(
    plant: Any,
    cfg: dict[str, Any],
    X0: FloatArray,
    grid: tuple[int, float, float, int],
    reference: Callable[[float], Any],
    *,
    T0: float | npt.ArrayLike | None,
    overrides: Mapping[str, npt.ArrayLike] | None,
    record_every: int,
    threads: int | None,
    memory_limit: float | None,
    effort_from: float = 0.0,
) -> tuple[_Spec, dict[str, FloatArray], dict[str, Any]]:
    """Check the other inputs and build the shared description of the runs (nothing runs).

    ``cfg`` comes from :func:`_config_of`, ``X0`` from :func:`_read_x0` and ``grid`` (``steps,
    t_end, dt, substeps``) from :func:`fxtc.simulation.sample_count`; the other arguments
    are those of :func:`simulate_many` (which holds their defaults).
    """
    m, nx = X0.shape
    steps, t_end, dt, substeps = grid
    if not callable(reference):
        raise TypeError("reference must be callable t -> (xd, xd_dot, xd_ddot)")
    record_every = _checks.integer(record_every, "record_every", minimum=0)
    if threads is not None:
        threads = _checks.integer(threads, "threads", minimum=1)
    n = int(cfg.get("order", 0)) if isinstance(cfg.get("order"), int) else 0
    wrapped = _Plant(plant)
    flat, columns = _read_overrides(overrides, cfg, m)
    widths = {k: (1 if k in SCALAR_FIELDS else _width(cfg, k)) for k in flat}
    onset = _onset(plant) if T0 is None else T0
    end = np.full(m, np.inf) if onset is None else _per_run(onset, m, "T0")
    if np.isnan(end).any():
        raise ConfigError("T0: must not be NaN", field="T0")
    effort_k = _effort_sample(effort_from, dt)
    K = steps // record_every + 1 if record_every else 0
    record_bytes = float(m) * K * (nx + 1 + max(n, 1)) * 8.0
    compiled, noise = _engine_spec(plant, reference, _compiled_spec)
    # Measurement offsets of a noisy compiled plant: drawn, padded and copied (9 per sample).
    record_bytes += 0.0 if noise is None else float(m) * (steps + 1) * 9 * 8.0
    check_memory(
        float(m) * _RUN_BYTES + record_bytes,
        f"simulate_many: M = {m} runs, record_every = {record_every}",
        memory_limit,
    )
    # Validates the configuration and every override before anything runs.
    n = int(_fxtc._ControllerBank(cfg, m, flat or None, 1).order)
    bounds = getattr(plant, "state_bounds", None)
    bounds_t = None if bounds is None else tuple(float(b) for b in bounds)
    if bounds_t is not None and len(bounds_t) != nx:
        bounds_t = None
    stop = threading.Event()
    spec = _Spec(
        plant=wrapped,
        raw_plant=plant,
        cfg=cfg,
        x0=X0,
        n=n,
        steps=steps,
        dt=dt,
        substeps=substeps,
        reference=reference,
        end=end,
        overrides=flat,
        widths=widths,
        record_every=record_every,
        bounds=bounds_t,
        stop=stop,
        compiled=compiled,
        effort_from=effort_k,
        noise=noise,
    )
    meta = {"t_end": t_end, "cfg": cfg, "substeps": substeps}
    return spec, columns, meta


@shared_parameters
def simulate_many(
    plant: Any,
    controller: Any,
    x0: npt.ArrayLike,
    t_end: float,
    dt: float,
    reference: Callable[[float], Any],
    *,
    T0: float | npt.ArrayLike | None = None,
    overrides: Mapping[str, npt.ArrayLike] | None = None,
    record_every: int = 0,
    threads: int | None = None,
    progress: bool | None = None,
    substeps: int = 1,
    memory_limit: float | None = None,
    client: Any = None,
    block_size: int = 1024,
    effort_from: float = 0.0,
) -> EnsembleResult:
    """Run ``M`` closed loops of one plant and one controller configuration.

    With ``client`` (a ``distributed.Client``) the runs are cut into blocks of
    ``block_size``, one dask task per block (:func:`fxtc.ensemble_cluster.shard`), and each
    block runs this function inside a worker: the metrics table is the local one to the last
    bit and in run order. Every input is checked here before anything is sent.

    Parameters
    ----------
    {plant/ensemble, controller/ensemble, x0/ensemble, t_end, dt, reference/ensemble}
    T0 : float or array_like, optional
        End of the settling window (fault onset) of the metrics, scalar or ``(M,)``;
        default: the plant's fault onset.
    overrides : dict of str to array_like, optional
        Per-run values of numeric configuration fields: ``(M,)`` for ``alpha``, ``beta``,
        ``b``; ``(M, len)`` for ``kb``, ``c1``, ``c2``, ``c3``, ``a``, ``gamma``, ``r``,
        ``tau``, ``theta0``.
    record_every : int, optional
        Keep every k-th sample of ``x``, ``u`` and ``z`` (0, the default: metrics only).
    threads : int, optional
        Worker threads (default: one per core). Results do not depend on it.
    progress : bool or None, optional
        One aggregate progress bar on stderr (default: only on a terminal).
    substeps : int, optional
        RK4 steps per sampling period.
    memory_limit : float, optional
        Largest memory estimate accepted [bytes]; default
        :data:`fxtc.simulation.MEMORY_LIMIT` or half the available memory.
    client : distributed.Client, optional
        Run the blocks on this dask cluster (``threads`` is then the engine threads of each
        task, default 1); ``None`` (the default) runs here on local threads. dask is an
        optional dependency: ``pip install "fxtc[distributed]"``.
    block_size : int, optional
        Runs per dask task with ``client`` (default 1024); the table does not depend on it.
    effort_from : float, optional
        Start of the window of the ``tv_u`` and ``rms_u`` metrics [s] (default 0: every
        sample).

    Returns
    -------
    EnsembleResult
        The metrics table (and trajectories when asked for).

    Raises
    ------
    fxtc.errors.ConfigError
        Bad ``x0``, ``t_end``, ``dt``, ``substeps``, ``record_every``, ``T0``, an
        override of the wrong shape or with an invalid value (``overrides.c1[17, 0] = -1:
        must be > 0``), or a memory estimate above the limit, or ``record_every`` with a
        ``client`` (trajectories stay local), or a ``block_size`` below 1 with a
        ``client``. Nothing has run then.
    """
    if client is not None and record_every:
        raise ConfigError(
            f"record_every = {record_every!r}: trajectories are recorded locally only "
            "(client= runs metrics only)",
            field="record_every",
        )
    spec, columns, meta = _prepare(
        plant,
        _config_of(controller),
        _read_x0(x0),
        sample_count(t_end, dt, substeps),
        reference,
        T0=T0,
        overrides=overrides,
        record_every=record_every,
        threads=threads,
        memory_limit=memory_limit,
        effort_from=effort_from,
    )
    if client is not None:
        meta["effort_from"] = effort_from
        return _on_cluster(client, spec, threads, block_size, plant, meta, T0, overrides)
    m = spec.x0.shape[0]
    workers = threads or os.cpu_count() or 1
    stop = spec.stop
    bar = _progress_bar(progress, m)
    if bar is not None:
        lock = threading.Lock()

        def tick(amount: float) -> None:
            with lock:
                bar.update(amount)

        spec.tick = tick
    # The compiled loop spreads the runs over the cores itself; the NumPy loop runs blocks
    # of runs in threads (NumPy and the bank release the GIL).
    blocks = [(0, m)] if spec.compiled is not None else _blocks(m, workers)
    complete = True
    try:
        if len(blocks) == 1:
            parts = [_run_block(spec, 0, m, workers if spec.compiled is not None else 1)]
        else:
            with ThreadPoolExecutor(max_workers=len(blocks)) as pool:
                futures = [pool.submit(_run_block, spec, lo, hi, 1) for lo, hi in blocks]
                try:
                    parts = [f.result() for f in futures]
                except KeyboardInterrupt:
                    stop.set()
                    parts = [f.result() for f in futures]
                    complete = False
    finally:
        if bar is not None:
            bar.close()
    return _assemble(
        spec, parts, columns, complete, meta["t_end"], threads, plant, meta["cfg"], meta["substeps"]
    )


def _on_cluster(
    client: Any,
    spec: _Spec,
    threads: int | None,
    block_size: int,
    plant: Any,
    meta: dict[str, Any],
    T0: float | npt.ArrayLike | None,
    overrides: Mapping[str, npt.ArrayLike] | None,
) -> EnsembleResult:
    """Run the checked runs of ``spec`` on a dask cluster (metrics only)."""
    arguments = {"plant": plant, "controller": meta["cfg"], "t_end": meta["t_end"], "dt": spec.dt}
    arguments.update(reference=spec.reference, T0=T0, overrides=overrides, substeps=spec.substeps)
    arguments["effort_from"] = meta["effort_from"]
    frame = shard(
        simulate_many, client, spec.x0, arguments, block_size=block_size, threads=threads or 1
    )
    info = {
        "plant": type(plant).__name__,
        "mode": meta["cfg"].get("mode"),
        "substeps": spec.substeps,
        "threads": threads,
        "runs": int(spec.x0.shape[0]),
        "client": True,
    }
    return EnsembleResult(
        metrics=frame,
        ok=frame["violation"].isna().to_numpy(dtype=bool),
        complete=True,
        dt=spec.dt,
        t_end=meta["t_end"],
        info=info,
    )


def _blocks(m: int, workers: int) -> list[tuple[int, int]]:
    if workers <= 1 or m < 2 * 256:
        return [(0, m)]
    count = workers
    size = -(-m // count)
    return [(lo, min(m, lo + size)) for lo in range(0, m, size)]


def _progress_bar(progress: bool | None, m: int) -> Any:
    if not use_progress(progress):
        return None
    from tqdm import tqdm  # type: ignore[import-untyped]

    return tqdm(total=m, unit="run", file=sys.stderr, leave=False, mininterval=0.5)


def _assemble(
    spec: _Spec,
    parts: list[dict[str, Any]],
    columns: dict[str, FloatArray],
    complete: bool,
    t_end: float,
    threads: int | None,
    plant: Any,
    cfg: dict[str, Any],
    substeps: int,
) -> EnsembleResult:
    import pandas as pd  # type: ignore[import-untyped]

    m, nx = spec.x0.shape
    data: dict[str, Any] = {"run": np.arange(m, dtype=np.int64)}
    for j in range(nx):
        data[f"x0_{j + 1}"] = spec.x0[:, j]
    data.update(columns)
    for name in METRIC_COLUMNS:
        vals: list[Any] = []
        arrays = [p[name] for p in parts]
        if isinstance(arrays[0], np.ndarray):
            data[name] = np.concatenate(arrays)
        else:
            for a in arrays:
                vals.extend(a)
            data[name] = vals
    frame = pd.DataFrame(data)
    frame["violation_stage"] = pd.array(frame["violation_stage"], dtype="Int64")
    frame["violation_k"] = pd.array(frame["violation_k"], dtype="Int64")
    frame["violation"] = frame["violation"].astype(object)
    frame["finite"] = frame["finite"].astype(bool)
    if any(isinstance(v, str) and v.startswith("interrupted") for v in frame["violation"]):
        complete = False
    ok = np.concatenate([p["ok"] for p in parts])
    t = x = u = z = None
    if spec.record_every:
        t = np.arange(0, spec.steps + 1, spec.record_every, dtype=np.float64) * spec.dt
        x = np.concatenate([p["rec"][0] for p in parts])
        u = np.concatenate([p["rec"][1] for p in parts])
        z = np.concatenate([p["rec"][2] for p in parts])
    info = {
        "plant": type(plant).__name__,
        "mode": cfg.get("mode"),
        "substeps": substeps,
        "threads": threads,
        "runs": m,
    }
    return EnsembleResult(
        metrics=frame,
        ok=ok,
        complete=complete,
        dt=spec.dt,
        t_end=t_end,
        t=t,
        x=x,
        u=u,
        z=z,
        info=info,
    )
