"""Analysis over initial states: Monte Carlo settling times and the fixed-time property.

:func:`monte_carlo_settling`
    Draws ``x(0)`` uniformly from a box and classifies each start:

    * ``"inadmissible"``: the controller refused the very first sample (for the barrier
      law: ``|z_i(0)| >= kb_i``, typically ``z_2(0) = x_2(0) - varrho_1(0)``, since
      ``s_2(0) = varrho_1(0)``); the law is undefined there;
    * ``"violated"``: the first sample was accepted but the run was stopped later (a
      barrier was jumped between two samples, or another controller or plant error); the
      time is recorded;
    * ``"admissible"``: the run reached ``t_end``. Its settling time ``t_c`` is the first
      sample time after which ``|z_1| < threshold`` holds until ``t_end`` (``NaN`` if the
      last sample is outside the band); ``max |x_i|`` and whether a state bound of the
      plant was reached are recorded too.

:func:`fixed_time_check`
    Tests what "fixed time" claims: a settling time bounded *uniformly* in the initial
    state. Starts are placed at increasing distance from the reference, ``z_1(0) = +-rho
    kb_1`` for ``rho`` toward 1, on the surfaces ``z_i(0) = offset kb_i`` (``i >= 2``,
    built by :func:`surface_start`, so every start passes the first sample). The observed
    settling times are compared with the guaranteed bound ``T_max`` of the analysis
    (:meth:`fxtc.Controller.fixed_time_bound`, fed with ``Nbar = sup |varrho_{j-1}_dot|``
    estimated from the runs by finite differences) and with the paper's printed form
    ``t_max_paper``.

Runs are independent and can be spread over worker processes (``jobs``); the factories and
the reference must then be picklable (module-level functions, classes,
:func:`functools.partial` of them, :class:`fxtc.Sine`).
"""

from __future__ import annotations

import math
import multiprocessing
import warnings
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from fxtc.errors import BarrierViolation, ConfigError, FxtcError, FxtcWarning, InputError
from fxtc.plants import plant_measure
from fxtc.simulation import Sine, convergence_time, simulate

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "ADMISSIBLE",
    "DEFAULT_LEVELS",
    "INADMISSIBLE",
    "STATUSES",
    "VIOLATED",
    "FixedTimeResult",
    "MonteCarloResult",
    "StartOutcome",
    "check_identity_coordinates",
    "estimate_nbar",
    "fixed_time_check",
    "fixed_time_starts",
    "monte_carlo_settling",
    "plot_fixed_time",
    "sample_box",
    "simulate_start",
    "simulate_starts",
    "surface_start",
]

FloatArray = npt.NDArray[np.float64]
Reference = Callable[[float], tuple[float, float, float]]
Factory = Callable[[], Any]

#: The first sample was refused: the law is undefined at this initial state.
INADMISSIBLE = "inadmissible"
#: Accepted at first, stopped later by a controller (or plant) error.
VIOLATED = "violated"
#: Ran to the end.
ADMISSIBLE = "admissible"
#: The three classes, in this order.
STATUSES = (INADMISSIBLE, VIOLATED, ADMISSIBLE)

#: Default distances ``rho = |z_1(0)|/kb_1`` of :func:`fixed_time_check`.
DEFAULT_LEVELS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99)

#: A violation at or before this time [s] counts as "within the first 10 ms".
EARLY_WINDOW = 0.01


def _default_reference(reference: Reference | None) -> Reference:
    return Sine(0.5, 1.0) if reference is None else reference


def _positive(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
        raise ConfigError(f"{name} = {value!r}: must be a real number", field=name, value=value)
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ConfigError(f"{name} = {v!r}: must be finite and > 0", field=name, value=v)
    return v


def _jobs(jobs: int | None) -> int:
    if jobs is None:
        return 1
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ConfigError(f"jobs = {jobs!r}: must be an integer >= 1", field="jobs", value=jobs)
    return jobs


def _nan_to_none(v: float) -> float | None:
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
    if isinstance(n_samples, bool) or not isinstance(n_samples, int) or n_samples < 1:
        raise ConfigError(f"n_samples = {n_samples!r}: must be an integer >= 1", field="n_samples")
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
            else [_nan_to_none(v) for v in self.max_abs_x],
            "state_exceeded": self.state_exceeded,
            "nbar": None if self.nbar is None else [_nan_to_none(v) for v in self.nbar],
        }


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
    controller_factory : callable
        ``controller_factory()`` returns a fresh controller (e.g.
        ``functools.partial(fxtc.presets.example_a, "paper")``).
    plant_factory : callable
        ``plant_factory()`` returns a plant (e.g. :class:`fxtc.plants.ExampleA`).
    x0 : sequence of float
        Initial physical state.
    t_end : float
        Final time [s], an integer multiple of ``dt``.
    dt : float
        Sampling period [s].
    threshold : float, optional
        Band of the settling time (default 0.05).
    reference : callable, optional
        ``reference(t) -> (xd, xd_dot, xd_ddot)``; default ``Sine(0.5, 1.0)`` (Example A).

    Returns
    -------
    StartOutcome
        The classification and the figures of the run.

    Raises
    ------
    fxtc.errors.ConfigError
        Invalid ``t_end``, ``dt``, ``threshold`` or ``x0``.
    """
    threshold = _positive(threshold, "threshold")
    ref = _default_reference(reference)
    plant = plant_factory()
    ctrl = controller_factory()
    with warnings.catch_warnings():
        # An inadmissible start is an outcome here (classified below), not a warning.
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
    controller_factory : callable
        Returns a fresh controller.
    plant_factory : callable
        Returns a plant.
    starts : sequence of sequence of float
        Initial physical states.
    t_end : float
        Final time [s].
    dt : float
        Sampling period [s].
    threshold : float, optional
        Band of the settling time.
    reference : callable, optional
        Reference; default ``Sine(0.5, 1.0)``.

    Returns
    -------
    list of StartOutcome
        One per start, in order.
    """
    return [
        simulate_start(controller_factory, plant_factory, x0, t_end, dt, threshold, reference)
        for x0 in starts
    ]


def _run_parallel(
    controller_factory: Factory,
    plant_factory: Factory,
    starts: Sequence[Sequence[float]],
    t_end: float,
    dt: float,
    threshold: float,
    reference: Reference | None,
    jobs: int,
) -> list[StartOutcome]:
    """Run the starts serially or in ``jobs`` worker processes (order preserved)."""
    starts = [list(map(float, s)) for s in starts]
    if jobs == 1 or len(starts) <= 1:
        return simulate_starts(
            controller_factory, plant_factory, starts, t_end, dt, threshold, reference
        )
    chunks = [starts[i::jobs] for i in range(jobs)]
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
        futures = [
            pool.submit(
                simulate_starts,
                controller_factory,
                plant_factory,
                chunk,
                t_end,
                dt,
                threshold,
                reference,
            )
            for chunk in chunks
        ]
        parts = [f.result() for f in futures]
    out: list[StartOutcome] = [None] * len(starts)  # type: ignore[list-item]
    for j, part in enumerate(parts):
        for m, outcome in enumerate(part):
            out[j + m * jobs] = outcome
    return out


def _array(values: Sequence[float | None]) -> FloatArray:
    return np.array([math.nan if v is None else float(v) for v in values], dtype=np.float64)


def _rows(values: Sequence[Sequence[float] | None], width: int) -> FloatArray:
    out = np.full((len(values), width), math.nan)
    for k, v in enumerate(values):
        if v is not None:
            out[k, : len(v)] = v
    return out


# ---------------------------------------------------------------------------- Monte Carlo
@dataclass(eq=False)
class MonteCarloResult:
    """Outcome of :func:`monte_carlo_settling`; row ``k`` belongs to start ``x0[k]``.

    Parameters
    ----------
    x0 : numpy.ndarray
        ``(N, n_x)`` initial physical states.
    z1_0 : numpy.ndarray
        ``(N,)`` initial tracking errors.
    status : numpy.ndarray
        ``(N,)`` strings ``"inadmissible"``, ``"violated"``, ``"admissible"``.
    error_kind : list of (str or None)
        Class name of the stopping error of each start.
    violation_index : numpy.ndarray
        ``(N,)`` 1-based barrier index of a barrier violation, 0 otherwise.
    violation_time : numpy.ndarray
        ``(N,)`` time of the stopping error [s], ``NaN`` if none.
    settling_time : numpy.ndarray
        ``(N,)`` settling time of admissible runs [s], ``NaN`` otherwise or if never.
    max_abs_x : numpy.ndarray
        ``(N, n_x)`` ``max |x_i|`` over the recorded samples, ``NaN`` if none.
    state_exceeded : numpy.ndarray
        ``(N,)`` bool: a state bound was reached.
    nbar : numpy.ndarray
        ``(N, n-1)`` finite-difference ``sup |varrho_{j-1}_dot|``, ``NaN`` if unknown.
    threshold : float
        Band of the settling time.
    t_end : float
        Length of each run [s].
    dt : float
        Sampling period [s].
    info : dict
        Metadata (``box``, ``seed``, ``state_bounds``, labels).
    """

    x0: FloatArray
    z1_0: FloatArray
    status: npt.NDArray[np.str_]
    error_kind: list[str | None]
    violation_index: npt.NDArray[np.int64]
    violation_time: FloatArray
    settling_time: FloatArray
    max_abs_x: FloatArray
    state_exceeded: npt.NDArray[np.bool_]
    nbar: FloatArray
    threshold: float
    t_end: float
    dt: float
    info: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_outcomes(
        cls,
        outcomes: Sequence[StartOutcome],
        threshold: float,
        t_end: float,
        dt: float,
        info: Mapping[str, Any] | None = None,
    ) -> MonteCarloResult:
        """Collect per-start outcomes into arrays.

        Parameters
        ----------
        outcomes : sequence of StartOutcome
            One per start (at least one).
        threshold : float
            Band of the settling time.
        t_end : float
            Length of each run [s].
        dt : float
            Sampling period [s].
        info : Mapping, optional
            Metadata to store.

        Returns
        -------
        MonteCarloResult
            The collected result.
        """
        if not outcomes:
            raise ConfigError("no outcomes to collect", field="n_samples")
        nx = len(outcomes[0].x0)
        nn = max((len(o.nbar) for o in outcomes if o.nbar is not None), default=0)
        return cls(
            x0=np.array([o.x0 for o in outcomes], dtype=np.float64),
            z1_0=np.array([o.z1_0 for o in outcomes], dtype=np.float64),
            status=np.array([o.status for o in outcomes], dtype=np.str_),
            error_kind=[o.error_kind for o in outcomes],
            violation_index=np.array([o.violation_index or 0 for o in outcomes], dtype=np.int64),
            violation_time=_array([o.violation_time for o in outcomes]),
            settling_time=_array([o.settling_time for o in outcomes]),
            max_abs_x=_rows([o.max_abs_x for o in outcomes], nx),
            state_exceeded=np.array([o.state_exceeded for o in outcomes], dtype=np.bool_),
            nbar=_rows([o.nbar for o in outcomes], nn),
            threshold=float(threshold),
            t_end=float(t_end),
            dt=float(dt),
            info=dict(info or {}),
        )

    def __len__(self) -> int:
        return int(self.status.shape[0])

    def mask(self, status: str) -> npt.NDArray[np.bool_]:
        """Return the boolean mask of the starts with the given status.

        Parameters
        ----------
        status : {"inadmissible", "violated", "admissible"}
            The class.

        Returns
        -------
        numpy.ndarray
            ``(N,)`` bool.

        Raises
        ------
        fxtc.errors.ConfigError
            For an unknown status.
        """
        if status not in STATUSES:
            raise ConfigError(f"status = {status!r}: expected one of {STATUSES}", field="status")
        return np.asarray(self.status == status)

    def summary(self) -> dict[str, Any]:
        """Return the fractions and the settling-time statistics.

        Returns
        -------
        dict
            ``n_samples``; ``n_`` and ``fraction_`` of ``inadmissible``, ``violated``,
            ``admissible`` (of all samples); ``n_violated_within_10ms``;
            ``violation_index_counts`` (barrier index -> count over violated runs); over the
            admissible runs: ``n_settled``, ``settling_time_max``, ``settling_time_median``,
            ``settling_time_p95`` (``None`` if no run settled), ``fraction_state_exceeded``
            and ``fraction_state_exceeded_by_state`` (``None`` if none is admissible),
            ``max_abs_x`` (per state), ``nbar`` (per filter, max over admissible runs); and
            ``threshold``, ``t_end``, ``dt`` and the metadata of :attr:`info`.
        """
        n = len(self)
        inad, viol, ok = (self.mask(s) for s in STATUSES)
        n_ok = int(ok.sum())
        tc = self.settling_time[ok]
        tc = tc[np.isfinite(tc)]
        vtime = self.violation_time[viol]
        counts: dict[str, int] = {}
        for idx in self.violation_index[viol]:
            key = str(int(idx)) if idx else "other"
            counts[key] = counts.get(key, 0) + 1

        def stat(fn: Callable[[FloatArray], Any]) -> float | None:
            return float(fn(tc)) if tc.size else None

        exceeded_by_state: list[float] | None = None
        if n_ok:
            bounds = self.info.get("state_bounds")
            if bounds is not None:
                peaks = self.max_abs_x[ok]
                exceeded_by_state = [
                    float(np.mean(~(peaks[:, i] < b))) for i, b in enumerate(bounds)
                ]
        return {
            "n_samples": n,
            "n_inadmissible": int(inad.sum()),
            "n_violated": int(viol.sum()),
            "n_admissible": n_ok,
            "fraction_inadmissible": float(inad.mean()),
            "fraction_violated": float(viol.mean()),
            "fraction_admissible": float(ok.mean()),
            "n_violated_within_10ms": int(np.sum(vtime <= EARLY_WINDOW + 1e-12)),
            "violation_index_counts": counts,
            "n_settled": int(tc.size),
            "settling_time_max": stat(np.max),
            "settling_time_median": stat(np.median),
            "settling_time_p95": stat(lambda a: np.percentile(a, 95.0)),
            "fraction_state_exceeded": float(self.state_exceeded[ok].mean()) if n_ok else None,
            "fraction_state_exceeded_by_state": exceeded_by_state,
            "max_abs_x": ([float(v) for v in np.max(self.max_abs_x[ok], axis=0)] if n_ok else None),
            "nbar": (
                [float(v) for v in np.max(self.nbar[ok], axis=0)]
                if n_ok and self.nbar.shape[1]
                else None
            ),
            "threshold": self.threshold,
            "t_end": self.t_end,
            "dt": self.dt,
            **{k: v for k, v in self.info.items() if k not in ("state_bounds",)},
            "state_bounds": self.info.get("state_bounds"),
        }


def monte_carlo_settling(
    controller_factory: Factory,
    plant_factory: Factory,
    n_samples: int,
    box: Sequence[tuple[float, float]],
    t_end: float,
    dt: float,
    threshold: float = 0.05,
    seed: int = 0,
    reference: Reference | None = None,
    jobs: int | None = None,
) -> MonteCarloResult:
    """Monte Carlo over initial states: admissibility, barrier hits and settling times.

    Parameters
    ----------
    controller_factory : callable
        Returns a fresh controller, e.g. ``functools.partial(fxtc.presets.example_a,
        "compensated")``.
    plant_factory : callable
        Returns a plant, e.g. :class:`fxtc.plants.ExampleA` (no fault: the default of
        the paper's plants).
    n_samples : int
        Number of initial states.
    box : sequence of (float, float)
        ``(low, high)`` per physical state; Example A: ``[(-0.6, 0.6), (-1, 1)]``.
    t_end : float
        Length of each run [s] (an integer multiple of ``dt``).
    dt : float
        Sampling period [s].
    threshold : float, optional
        Band of the settling time (default 0.05).
    seed : int, optional
        Seed of the sampler (default 0).
    reference : callable, optional
        ``reference(t) -> (xd, xd_dot, xd_ddot)``; default ``Sine(0.5, 1.0)``.
    jobs : int, optional
        Worker processes (default 1: this process).

    Returns
    -------
    MonteCarloResult
        Per-start arrays and :meth:`~MonteCarloResult.summary`.

    Raises
    ------
    fxtc.errors.ConfigError
        Invalid ``n_samples``, ``box``, ``t_end``, ``dt``, ``threshold`` or ``jobs``.
    """
    threshold = _positive(threshold, "threshold")
    t_end = _positive(t_end, "t_end")
    dt = _positive(dt, "dt")
    starts = sample_box(n_samples, box, seed)
    outcomes = _run_parallel(
        controller_factory,
        plant_factory,
        starts.tolist(),
        t_end,
        dt,
        threshold,
        reference,
        _jobs(jobs),
    )
    bounds = getattr(plant_factory(), "state_bounds", None)
    info = {
        "box": [list(map(float, b)) for b in box],
        "seed": int(seed),
        "state_bounds": None if bounds is None else [float(b) for b in bounds],
    }
    return MonteCarloResult.from_outcomes(outcomes, threshold, t_end, dt, info)


# ---------------------------------------------------------------------------- fixed time
def surface_start(
    controller: Any,
    z1_0: float,
    reference: Reference | None = None,
    offsets: Sequence[float] | float = 0.0,
    dt: float = 1e-3,
) -> list[float]:
    """Build an initial state (controller coordinates) with a given ``z_1(0)``.

    ``x_1(0) = xd(0) + z1_0`` and, for ``i >= 2``, ``x_i(0) = varrho_{i-1}(0) + offset_i
    kb_i``, so that ``z_i(0) = offset_i kb_i`` (the filters start at ``s_i(0) =
    varrho_{i-1}(0)``). ``varrho_{i-1}(0)`` is obtained by probing the controller: one
    :meth:`step` is tried and the controller is reset afterwards; if the probe is refused at
    step ``i`` the value follows from the reported ``z_i`` of the
    :class:`~fxtc.errors.BarrierViolation`.

    Parameters
    ----------
    controller : object
        A controller (reset before and after use).
    z1_0 : float
        The initial tracking error.
    reference : callable, optional
        Reference; default ``Sine(0.5, 1.0)``.
    offsets : float or sequence of float, optional
        ``offset_i`` for ``i = 2..n`` (one number for all), ``|offset_i| < 1``.
    dt : float, optional
        Sampling period passed to the probe (it does not change ``varrho(0)``).

    Returns
    -------
    list of float
        ``n`` numbers. If ``|z1_0| >= kb_1`` (or an earlier step refuses the probe) the
        remaining coordinates are left at 0 and the start is inadmissible.
    """
    ref = _default_reference(reference)
    kb = [float(v) for v in controller.to_config()["kb"]]
    n = len(kb)
    if isinstance(offsets, int | float):
        offs = [float(offsets)] * (n - 1)
    else:
        offs = [float(v) for v in offsets]
        if len(offs) != n - 1:
            raise ConfigError(f"offsets: expected {n - 1} numbers, got {len(offs)}", "offsets")
    xd, xd_dot, xd_ddot = ref(0.0)
    x = [float(xd) + float(z1_0)] + [0.0] * (n - 1)
    for i in range(1, n):
        value = _probe_varrho(controller, x, i, (xd, xd_dot, xd_ddot), dt)
        if value is None:
            break
        x[i] = value + offs[i - 1] * kb[i]
    controller.reset()
    return x


def _probe_varrho(
    controller: Any, x: list[float], i: int, ref: tuple[float, float, float], dt: float
) -> float | None:
    """``varrho_{i}(0)`` (0-based ``i - 1``) given ``x[:i]``; ``None`` if an earlier step fails."""
    for trial in (0.0, 1e6):
        probe = [*x[:i], trial] + [0.0] * (len(x) - i - 1)
        controller.reset()
        try:
            controller.step(probe, *ref, dt)
        except BarrierViolation as err:
            if err.index == i + 1:
                return trial - float(err.z)
            if err.index <= i:
                return None
            continue  # a later step refused: retry with a probe that fails at step i + 1
        except FxtcError:
            return None
        return float(controller.varrho[i - 1])
    return None


def fixed_time_starts(
    controller_factory: Factory,
    levels: Sequence[float] = DEFAULT_LEVELS,
    signs: Sequence[float] = (1.0, -1.0),
    offsets: Sequence[float] = (0.0,),
    reference: Reference | None = None,
    dt: float = 1e-4,
) -> list[dict[str, Any]]:
    """Build the initial states of :func:`fixed_time_check` (controller coordinates).

    Parameters
    ----------
    controller_factory : callable
        Returns a fresh controller.
    levels : sequence of float
        Distances ``rho = |z_1(0)|/kb_1`` in (0, 1).
    signs : sequence of float, optional
        Signs of ``z_1(0)``.
    offsets : sequence of float, optional
        ``z_i(0)/kb_i`` for ``i >= 2`` (the same for every step), each in (-1, 1).
    reference : callable, optional
        Reference; default ``Sine(0.5, 1.0)``.
    dt : float, optional
        Sampling period of the probe.

    Returns
    -------
    list of dict
        ``{"level", "sign", "offset", "z1_0", "x0"}`` per start.

    Raises
    ------
    fxtc.errors.ConfigError
        A level outside (0, 1) or an offset outside (-1, 1).
    """
    for rho in levels:
        if not 0.0 < float(rho) < 1.0:
            raise ConfigError(f"level {rho!r}: must be in (0, 1)", field="levels", value=rho)
    for off in offsets:
        if not -1.0 < float(off) < 1.0:
            raise ConfigError(f"offset {off!r}: must be in (-1, 1)", field="offsets", value=off)
    ctrl = controller_factory()
    kb1 = float(ctrl.to_config()["kb"][0])
    starts = []
    for rho in levels:
        for sgn in signs:
            for off in offsets:
                z1 = math.copysign(float(rho) * kb1, float(sgn))
                x0 = surface_start(ctrl, z1, reference, float(off), dt)
                starts.append(
                    {
                        "level": float(rho),
                        "sign": float(sgn),
                        "offset": float(off),
                        "z1_0": z1,
                        "x0": x0,
                    }
                )
    return starts


@dataclass(eq=False)
class FixedTimeResult:
    """Outcome of :func:`fixed_time_check`.

    Parameters
    ----------
    label : str
        Name of the controller (e.g. ``"paper"``).
    starts : list of dict
        Output of :func:`fixed_time_starts`.
    outcomes : list of StartOutcome
        One per start.
    bound : dict or None
        :meth:`fxtc.Controller.fixed_time_bound` for the estimated ``Nbar`` (arrays as
        lists), or ``None`` if the controller has no such bound (the baselines).
    kb1 : float
        The first barrier ``kb_1``.
    threshold : float
        Band of the settling time.
    t_end : float
        Length of each run [s].
    dt : float
        Sampling period [s].
    """

    label: str
    starts: list[dict[str, Any]]
    outcomes: list[StartOutcome]
    bound: dict[str, Any] | None
    kb1: float
    threshold: float
    t_end: float
    dt: float

    @classmethod
    def from_outcomes(
        cls,
        label: str,
        controller_factory: Factory,
        starts: Sequence[dict[str, Any]],
        outcomes: Sequence[StartOutcome],
        threshold: float,
        t_end: float,
        dt: float,
        theta: float = 0.5,
        vbar: float = 1.0,
        bound_factory: Factory | None = None,
    ) -> FixedTimeResult:
        """Combine starts and outcomes, estimate ``Nbar`` and evaluate ``T_max``.

        Parameters
        ----------
        label : str
            Name of the controller.
        controller_factory : callable
            Returns a fresh controller (asked for ``kb`` and ``fixed_time_bound``).
        starts : sequence of dict
            Output of :func:`fixed_time_starts`.
        outcomes : sequence of StartOutcome
            One per start.
        threshold : float
            Band of the settling time.
        t_end : float
            Length of each run [s].
        dt : float
            Sampling period [s].
        theta : float, optional
            ``theta`` of Lemma 2 for the bound (default 0.5).
        vbar : float, optional
            ``Vbar`` of the bound (default 1).
        bound_factory : callable, optional
            Builds the controller whose ``fixed_time_bound`` is evaluated (default
            `controller_factory`); e.g. the compiled law when the runs used another
            implementation of the same configuration.

        Returns
        -------
        FixedTimeResult
            The result; ``Nbar`` is the maximum over the runs that completed (over all
            runs with at least two samples if none did).
        """
        if len(starts) != len(outcomes):
            raise ConfigError(
                f"{len(starts)} starts but {len(outcomes)} outcomes", field="outcomes"
            )
        ctrl = controller_factory()
        kb1 = float(ctrl.to_config()["kb"][0])
        nbars = [o.nbar for o in outcomes if o.status == ADMISSIBLE and o.nbar is not None]
        if not nbars:
            nbars = [o.nbar for o in outcomes if o.nbar is not None]
        bound: dict[str, Any] | None = None
        bounder = ctrl if bound_factory is None else bound_factory()
        fn = getattr(bounder, "fixed_time_bound", None)
        if callable(fn) and nbars:
            nbar = np.max(np.array(nbars, dtype=np.float64), axis=0)
            raw = fn(nbar, theta=theta, vbar=vbar)
            bound = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in raw.items()}
        return cls(
            label=label,
            starts=[dict(s) for s in starts],
            outcomes=list(outcomes),
            bound=bound,
            kb1=kb1,
            threshold=float(threshold),
            t_end=float(t_end),
            dt=float(dt),
        )

    @property
    def levels(self) -> FloatArray:
        """numpy.ndarray: ``(N,)`` ``|z_1(0)|/kb_1`` of each start."""
        return np.array([s["level"] for s in self.starts], dtype=np.float64)

    @property
    def abs_z1_0(self) -> FloatArray:
        """numpy.ndarray: ``(N,)`` ``|z_1(0)|`` of each start."""
        return np.abs(np.array([o.z1_0 for o in self.outcomes], dtype=np.float64))

    @property
    def settling_time(self) -> FloatArray:
        """numpy.ndarray: ``(N,)`` settling times, ``NaN`` if not admissible or never settled."""
        return _array([o.settling_time for o in self.outcomes])

    @property
    def status(self) -> list[str]:
        """List of str: Status of each start."""
        return [o.status for o in self.outcomes]

    def summary(self) -> dict[str, Any]:
        """Return the verdict of the check.

        Returns
        -------
        dict
            ``label``, ``n_starts``, ``n_admissible``, ``n_violated``, ``n_inadmissible``,
            ``n_settled``; ``settling_time_max`` (sup over settled runs, ``None`` if none);
            ``settling_time_by_level`` (level -> max over that level's settled runs, or
            ``None``); ``largest_settled_level``; ``all_admissible_settled``; ``bounded``
            (every admissible run settled before ``t_end``); ``t_max``, ``t_max_paper``
            (``None`` without a bound); ``within_t_max``; ``t_max_over_observed``;
            ``nbar``; ``violation_times`` (level -> earliest barrier hit);
            ``threshold``, ``t_end``, ``dt``.
        """
        tc = self.settling_time
        lv = self.levels
        st = np.array(self.status)
        ok = st == ADMISSIBLE
        settled = ok & np.isfinite(tc)
        by_level: dict[str, float | None] = {}
        viol_times: dict[str, float] = {}
        for rho in sorted(set(lv.tolist())):
            sel = settled & (lv == rho)
            by_level[f"{rho:g}"] = float(np.max(tc[sel])) if sel.any() else None
            for o, level in zip(self.outcomes, lv, strict=True):
                if level == rho and o.status == VIOLATED and o.violation_time is not None:
                    key = f"{rho:g}"
                    viol_times[key] = min(viol_times.get(key, math.inf), o.violation_time)
        sup = float(np.max(tc[settled])) if settled.any() else None
        t_max = None if self.bound is None else float(self.bound["t_max"])
        t_max_paper = None if self.bound is None else float(self.bound["t_max_paper"])
        all_settled = bool(ok.any() and settled[ok].all())
        return {
            "label": self.label,
            "n_starts": len(self.outcomes),
            "n_admissible": int(ok.sum()),
            "n_violated": int(np.sum(st == VIOLATED)),
            "n_inadmissible": int(np.sum(st == INADMISSIBLE)),
            "n_settled": int(settled.sum()),
            "settling_time_max": sup,
            "settling_time_by_level": by_level,
            "largest_settled_level": float(np.max(lv[settled])) if settled.any() else None,
            "all_admissible_settled": all_settled,
            "bounded": bool(all_settled and sup is not None and sup < self.t_end),
            "t_max": t_max,
            "t_max_paper": t_max_paper,
            "within_t_max": None if t_max is None or sup is None else bool(sup <= t_max),
            "t_max_over_observed": (
                None if t_max is None or sup is None or sup <= 0.0 else t_max / sup
            ),
            "nbar": None if self.bound is None else self.bound.get("nbar"),
            "violation_times": viol_times,
            "threshold": self.threshold,
            "t_end": self.t_end,
            "dt": self.dt,
        }

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-serialisable description (summary, bound and every start).

        Returns
        -------
        dict
            Keys ``summary``, ``bound``, ``kb1``, ``starts`` (each start's level, sign,
            offset and outcome).
        """
        rows = []
        for s, o in zip(self.starts, self.outcomes, strict=True):
            rows.append(
                {"level": s["level"], "sign": s["sign"], "offset": s["offset"], **o.to_dict()}
            )
        return {"summary": self.summary(), "bound": self.bound, "kb1": self.kb1, "starts": rows}


def fixed_time_check(
    controller_factory: Factory,
    plant_factory: Factory,
    levels: Sequence[float] = DEFAULT_LEVELS,
    t_end: float = 2.0,
    dt: float = 1e-4,
    threshold: float = 0.05,
    reference: Reference | None = None,
    signs: Sequence[float] = (1.0, -1.0),
    offsets: Sequence[float] = (0.0,),
    theta: float = 0.5,
    vbar: float = 1.0,
    label: str | None = None,
    jobs: int | None = None,
) -> FixedTimeResult:
    """Check the fixed-time claim: a settling time bounded uniformly in ``x(0)``.

    Starts are built by :func:`fixed_time_starts` (``z_1(0) = +-rho kb_1`` for each level,
    ``z_i(0) = offset kb_i``), simulated, and their settling times compared with ``T_max``
    of :meth:`fxtc.Controller.fixed_time_bound` evaluated at the ``Nbar`` observed in the
    runs.

    Parameters
    ----------
    controller_factory : callable
        Returns a fresh controller.
    plant_factory : callable
        Returns a plant whose ``measure`` is the identity (controller coordinates are
        physical coordinates), e.g. :class:`fxtc.plants.ExampleA`.
    levels : sequence of float, optional
        ``|z_1(0)|/kb_1`` in (0, 1), default :data:`DEFAULT_LEVELS` (0.1 to 0.99).
    t_end : float, optional
        Length of each run [s] (default 2).
    dt : float, optional
        Sampling period [s] (default 1e-4: starts near the barrier need it).
    threshold : float, optional
        Band of the settling time (default 0.05).
    reference : callable, optional
        Reference; default ``Sine(0.5, 1.0)``.
    signs : sequence of float, optional
        Signs of ``z_1(0)`` (default both).
    offsets : sequence of float, optional
        ``z_i(0)/kb_i`` for ``i >= 2`` (default 0 only).
    theta : float, optional
        ``theta`` of Lemma 2 (default 0.5).
    vbar : float, optional
        ``Vbar`` of the bound (default 1).
    label : str, optional
        Name stored in the result (default: the controller's ``mode``).
    jobs : int, optional
        Worker processes (default 1).

    Returns
    -------
    FixedTimeResult
        Starts, outcomes, the bound and :meth:`~FixedTimeResult.summary`.

    Raises
    ------
    fxtc.errors.ConfigError
        Invalid levels, offsets, times or jobs, or a plant whose coordinates differ from
        the controller's.
    """
    threshold = _positive(threshold, "threshold")
    t_end = _positive(t_end, "t_end")
    dt = _positive(dt, "dt")
    n_jobs = _jobs(jobs)
    starts = fixed_time_starts(controller_factory, levels, signs, offsets, reference, dt)
    check_identity_coordinates(plant_factory(), [s["x0"] for s in starts])
    outcomes = _run_parallel(
        controller_factory,
        plant_factory,
        [s["x0"] for s in starts],
        t_end,
        dt,
        threshold,
        reference,
        n_jobs,
    )
    name = label if label is not None else str(controller_factory().to_config().get("mode"))
    return FixedTimeResult.from_outcomes(
        name, controller_factory, starts, outcomes, threshold, t_end, dt, theta, vbar
    )


def check_identity_coordinates(plant: Any, states: Sequence[Sequence[float]]) -> None:
    """Check that a plant's ``measure`` leaves the given states unchanged.

    Parameters
    ----------
    plant : object
        The plant.
    states : sequence of sequence of float
        States in controller coordinates.

    Raises
    ------
    fxtc.errors.ConfigError
        If ``measure(x) != x`` for one of them (the fixed-time check builds its starts in
        controller coordinates and passes them to the plant unchanged).
    """
    measure = plant_measure(plant)
    if measure is None:
        return
    for x in states:
        y = measure(list(x))
        if len(y) != len(x) or any(
            not math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12) for a, b in zip(x, y, strict=False)
        ):
            raise ConfigError(
                f"plant {type(plant).__name__}: controller coordinates differ from the physical "
                "ones; the fixed-time check needs a plant whose measure() is the identity",
                field="plant",
            )


# ---------------------------------------------------------------------------- plotting
def plot_fixed_time(results: Mapping[str, FixedTimeResult], title: str | None = None) -> Figure:
    """Plot settling time against the initial error, with ``T_max`` marked.

    Parameters
    ----------
    results : Mapping of str to FixedTimeResult
        Label -> result (one marker series each).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        Log-scale settling times against ``|z_1(0)|/kb_1``; starts stopped by a barrier
        violation are drawn as crosses at the time of the violation; the distinct
        ``T_max`` (and paper-form) values are drawn as horizontal lines.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 4.8), layout="constrained")
    ax = fig.subplots()
    markers = "osD^v<>"
    bounds: dict[float, str] = {}
    lowest = math.inf
    for j, (label, res) in enumerate(results.items()):
        lv = res.levels
        tc = res.settling_time
        st = np.array(res.status)
        ok = (st == ADMISSIBLE) & np.isfinite(tc) & (tc > 0)
        color = f"C{j}"
        ax.plot(lv[ok], tc[ok], markers[j % len(markers)], color=color, mfc="none", label=label)
        vt = np.array(
            [math.nan if o.violation_time is None else o.violation_time for o in res.outcomes]
        )
        bad = (st == VIOLATED) & np.isfinite(vt)
        if bad.any():
            ax.plot(lv[bad], vt[bad], "x", color=color, label=f"{label}: barrier hit (time)")
        for arr in (tc[ok], vt[bad]):
            if arr.size:
                lowest = min(lowest, float(np.min(arr)))
        if res.bound is not None:
            bounds.setdefault(float(res.bound["t_max"]), "T_max (bound of the analysis)")
            bounds.setdefault(float(res.bound["t_max_paper"]), "T_max, paper's printed (73)")
    for k, (value, name) in enumerate(sorted(bounds.items(), reverse=True)):
        ax.axhline(value, color="k", ls="--" if k == 0 else ":", lw=1.0)
        ax.annotate(
            f"{name} = {value:.4g} s",
            (0.02, value),
            xycoords=("axes fraction", "data"),
            xytext=(0, 3 if k == 0 else -11),
            textcoords="offset points",
            fontsize=8,
        )
    ax.set_yscale("log")
    top = max([*bounds, 1.0]) * 3.0
    bottom = min(lowest / 3.0, 1e-2) if math.isfinite(lowest) else 1e-2
    ax.set_ylim(bottom, top)
    ax.set_xlim(0.0, 1.0)
    ax.set_xlabel("initial error |z1(0)| / kb1")
    any_res = next(iter(results.values()), None)
    thr = "" if any_res is None else f" (|z1| < {any_res.threshold:g})"
    ax.set_ylabel(f"settling time{thr} [s]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    if title:
        ax.set_title(title)
    return fig
