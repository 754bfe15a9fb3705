"""Runs from many initial states: sampling, one run's classification, parallel workers.

A start is classified as:

* ``"inadmissible"``: the controller refused the very first sample (for the barrier law:
  ``|z_i(0)| >= kb_i``, typically ``z_2(0) = x_2(0) - varrho_1(0)``, since ``s_2(0) =
  varrho_1(0)``); the law is undefined there;
* ``"violated"``: the first sample was accepted but the run was stopped later (a barrier
  was jumped between two samples, or another controller or plant error); the time is
  recorded;
* ``"admissible"``: the run reached ``t_end``. Its settling time ``t_c`` is the first
  sample time after which ``|z_1| < threshold`` holds until ``t_end`` (``NaN`` if the last
  sample is outside the band).

Runs are independent and can be spread over worker processes (``jobs``); the factories and
the reference must then be picklable (module-level functions, classes,
:func:`functools.partial` of them, :class:`fxtc.Sine`).
"""

from __future__ import annotations

import math
import multiprocessing
import signal
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc import _checks
from fxtc._docs import shared_parameters
from fxtc.errors import ConfigError, FxtcWarning, InputError
from fxtc.plants import plant_measure
from fxtc.references import Reference, default_reference
from fxtc.simulation import convergence_time, simulate

__all__ = [
    "ADMISSIBLE",
    "EARLY_WINDOW",
    "INADMISSIBLE",
    "STATUSES",
    "VIOLATED",
    "Factory",
    "Reference",
    "StartOutcome",
    "estimate_nbar",
    "sample_box",
    "simulate_start",
    "simulate_starts",
    "worker_pool",
]

FloatArray = npt.NDArray[np.float64]
Factory = Callable[[], Any]

#: The first sample was refused: the law is undefined at this initial state.
INADMISSIBLE = "inadmissible"
#: Accepted at first, stopped later by a controller (or plant) error.
VIOLATED = "violated"
#: Ran to the end.
ADMISSIBLE = "admissible"
#: The three classes, in this order.
STATUSES = (INADMISSIBLE, VIOLATED, ADMISSIBLE)

#: A violation at or before this time [s] counts as "within the first 10 ms".
EARLY_WINDOW = 0.01


def _ignore_interrupts() -> None:
    """Worker initializer: Ctrl-C is for the parent process to handle."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def worker_pool(workers: int) -> ProcessPoolExecutor:
    """Return a pool of ``workers`` spawned processes that leave Ctrl-C to the parent.

    Parameters
    ----------
    workers : int
        Number of worker processes.

    Returns
    -------
    concurrent.futures.ProcessPoolExecutor
        The pool. On ``KeyboardInterrupt`` the caller cancels what has not started
        (``pool.shutdown(wait=False, cancel_futures=True)``); the workers print nothing.
    """
    ctx = multiprocessing.get_context("spawn")
    return ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_ignore_interrupts)


def check_jobs(jobs: int | None) -> int:
    """Return the number of worker processes (``None``: 1)."""
    return 1 if jobs is None else _checks.integer(jobs, "jobs", minimum=1)


def nan_to_none(v: float) -> float | None:
    """Return ``None`` for a non-finite number, else the float."""
    return None if not math.isfinite(v) else float(v)


# ---------------------------------------------------------------------------- sampling
def sample_box(n_samples: int, box: Sequence[tuple[float, float]], seed: int = 0) -> FloatArray:
    """Draw initial states uniformly from an axis-aligned box.

    Parameters
    ----------
    n_samples : int
        Number of states ``>= 1``.
    box : sequence of (float, float)
        ``(low, high)`` of each state coordinate (physical units), ``low < high``.
    seed : int, optional
        Seed of :func:`numpy.random.default_rng`.

    Returns
    -------
    numpy.ndarray
        ``(n_samples, len(box))`` states.

    Raises
    ------
    fxtc.errors.ConfigError
        An empty box, ``low >= high`` or ``n_samples < 1``.
    """
    n_samples = _checks.integer(n_samples, "n_samples", minimum=1)
    try:
        b = np.asarray(box, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"box = {box!r}: expected (low, high) pairs", field="box") from err
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] < 1:
        raise ConfigError(f"box = {box!r}: expected (low, high) pairs", field="box")
    if not (np.isfinite(b).all() and (b[:, 0] < b[:, 1]).all()):
        raise ConfigError(f"box = {box!r}: need finite low < high", field="box")
    rng = np.random.default_rng(seed)
    return rng.uniform(b[:, 0], b[:, 1], size=(n_samples, b.shape[0]))


def estimate_nbar(varrho: npt.ArrayLike, dt: float) -> FloatArray:
    """Estimate ``Nbar_j = sup_t |d varrho_{j-1}/dt|`` (``j = 2..n``) by finite differences.

    Parameters
    ----------
    varrho : array_like
        ``(K, n)`` virtual controls of one run (:attr:`fxtc.SimulationResult.varrho`).
    dt : float
        Sampling period [s].

    Returns
    -------
    numpy.ndarray
        ``(n - 1,)`` maxima of ``|varrho[k+1, j] - varrho[k, j]| / dt`` over ``k`` for
        ``j = 0 .. n-2`` (zeros if the run has fewer than two samples).

    Raises
    ------
    fxtc.errors.InputError
        If `varrho` is not 2-D.

    Notes
    -----
    For ``alpha < 1`` the term ``|z_1|^alpha`` has an infinite slope at ``z_1 = 0``, so the
    continuous-time supremum is infinite whenever ``z_1`` crosses zero with a nonzero
    velocity; the sampled estimate then grows like ``dt^(alpha - 1)`` as ``dt -> 0``.
    """
    v = np.asarray(varrho, dtype=np.float64)
    if v.ndim != 2:
        raise InputError(f"varrho must be 2-D (K, n), got shape {v.shape}", argument="varrho")
    n = v.shape[1]
    if v.shape[0] < 2 or n < 2:
        return np.zeros(max(n - 1, 0))
    out: FloatArray = np.max(np.abs(np.diff(v[:, : n - 1], axis=0)), axis=0) / float(dt)
    return out


# ---------------------------------------------------------------------------- one start
@dataclass(frozen=True)
class StartOutcome:
    """What happened from one initial state.

    Parameters
    ----------
    x0 : tuple of float
        Initial physical state.
    z1_0 : float
        Initial tracking error ``z_1(0) = x_1(0) - xd(0)`` (controller coordinates).
    status : str
        ``"inadmissible"``, ``"violated"`` or ``"admissible"``.
    error_kind : str or None
        Class name of the error that stopped the run (``None`` if it completed).
    violation_index : int or None
        1-based barrier index of a :class:`~fxtc.errors.BarrierViolation`.
    violation_time : float or None
        Sample time of the error [s].
    settling_time : float or None
        Admissible runs: first time after which ``|z_1| < threshold`` holds until
        ``t_end`` (``None`` if never, or if the run did not complete).
    max_abs_x : tuple of float or None
        ``max_t |x_i(t)|`` over the recorded samples (``None`` if none was recorded).
    state_exceeded : bool
        A state bound ``|x_i| < kc_i`` of the plant was reached on a recorded sample.
    nbar : tuple of float or None
        ``sup |varrho_{j-1}_dot|`` (``j = 2..n``) by finite differences over the recorded
        samples (``None`` if fewer than two).
    """

    x0: tuple[float, ...]
    z1_0: float
    status: str
    error_kind: str | None = None
    violation_index: int | None = None
    violation_time: float | None = None
    settling_time: float | None = None
    max_abs_x: tuple[float, ...] | None = None
    state_exceeded: bool = False
    nbar: tuple[float, ...] | None = None

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-serialisable dict (non-finite numbers as ``None``).

        Returns
        -------
        dict
            The fields by name.
        """
        return {
            "x0": list(self.x0),
            "z1_0": self.z1_0,
            "status": self.status,
            "error_kind": self.error_kind,
            "violation_index": self.violation_index,
            "violation_time": self.violation_time,
            "settling_time": self.settling_time,
            "max_abs_x": None
            if self.max_abs_x is None
            else [nan_to_none(v) for v in self.max_abs_x],
            "state_exceeded": self.state_exceeded,
            "nbar": None if self.nbar is None else [nan_to_none(v) for v in self.nbar],
        }


@shared_parameters
def simulate_start(
    controller_factory: Factory,
    plant_factory: Factory,
    x0: Sequence[float],
    t_end: float,
    dt: float,
    threshold: float = 0.05,
    reference: Reference | None = None,
) -> StartOutcome:
    """Run one closed loop from ``x0`` and classify it.

    Parameters
    ----------
    {controller_factory, plant_factory}
    {x0, t_end, dt, threshold, reference/default}

    Returns
    -------
    StartOutcome
        The classification and the figures of the run.

    Raises
    ------
    fxtc.errors.ConfigError
        Invalid ``t_end``, ``dt``, ``threshold`` or ``x0``.
    """
    threshold = _checks.positive(threshold, "threshold")
    ref = default_reference(reference)
    plant = plant_factory()
    ctrl = controller_factory()
    with warnings.catch_warnings():
        # An inadmissible start is an outcome here (classified below), not a surprise.
        warnings.simplefilter("ignore", FxtcWarning)
        res = simulate(plant, ctrl, x0, t_end, dt, ref, progress=False)
    measure = plant_measure(plant)
    xs = [float(v) for v in x0]
    xc = measure(xs) if measure is not None else xs
    z1_0 = float(xc[0]) - float(ref(0.0)[0])
    viol = res.violation
    if viol is None:
        status = ADMISSIBLE
    elif viol.k == 0:
        status = INADMISSIBLE
    else:
        status = VIOLATED
    max_abs_x: tuple[float, ...] | None = None
    exceeded = False
    if len(res):
        peak = np.max(np.abs(res.x), axis=0)
        max_abs_x = tuple(float(v) for v in peak)
        bounds = res.state_bounds
        if bounds is not None:
            exceeded = bool(any(not (p < b) for p, b in zip(peak, bounds, strict=True)))
    settling = None
    if status == ADMISSIBLE:
        settling = convergence_time(res.t, res.z[:, 0], threshold)
    nbar = None
    if len(res) >= 2:
        nbar = tuple(float(v) for v in estimate_nbar(res.varrho, res.dt))
    return StartOutcome(
        x0=tuple(xs),
        z1_0=z1_0,
        status=status,
        error_kind=None if viol is None else viol.kind,
        violation_index=None if viol is None else viol.index,
        violation_time=None if viol is None else float(viol.time),
        settling_time=settling,
        max_abs_x=max_abs_x,
        state_exceeded=exceeded,
        nbar=nbar,
    )


@shared_parameters
def simulate_starts(
    controller_factory: Factory,
    plant_factory: Factory,
    starts: Sequence[Sequence[float]],
    t_end: float,
    dt: float,
    threshold: float = 0.05,
    reference: Reference | None = None,
) -> list[StartOutcome]:
    """Run :func:`simulate_start` for each start in turn (the unit of work of a worker).

    Parameters
    ----------
    {controller_factory, plant_factory}
    starts : sequence of sequence of float
        Initial physical states.
    {t_end, dt, threshold, reference/default}

    Returns
    -------
    list of StartOutcome
        One per start, in order.
    """
    return [
        simulate_start(controller_factory, plant_factory, x0, t_end, dt, threshold, reference)
        for x0 in starts
    ]


def run_parallel(
    controller_factory: Factory,
    plant_factory: Factory,
    starts: Sequence[Sequence[float]],
    t_end: float,
    dt: float,
    threshold: float,
    reference: Reference | None,
    jobs: int,
) -> list[StartOutcome]:
    """Run the starts serially or in ``jobs`` worker processes (order preserved).

    Parameters
    ----------
    controller_factory, plant_factory : callable
        As for :func:`simulate_start`.
    starts : sequence of sequence of float
        Initial physical states.
    t_end, dt, threshold : float
        As for :func:`simulate_start`.
    reference : callable or None
        The reference.
    jobs : int
        Worker processes (1: this process).

    Returns
    -------
    list of StartOutcome
        One per start, in order.
    """
    starts = [list(map(float, s)) for s in starts]
    if jobs == 1 or len(starts) <= 1:
        return simulate_starts(
            controller_factory, plant_factory, starts, t_end, dt, threshold, reference
        )
    chunks = [starts[i::jobs] for i in range(jobs)]
    args = (controller_factory, plant_factory)
    with worker_pool(jobs) as pool:
        futures = [
            pool.submit(simulate_starts, *args, chunk, t_end, dt, threshold, reference)
            for chunk in chunks
        ]
        try:
            parts = [f.result() for f in futures]
        except KeyboardInterrupt:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
    out: list[StartOutcome] = [None] * len(starts)  # type: ignore[list-item]
    for j, part in enumerate(parts):
        for m, outcome in enumerate(part):
            out[j + m * jobs] = outcome
    return out


def as_array(values: Sequence[float | None]) -> FloatArray:
    """Return the values as a float array, ``None`` as ``NaN``."""
    return np.array([math.nan if v is None else float(v) for v in values], dtype=np.float64)


def as_rows(values: Sequence[Sequence[float] | None], width: int) -> FloatArray:
    """Return ``(len(values), width)`` rows, ``NaN`` where a row is ``None`` or short."""
    out = np.full((len(values), width), math.nan)
    for k, v in enumerate(values):
        if v is not None:
            out[k, : len(v)] = v
    return out
