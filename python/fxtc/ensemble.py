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

import sys
import threading
from collections.abc import Callable, Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc import _checks, _fxtc
from fxtc._docs import shared_parameters
from fxtc.ensemble_cluster import shard
from fxtc.ensemble_compiled import compiled_spec as _compiled_spec
from fxtc.ensemble_compiled import engine_spec as _engine_spec
from fxtc.ensemble_inputs import (  # noqa: F401  # the field names are re-exported
    BASELINE_KINDS,
    BASELINE_LIST_FIELDS,
    LIST_FIELDS,
    SCALAR_FIELDS,
    check_client,
    config_of,
    effort_sample,
    memory_estimate,
    per_run,
    read_overrides,
    read_x0,
    record_every_of,
    widths,
    x0_view,
)
from fxtc.ensemble_loop import PlantView as _Plant
from fxtc.ensemble_loop import Spec as _Spec
from fxtc.ensemble_loop import run_block as _run_block
from fxtc.ensemble_table import METRIC_COLUMNS, missing_rows, warn_failures
from fxtc.errors import ConfigError
from fxtc.faults import check_runs
from fxtc.simulation import check_memory, sample_count, use_progress

__all__ = ["METRIC_COLUMNS", "EnsembleResult", "simulate_many"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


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
_read_x0 = read_x0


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
    effort_from: float = 0.0,
) -> tuple[_Spec, dict[str, FloatArray], dict[str, Any]]:
    """Check the other inputs and build the shared description of the runs (nothing runs).

    ``cfg`` comes from :func:`config_of`, ``X0`` from :func:`_read_x0` and ``grid`` (``steps,
    t_end, dt, substeps``) from :func:`fxtc.simulation.sample_count`; the other arguments
    are those of :func:`simulate_many` (which holds their defaults). ``threads`` is the
    count of :func:`fxtc._checks.thread_count`.
    """
    m, nx = X0.shape
    steps, t_end, dt, substeps = grid
    if not callable(reference):
        raise TypeError("reference must be callable t -> (xd, xd_dot, xd_ddot)")
    record_every = record_every_of(record_every)
    threads = _checks.thread_count(threads, "threads", m)
    wrapped = _Plant(plant)
    check_runs(plant, m, nx)
    flat, columns = read_overrides(overrides, cfg, m)
    onset = getattr(getattr(plant, "fault", None), "onset", None) if T0 is None else T0
    end = np.full(m, np.inf) if onset is None else per_run(onset, m, "T0")
    effort_k = effort_sample(effort_from, dt)
    compiled, noise = _engine_spec(plant, reference, _compiled_spec)
    # Validates the configuration and every override before anything runs.
    n = int(_fxtc._ControllerBank(cfg, m, flat or None, 1).order)
    bounds = getattr(plant, "state_bounds", None)
    bounds_t = None if bounds is None else tuple(float(b) for b in bounds)
    if bounds_t is not None and len(bounds_t) != nx:
        bounds_t = None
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
        widths=widths(cfg, list(flat)),
        record_every=record_every,
        bounds=bounds_t,
        stop=threading.Event(),
        compiled=compiled,
        effort_from=effort_k,
        noise=noise,
    )
    meta = {"t_end": t_end, "cfg": cfg, "substeps": substeps, "threads": threads}
    return spec, columns, meta


def _check_size(
    view: np.ndarray[Any, Any],
    cfg: Mapping[str, Any],
    grid: tuple[int, float, float, int],
    record_every: object,
    memory_limit: float | None,
    compiled: bool,
    threads: object,
    noisy: bool = False,
) -> None:
    """Check the memory estimate from the shapes, before ``x0`` is copied or broadcast.

    ``noisy``: a noisy compiled plant (9 drawn, padded and copied offsets per run and sample).
    """
    m, nx = view.shape
    order = cfg.get("order")
    n = order if isinstance(order, int) and not isinstance(order, bool) else nx
    every = record_every_of(record_every)
    copy = 0 if view.dtype == np.float64 and view.flags.c_contiguous else 8 * m * nx
    workers = len(_blocks(m, _checks.thread_count(threads, "threads", m), compiled))
    check_memory(
        memory_estimate(m, nx, n, grid[0], every, compiled, copy, workers)
        + (72.0 * m * (grid[0] + 1) if noisy else 0.0),
        f"simulate_many: M = {m} runs, record_every = {every}",
        memory_limit,
    )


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
        Worker threads (default: one per core), capped at
        :data:`fxtc._checks.THREADS_PER_CORE` per core and at ``M``. Results do not
        depend on it.
    progress : bool or None, optional
        One aggregate progress bar on stderr (default: only on a terminal).
    substeps : int, optional
        RK4 steps per sampling period.
    memory_limit : float, optional
        Largest memory estimate accepted [bytes], a number ``> 0`` (``inf``: no check);
        default :data:`fxtc.simulation.MEMORY_LIMIT` or half the available memory (the
        cgroup limit honoured). The estimate is checked from the shapes, before ``x0`` is
        copied.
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
        The metrics table (and trajectories when asked for). An error of one run's plant,
        fault, ``measure``, ``actuate`` or reference is that run's ``violation``; good runs
        have ``None``. On Ctrl-C, or when the scheduler of ``client`` is lost, the runs
        finished so far with ``complete = False``.

    Raises
    ------
    fxtc.errors.ConfigError
        Bad ``x0``, ``t_end``, ``dt``, ``substeps``, ``record_every``, ``T0``,
        ``threads``, ``memory_limit``, an override of the wrong shape or with an invalid
        value (``overrides.c1[17, 0] = -1: must be > 0``), a per-run parameter of the
        wrong length or one a user plant holds undeclared, a memory estimate above the limit,
        ``record_every`` with a ``client`` (trajectories stay local), or a ``block_size``
        below 1 with a ``client``. Nothing has run then.
    TypeError
        Complex ``x0``, overrides or ``T0``; a ``client`` that is not a dask client. Before
        anything runs.
    ValueError
        A plant callback's output of the wrong shape at the first sample (no run can use
        it); complex output is a :class:`TypeError`.

    Warns
    -----
    fxtc.errors.RunFailureWarning
        Two or more runs failed with the same error of a plant callback.
    """
    check_client(client)
    if client is not None and record_every:
        raise ConfigError(
            f"record_every = {_checks.show(record_every)}: trajectories are recorded locally "
            "only (client= runs metrics only)",
            field="record_every",
        )
    return _simulate_many(
        plant, controller, x0, t_end, dt, reference, T0=T0, overrides=overrides,
        record_every=record_every, threads=threads, progress=progress, substeps=substeps,
        memory_limit=memory_limit, client=client, block_size=block_size,
        effort_from=effort_from, warn=True,
    )  # fmt: skip


def _simulate_block(**arguments: Any) -> EnsembleResult:
    """:func:`simulate_many` of one block in a dask worker (its failures are not warned of)."""
    return _simulate_many(**arguments, warn=False)


def _simulate_many(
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
    warn: bool = True,
) -> EnsembleResult:
    """Run :func:`simulate_many`; ``warn`` says whether to warn of runs failing alike."""
    cfg = config_of(controller)
    view = x0_view(x0)
    grid = sample_count(t_end, dt, substeps)
    described, noise = _engine_spec(plant, reference, _compiled_spec)
    compiled = described is not None
    _check_size(view, cfg, grid, record_every, memory_limit, compiled, threads, noise is not None)
    spec, columns, meta = _prepare(
        plant,
        cfg,
        _read_x0(view),
        grid,
        reference,
        T0=T0,
        overrides=overrides,
        record_every=record_every,
        threads=threads,
        effort_from=effort_from,
    )
    if client is not None:
        meta["effort_from"] = effort_from
        try:
            block_size = _checks.integer(block_size, "block_size", minimum=1)
        except TypeError as err:
            raise ConfigError(str(err), field="block_size") from None
        per_task = _checks.thread_count(1 if threads is None else threads, "threads", block_size)
        meta["columns"] = columns
        result = _on_cluster(client, spec, per_task, block_size, plant, meta, T0, overrides)
    else:
        result = _run_here(spec, columns, meta, threads, progress, plant)
    if warn:
        warn_failures(result.metrics["violation"], stacklevel=3)
    return result


def _run_here(
    spec: _Spec,
    columns: dict[str, FloatArray],
    meta: dict[str, Any],
    threads: int | None,
    progress: bool | None,
    plant: Any,
) -> EnsembleResult:
    """Run the checked runs of ``spec`` on local threads."""
    m, nx = spec.x0.shape
    workers = int(meta["threads"])
    stop = spec.stop
    if spec.record_every and spec.compiled is None:
        K = spec.steps // spec.record_every + 1
        spec.records = (
            np.full((m, K, nx), np.nan),
            np.full((m, K), np.nan),
            np.full((m, K, spec.n), np.nan),
        )
    bar = _progress_bar(progress, m)
    if bar is not None:
        lock = threading.Lock()

        def tick(amount: float) -> None:
            with lock:
                bar.update(amount)

        spec.tick = tick
    # The compiled loop spreads the runs over the cores itself; the NumPy loop runs blocks
    # of runs in threads (NumPy and the bank release the GIL).
    blocks = _blocks(m, workers, spec.compiled is not None)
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
                except BaseException:
                    stop.set()  # an error no run can get past: the other blocks stop too
                    raise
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
    frame, complete = shard(
        _simulate_block,
        client,
        spec.x0,
        arguments,
        block_size=block_size,
        threads=threads or 1,
        missing=lambda lo, hi: missing_rows(spec.x0, meta["columns"], lo, hi),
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
        ok=np.array([v is None for v in frame["violation"]], dtype=bool),
        complete=complete,
        dt=spec.dt,
        t_end=meta["t_end"],
        info=info,
    )


def _blocks(m: int, workers: int, compiled: bool = False) -> list[tuple[int, int]]:
    """Split ``m`` runs into blocks for ``workers`` threads (one for the compiled loop)."""
    if compiled or workers <= 1 or m < 2 * 256:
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
    import pandas as pd  # type: ignore[import-untyped, unused-ignore]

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
            # object dtype: pandas would infer ``str`` and turn the ``None`` of good runs to NaN
            data[name] = pd.Series(vals, dtype=object)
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
        if spec.records is not None:  # every block wrote into its rows (no copy)
            x, u, z = spec.records
        elif len(parts) == 1:
            x, u, z = parts[0]["rec"]
        else:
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
