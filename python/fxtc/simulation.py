"""Sampled-data closed-loop simulation.

:func:`simulate` runs the loop of `docs/law.md` §8: at every sampling instant ``t_k = k dt``
the controller is called once with the measured state ``x(t_k)`` in controller coordinates
and the reference ``(xd, xd_dot, xd_ddot)(t_k)``; its output ``u_k`` is converted to the
physical input ``v_k`` and held (zero-order hold) while the plant is advanced by one classical
RK4 step of length ``dt`` (or ``substeps`` RK4 steps of ``dt/substeps``). Fault profiles are
evaluated at the RK4 stage times, with the held input.

A :class:`fxtc.Controller` on :class:`fxtc.ExampleA` or :class:`fxtc.Electromechanical`
(without a fault or with the fault models of :mod:`fxtc.faults`: the paper's ``chi``, scalar
parameters) and a :class:`Sine` reference runs in the compiled loop of
:func:`fxtc.simulate_many`: the whole loop in Rust, GIL released, with the same bits, stops
and final controller state as the Python loop that every other plant, reference and
controller goes through.

Nothing computed is lost: an error of the controller (:class:`fxtc.errors.BarrierViolation`
or any other :class:`fxtc.errors.FxtcError`), and any exception raised by the plant, its fault,
its ``measure``/``actuate`` maps or the reference, stops the run; the result holds the samples
before it and records the error in :attr:`SimulationResult.violation` (a plant exception is
wrapped in a :class:`~fxtc.errors.NumericalError` for arithmetic and value errors, in a
:class:`~fxtc.errors.FxtcError` otherwise, with the original as ``__cause__``). A
``KeyboardInterrupt`` propagates with the partial result attached as ``exc.partial``.

Resources are bounded before anything is allocated: the result arrays must fit in
:func:`memory_limit` (``MEMORY_LIMIT`` if set, else half the available memory), and
``substeps`` is at most :data:`MAX_SUBSTEPS`.

The result classes and metrics live in :mod:`fxtc.result` and are re-exported here.
"""

from __future__ import annotations

import math
import sys
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from fxtc import _checks, _fxtc
from fxtc._arguments import declared
from fxtc._docs import shared_parameters
from fxtc._memory import available_memory as _available_memory
from fxtc._memory import limit_value as _limit_value
from fxtc.ensemble_compiled import compiled_spec
from fxtc.errors import BarrierViolation, ConfigError, FxtcError, FxtcWarning, NumericalError
from fxtc.plants import plant_actuate, plant_measure, plant_rhs
from fxtc.protocol import StepController
from fxtc.references import Sine
from fxtc.result import (
    THRESHOLDS,
    SimulationResult,
    Violation,
    convergence_time,
    load_npz,
    max_abs_in_window,
)
from fxtc.rk4 import stepper

__all__ = [
    "MAX_SUBSTEPS",
    "MEMORY_LIMIT",
    "THRESHOLDS",
    "SimulationResult",
    "Sine",
    "Violation",
    "convergence_time",
    "load_npz",
    "max_abs_in_window",
    "memory_limit",
    "simulate",
]

#: Largest memory [bytes] the result arrays of one call may take; ``None`` (the default)
#: means half of the available memory (:func:`memory_limit`).
MEMORY_LIMIT: float | None = None

#: Largest ``substeps`` accepted by :func:`simulate` and :func:`fxtc.simulate_many`.
MAX_SUBSTEPS = 10_000

#: Largest number of samples of one run (``t_end / dt``).
MAX_SAMPLES = 10**12

#: Whether :func:`simulate` runs a :class:`fxtc.Controller` on a compiled plant (see
#: :func:`fxtc.ensemble_compiled.compiled_spec`) in the compiled loop; ``False`` forces the Python
#: loop (the tests compare both; they give the same bits).
_COMPILED = True


def memory_limit(limit: float | None = None) -> float:
    """Return the memory limit [bytes] of a simulation's result arrays.

    Parameters
    ----------
    limit : float, optional
        An explicit limit ``> 0`` (``inf``: none); default :data:`MEMORY_LIMIT`, or half
        the available memory: ``MemAvailable`` of ``/proc/meminfo``, or less under a
        container's cgroup limit (``memory.max`` of cgroup v2, ``memory.limit_in_bytes`` of
        v1, minus what the group uses).

    Returns
    -------
    float
        The limit in bytes.

    Raises
    ------
    fxtc.errors.ConfigError
        For a limit that is not a number ``> 0`` (NaN, negative, text), named
        ``memory_limit`` (or ``MEMORY_LIMIT``).
    """
    if limit is not None:
        return _limit_value(limit, "memory_limit")
    if MEMORY_LIMIT is not None:
        return _limit_value(MEMORY_LIMIT, "fxtc.simulation.MEMORY_LIMIT")
    return 0.5 * _available_memory()


def _fmt_bytes(b: float) -> str:
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if b >= size:
            return f"{b / size:.3g} {unit}"
    return f"{b:.0f} B"


def check_memory(estimate: float, what: str, limit: float | None = None) -> None:
    """Refuse an allocation whose estimate exceeds :func:`memory_limit`.

    Parameters
    ----------
    estimate : float
        Bytes needed.
    what : str
        What needs them (named in the message).
    limit : float, optional
        An explicit limit.

    Raises
    ------
    fxtc.errors.ConfigError
        If ``estimate`` is above the limit.
    """
    lim = memory_limit(limit)
    if estimate > lim:
        raise ConfigError(
            f"{what}: the results need about {_fmt_bytes(estimate)}, above the limit of "
            f"{_fmt_bytes(lim)} (fxtc.simulation.MEMORY_LIMIT or memory_limit=)",
            field="t_end",
            value=estimate,
        )


def sample_count(t_end: object, dt: object, substeps: object) -> tuple[int, float, float, int]:
    """Check ``t_end``, ``dt`` and ``substeps``; return ``(N, t_end, dt, substeps)``.

    Parameters
    ----------
    t_end : float
        Final time ``> 0``, an integer multiple of ``dt`` [s].
    dt : float
        Sampling period ``> 0`` [s].
    substeps : int
        RK4 steps per period, ``1 .. MAX_SUBSTEPS``.

    Returns
    -------
    tuple
        The number of periods ``N = t_end / dt`` and the checked values.

    Raises
    ------
    TypeError
        If ``t_end`` or ``dt`` is not a real number, or ``substeps`` not an integer.
    fxtc.errors.ConfigError
        If a value is out of range or ``N`` exceeds :data:`MAX_SAMPLES`.
    """
    t = _checks.positive(t_end, "t_end")
    h = _checks.positive(dt, "dt")
    sub = _checks.integer(substeps, "substeps", minimum=1, maximum=MAX_SUBSTEPS)
    ratio = t / h
    if not ratio <= MAX_SAMPLES:
        raise ConfigError(
            f"t_end / dt = {ratio:.3g} samples (t_end = {t!r}, dt = {h!r}): at most "
            f"{MAX_SAMPLES:.0e}",
            field="dt",
            value=h,
        )
    steps = round(ratio)
    if steps < 1 or abs(steps * h - t) > 1e-9 * max(1.0, t):
        raise ConfigError(f"t_end = {t!r} is not an integer multiple of dt = {h!r}", field="t_end")
    return steps, t, h, sub


def use_progress(progress: bool | None) -> bool:
    """Whether to show a progress bar: ``progress``, or stderr is a terminal if ``None``.

    Parameters
    ----------
    progress : bool or None
        The caller's choice.

    Returns
    -------
    bool
        Show a bar.
    """
    if progress is None:
        isatty = getattr(sys.stderr, "isatty", None)
        return bool(isatty and isatty())
    return bool(progress)


def _fault_onset(plant: Any) -> float | None:
    inner = getattr(plant, "__dict__", {}).get("plant")
    for name in (*declared(plant), *declared(inner)):
        val = getattr(plant if name in declared(plant) else inner, name, None)
        if isinstance(val, np.ndarray) and val.ndim >= 1:
            raise TypeError(
                f"plant.{name} holds per-run values: simulate fxtc.faults.select(plant, i), "
                "or run them all with fxtc.simulate_many"
            )
    fault = getattr(plant, "fault", None)
    if fault is None:
        return None
    onset = getattr(fault, "onset", None)
    if isinstance(onset, np.ndarray):
        raise TypeError(
            "the plant's fault has per-run parameters: simulate plant.select(i), "
            "or run them all with fxtc.simulate_many"
        )
    return None if onset is None else float(onset)


def _plant_failure(err: Exception, t: float, dt: float) -> FxtcError:
    cls = NumericalError if isinstance(err, ArithmeticError | ValueError) else FxtcError
    detail = str(err) if cls is NumericalError else f"{type(err).__name__}: {err}"
    exc = cls(f"plant integration failed on [{t!r}, {t + dt!r}): {detail}")
    exc.__cause__ = err
    return exc


def _violation(err: FxtcError, t: float, k: int) -> Violation:
    if isinstance(err, BarrierViolation):
        return Violation(t, k, err, err.index, float(err.z), float(err.kb))
    return Violation(t, k, err)


def _sample_failure(err: Exception, t: float, k: int) -> Violation:
    """Return the violation of sample ``k`` (the controller, measure, actuate or reference)."""
    if isinstance(err, FxtcError):
        return _violation(err, t, k)
    exc = FxtcError(f"sample {k} (t = {t!r}): {type(err).__name__}: {err}")
    exc.__cause__ = err
    return Violation(t, k, exc)


def _has_array(tree: Any) -> bool:
    if isinstance(tree, np.ndarray):
        return True
    if isinstance(tree, tuple | list):
        return any(_has_array(item) for item in tree)
    return False


def _compiled(plant: Any, controller: Any, reference: Any, nx: int) -> tuple[Any, Any, Any] | None:
    """Return the plant, fault and reference of the compiled loop (``None``: the Python loop).

    The compiled loop runs a :class:`fxtc.Controller` (not a controller of the
    :class:`fxtc.StepController` protocol in Python) on a plant of
    :func:`fxtc.ensemble_compiled.compiled_spec` with scalar fault parameters and ``x0`` of the
    plant's dimension.
    """
    if not _COMPILED or not isinstance(controller, _fxtc.Controller):
        return None
    spec = compiled_spec(plant, reference)
    if spec is None or _has_array(spec[1]):
        return None
    if nx != (2 if spec[0][0] == "example_a" else 3):
        return None
    return spec


def _stop_violation(stop: tuple[str, int, Any] | None, dt: float) -> Violation | None:
    """Return the violation of a stop of the compiled loop, as the Python loop records it."""
    if stop is None:
        return None
    kind, k, err = stop
    t = k * dt
    if kind == "plant":
        return Violation(
            (k + 1) * dt, k + 1, _plant_failure(ValueError("math domain error"), t, dt)
        )
    if kind == "reference":
        return _sample_failure(ValueError("math domain error"), t, k)
    return _sample_failure(err, t, k)


@shared_parameters
def simulate(
    plant: Any,
    controller: StepController,
    x0: Sequence[float],
    t_end: float,
    dt: float,
    reference: Callable[[float], tuple[float, float, float]],
    substeps: int = 1,
    progress: bool | None = None,
    memory_limit: float | None = None,
) -> SimulationResult:
    """Run a sampled-data closed loop (see `docs/law.md` §8).

    Parameters
    ----------
    {plant, controller, x0, t_end, dt, reference}
    substeps : int, optional
        RK4 steps per sampling period (1 to :data:`MAX_SUBSTEPS`, default 1).
    progress : bool or None, optional
        Show a progress bar on stderr; ``None`` (default) shows one only if stderr is a
        terminal.
    memory_limit : float, optional
        Largest size [bytes] of the result arrays; default :func:`memory_limit`.

    Returns
    -------
    SimulationResult
        Samples ``t_0 = 0, ..., t_N = t_end`` (fewer if the run stopped early; the reason
        is then recorded in ``violation`` instead of propagating).

    Raises
    ------
    fxtc.errors.ConfigError
        If ``t_end``, ``dt``, ``substeps`` or ``x0`` are invalid, or if the result arrays
        would exceed the memory limit (the message gives the estimate).
    TypeError
        If ``plant``, ``controller`` or ``reference`` lack the required interface.
    KeyboardInterrupt
        On Ctrl-C, with the samples so far as ``exc.partial`` (a :class:`SimulationResult`).

    Warns
    -----
    fxtc.errors.FxtcWarning
        If the initial state is not admissible (the first sample violates a barrier).
    """
    rhs = plant_rhs(plant)
    measure = plant_measure(plant)
    actuate = plant_actuate(plant)
    if not callable(reference):
        raise TypeError(f"reference must be callable t -> (xd, xd_dot, xd_ddot), got {reference!r}")
    to_config = getattr(controller, "to_config", None)
    if not callable(getattr(controller, "step", None)) or not callable(to_config):
        raise TypeError("controller must have step(x, xd, xd_dot, xd_ddot, dt) and to_config()")
    steps, t_end, dt, substeps = sample_count(t_end, dt, substeps)
    try:
        x = [float(v) for v in x0]
    except (TypeError, ValueError) as err:
        raise ConfigError(f"x0 = {x0!r}: must be a sequence of numbers", field="x0") from err
    if not all(math.isfinite(v) for v in x):
        raise ConfigError(f"x0 = {x0!r}: must be finite", field="x0")

    cfg = to_config()
    kb = np.asarray(cfg["kb"], dtype=np.float64)
    n = int(kb.shape[0])
    count = steps + 1
    nx = len(x)
    check_memory(
        8.0 * count * (nx + 6 * n + 4),
        f"simulate: t_end = {t_end!r}, dt = {dt!r}, substeps = {substeps} ({count} samples)",
        memory_limit,
    )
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
    info: dict[str, Any] = {"mode": cfg.get("mode"), "substeps": substeps}
    info["plant"] = type(plant).__name__
    for key in ("state_names", "state_units", "input_name", "input_unit"):
        val = getattr(plant, key, None)
        if val is not None:
            info[key] = list(val) if isinstance(val, tuple | list) else val

    onset = _fault_onset(plant)
    compiled = _compiled(plant, controller, reference, nx)
    rec: Any = None
    if isinstance(controller, _fxtc.Controller):
        state = controller.get_state()
        if compiled is not None:
            pspec, fspec, ref = compiled
            rec = _fxtc._Recorder.compiled(cfg, state, pspec, fspec, ref, x, steps, dt, substeps)
        else:
            rec = _fxtc._Recorder(cfg, state, count, nx)
    rows: dict[str, list[Any]] = {k: [] for k in ("x", "xc", "xd", "u", "v", "z", "vr", "th", "s")}
    violation: Violation | None = None
    use_bar = use_progress(progress)
    bar = None
    if use_bar:
        from tqdm import tqdm  # type: ignore[import-untyped]

        bar = tqdm(total=count, unit="sample", file=sys.stderr, leave=False, mininterval=0.5)

    def result() -> SimulationResult:
        if rec is not None:
            _sync_controller(controller, rec, dt)
            data = rec.take()
        else:
            data = _stack(rows, nx, n)
        done = int(data["u"].shape[0])
        return SimulationResult(
            t=np.arange(done, dtype=np.float64) * dt,
            x=data["x"],
            x_ctrl=data["x_ctrl"],
            xd=data["xd"],
            u=data["u"],
            v=data["v"],
            z=data["z"],
            varrho=data["varrho"],
            theta_hat=data["theta_hat"],
            s=data["s"],
            kb=kb,
            dt=dt,
            t_end=t_end,
            T0=onset,
            state_bounds=bounds,
            violation=violation,
            info=info,
        )

    try:
        if compiled is not None:
            rec.advance(count, None if bar is None else bar.update)
            violation = _stop_violation(rec.stopped(), dt)
        else:
            violation = _python_loop(
                controller, rec, rows, x, steps, dt, substeps, rhs, measure, actuate, reference, bar
            )
    except KeyboardInterrupt as exc:
        partial = result()
        exc.partial = partial  # type: ignore[attr-defined]
        raise
    finally:
        if bar is not None:
            bar.close()
    res = result()
    if violation is not None and violation.k == 0 and isinstance(violation.error, BarrierViolation):
        warnings.warn(
            f"x0 = {list(x0)!r} is not admissible: barrier violated at stage {violation.index} "
            f"(|z_{violation.index}| = {abs(violation.z or 0.0)!r} >= kb = {violation.kb!r}); "
            "fxtc.admissible_start builds a start inside every barrier",
            FxtcWarning,
            stacklevel=2,
        )
    return res


def _python_loop(
    controller: Any,
    rec: Any,
    rows: dict[str, list[Any]],
    x: list[float],
    steps: int,
    dt: float,
    substeps: int,
    rhs: Any,
    measure: Any,
    actuate: Any,
    reference: Any,
    bar: Any,
) -> Violation | None:
    """Run the samples ``0 .. steps`` in Python; return the violation that stopped the run.

    The controller is stepped through ``rec`` (a :class:`fxtc._fxtc._Recorder`) if given,
    else directly, its signals appended to ``rows``.
    """
    advance = stepper(rhs, len(x), dt / substeps, substeps)
    step = controller.step
    chunk = 2000
    for k in range(steps + 1):
        t = k * dt
        try:
            xc = measure(x) if measure is not None else x
            r = reference(t)
            if rec is not None:
                v = rec.step(x, xc, r, dt, actuate)
            else:
                xd, xd_dot, xd_ddot = r
                u = step(xc, xd, xd_dot, xd_ddot, dt)
                v = actuate(u) if actuate is not None else u
                _append(rows, controller, x, xc, (xd, xd_dot, xd_ddot), u, v)
        except Exception as err:
            return _sample_failure(err, t, k)
        if bar is not None and k % chunk == 0 and k:
            bar.update(chunk)
        if k == steps:
            break
        try:
            x = advance(t, x, v)
        except Exception as err:
            return Violation((k + 1) * dt, k + 1, _plant_failure(err, t, dt))
    return None


def _append(
    rows: dict[str, list[Any]],
    controller: Any,
    x: Any,
    xc: Any,
    r: tuple[float, float, float],
    u: float,
    v: float,
) -> None:
    rows["x"].append(list(x))
    rows["xc"].append(list(xc))
    rows["xd"].append(r)
    rows["u"].append(u)
    rows["v"].append(v)
    rows["z"].append(np.array(controller.z, dtype=np.float64))
    rows["vr"].append(np.array(controller.varrho, dtype=np.float64))
    rows["th"].append(np.array(controller.theta_hat, dtype=np.float64))
    rows["s"].append(np.array(controller.filter_state, dtype=np.float64))


def _stack(rows: dict[str, list[Any]], nx: int, n: int) -> dict[str, Any]:
    def arr(key: str, width: int | None) -> Any:
        a = np.array(rows[key], dtype=np.float64)
        if width is not None:
            a = a.reshape(len(rows[key]), width)
        return a

    return {
        "x": arr("x", nx),
        "x_ctrl": arr("xc", n),
        "xd": arr("xd", 3),
        "u": arr("u", None),
        "v": arr("v", None),
        "z": arr("z", n),
        "varrho": arr("vr", n),
        "theta_hat": arr("th", n),
        "s": arr("s", n - 1),
    }


def _sync_controller(controller: Any, rec: Any, dt: float) -> None:
    """Leave ``controller`` as if it had made the recorded steps itself.

    Restores the state before the last recorded step and replays that step (same state and
    last output).
    """
    last = rec.last_step()
    if last is None:
        return
    state, xc, (xd, xd_dot, xd_ddot) = last
    controller.set_state(state)
    controller.step(xc, xd, xd_dot, xd_ddot, dt)
