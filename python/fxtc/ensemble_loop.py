"""The loops of :func:`fxtc.simulate_many`: one block of runs, compiled or in NumPy.

:func:`run_block` advances the runs ``lo .. hi - 1`` of a :class:`Spec` to the end. The
compiled loop (``fxtc._fxtc._CompiledRuns``) covers :class:`fxtc.ExampleA` and
:class:`fxtc.Electromechanical` with the fault models of :mod:`fxtc.faults` (saturation
included) and a :class:`fxtc.references.Sine` reference (:func:`compiled_spec`), and such a
plant seen through assumed coordinates or a noisy measurement (:func:`engine_spec`); every
other plant goes through its ``rhs_many`` in the NumPy loop. Both give the same bits, and
both compute the effort metrics (``tv_u``, ``rms_u``) online.
"""

from __future__ import annotations

import threading
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc import _fxtc
from fxtc.errors import FxtcWarning
from fxtc.faults import (
    Abrupt,
    AdditiveFault,
    Bias,
    CompositeFault,
    Incipient,
    LossOfEffectiveness,
    PaperChi,
    Saturation,
    Stuck,
    take_runs,
)
from fxtc.plants import Electromechanical, ExampleA
from fxtc.references import Sine
from fxtc.result import THRESHOLDS

__all__ = ["PlantView", "Spec", "compiled_spec", "engine_spec", "run_block"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


class PlantView:
    """The vectorised interface of a plant, with row-by-row fallbacks."""

    def __init__(self, plant: Any, warn: bool = True) -> None:
        self.plant = plant
        inner = getattr(plant, "plant", None)  # a FaultyPlant forwards to its plant
        many = getattr(plant, "rhs_many", None)
        if callable(many) and (inner is None or callable(getattr(inner, "rhs_many", None))):
            self.rhs: Callable[[float, FloatArray, FloatArray], Any] = many
        else:
            scalar = getattr(plant, "rhs", plant)
            if not callable(scalar):
                raise TypeError("plant must have rhs_many(t, X, U), rhs(t, x, u) or be callable")
            if warn:
                warnings.warn(
                    f"{type(plant).__name__} has no rhs_many(t, X, U): simulate_many calls its "
                    "rhs row by row (slow)",
                    FxtcWarning,
                    stacklevel=3,
                )

            def rows(t: float, X: FloatArray, U: FloatArray) -> FloatArray:
                return np.array(
                    [scalar(t, x, u) for x, u in zip(X.tolist(), U.tolist(), strict=True)],
                    dtype=np.float64,
                ).reshape(X.shape)

            self.rhs = rows
        self.measure = self._vectorised(plant, "measure")
        self.actuate = self._vectorised(plant, "actuate")

    @staticmethod
    def _vectorised(plant: Any, name: str) -> Callable[[FloatArray], FloatArray] | None:
        many = getattr(plant, f"{name}_many", None)
        if callable(many):
            return many  # type: ignore[no-any-return]
        scalar = getattr(plant, name, None)
        if not callable(scalar):
            return None
        if name == "measure":
            return lambda X: np.array([scalar(x) for x in X.tolist()], dtype=np.float64)
        return lambda U: np.array([scalar(u) for u in U.tolist()], dtype=np.float64)


# ---------------------------------------------------------------------------------- engine
@dataclass
class Spec:
    """Everything a block of runs needs (shared, read-only)."""

    plant: PlantView
    raw_plant: Any
    cfg: dict[str, Any]
    x0: FloatArray
    n: int
    steps: int
    dt: float
    substeps: int
    reference: Callable[[float], Any]
    end: FloatArray
    overrides: dict[str, FloatArray]
    widths: dict[str, int]
    record_every: int
    bounds: tuple[float, ...] | None
    stop: threading.Event
    tick: Callable[[float], None] | None = None
    compiled: tuple[Any, Any, Any] | None = None
    #: First sample of the window of ``tv_u`` and ``rms_u``.
    effort_from: int = 0
    #: ``noise(samples, runs, n_x)``: the measurement offsets of a noisy plant that runs
    #: compiled (:func:`engine_spec`).
    noise: Callable[[int, int, int], Any] | None = None


def _plant_error(err: BaseException, t: float, dt: float) -> tuple[str, str]:
    """Message and class name of a plant failure, as :func:`fxtc.simulate` records it."""
    if isinstance(err, ArithmeticError | ValueError):
        return f"plant integration failed on [{t!r}, {t + dt!r}): {err}", "NumericalError"
    return f"plant integration failed on [{t!r}, {t + dt!r}): {type(err).__name__}: {err}", (
        "FxtcError"
    )


def _rk4(spec: Spec, plant: PlantView, t: float, X: FloatArray, V: FloatArray) -> FloatArray:
    rhs = plant.rhs
    h = spec.dt / spec.substeps
    h2 = 0.5 * h
    h6 = h / 6.0
    shape = X.shape
    for m in range(spec.substeps):
        ts = t + m * h
        k1 = np.asarray(rhs(ts, X, V), dtype=np.float64)
        if k1.shape != shape:
            raise _ShapeError(k1.shape, shape)
        k2 = np.asarray(rhs(ts + h2, X + h2 * k1, V), dtype=np.float64)
        if k2.shape != shape:
            raise _ShapeError(k2.shape, shape)
        k3 = np.asarray(rhs(ts + h2, X + h2 * k2, V), dtype=np.float64)
        if k3.shape != shape:
            raise _ShapeError(k3.shape, shape)
        k4 = np.asarray(rhs(ts + h, X + h * k3, V), dtype=np.float64)
        if k4.shape != shape:
            raise _ShapeError(k4.shape, shape)
        X = X + h6 * (k1 + 2.0 * (k2 + k3) + k4)
    return X


class _ShapeError(ValueError):
    def __init__(self, got: tuple[int, ...], expected: tuple[int, ...]) -> None:
        super().__init__(f"rhs_many returned shape {got}, expected {expected}")


def _param(value: Any) -> Any:
    return np.ascontiguousarray(value, dtype=np.float64) if isinstance(value, np.ndarray) else value


def _profile_spec(profile: Any) -> tuple[Any, ...] | None:
    if type(profile) is Abrupt:
        return ("abrupt", _param(profile.T0))
    if type(profile) is Incipient:
        return ("incipient", _param(profile.T0), _param(profile.nu))
    return None


def _fault_spec(fault: Any) -> tuple[Any, ...] | None:
    """Describe the fault as a tuple tree for the compiled loop (``None``: not compiled)."""
    if fault is None:
        return ("none",)
    kind = type(fault)
    if kind is CompositeFault:
        parts = [_fault_spec(f) for f in fault.faults]
        return None if any(p is None for p in parts) else ("composite", parts)
    if kind is Stuck:
        return ("stuck", _param(fault.T0), _param(fault.value))
    if kind is Saturation:
        return (
            "saturation",
            _param(fault.limit),
            -np.inf if fault.T0 is None else _param(fault.T0),
        )
    prof = _profile_spec(getattr(fault, "profile", None))
    if prof is None:
        return None
    if kind is AdditiveFault and type(fault.chi) is PaperChi:
        chi = fault.chi
        return ("additive", prof, _param(chi.gain), _param(chi.weight), _param(chi.offset))
    if kind is LossOfEffectiveness:
        return ("loss", prof, _param(fault.rho))
    if kind is Bias:
        return ("bias", prof, _param(fault.b))
    return None


def compiled_spec(plant: Any, reference: Any) -> tuple[Any, Any, Any] | None:
    """Plant, fault and reference of the compiled loop, or ``None`` for the NumPy loop.

    The compiled loop covers :class:`fxtc.ExampleA` and
    :class:`fxtc.Electromechanical` with any fault of :mod:`fxtc.faults` (the
    paper's ``chi``) and a :class:`fxtc.Sine` reference, computed with the operations of
    their Python code (same bits). A wrapper of an ``Electromechanical`` plant whose
    ``assumed_coordinates()`` returns ``(dm, l_dm)`` (floats: measure ``x3 / dm``, actuate
    ``l_dm u``) and whose ``plant`` is that plant is compiled too.
    """
    if type(reference) is not Sine:
        return None
    assumed: tuple[Any, ...] = ()
    coords = getattr(plant, "assumed_coordinates", None)
    if callable(coords):
        found = coords()
        if found is None or type(plant.plant) is not Electromechanical:
            return None
        plant, assumed = plant.plant, (float(found[0]), float(found[1]))
    if type(plant) is ExampleA:
        pspec: tuple[Any, ...] = ("example_a",)
    elif type(plant) is Electromechanical:
        pspec = (
            "electromechanical",
            plant._bm,
            plant._nm,
            plant._inv_dm,
            plant._inv_l,
            plant._kb_emf,
            plant._r,
            plant._l_dm,
            plant.disturbances,
            *assumed,
        )
    else:
        return None
    fspec = _fault_spec(plant.fault)
    if fspec is None:
        return None
    ref = (reference.amplitude, reference.omega, reference.phase, reference.offset)
    return pspec, fspec, ref


def engine_spec(
    plant: Any, reference: Any, describe: Callable[[Any, Any], Any] | None = None
) -> tuple[tuple[Any, Any, Any] | None, Callable[[int, int, int], Any] | None]:
    """Return the compiled description of :func:`compiled_spec` and a measurement-noise hook.

    A plant with ``measurement_noise(samples, runs, n_x)`` (the ``(runs, samples, n_x)``
    offsets added to the state before it is measured, drawn as its ``measure_many`` draws
    them sample by sample) whose ``plant`` compiles runs compiled with those offsets; any
    other plant is described by :func:`compiled_spec` alone.

    Parameters
    ----------
    plant : object
        The plant of :func:`fxtc.simulate_many`.
    reference : callable
        Its reference.
    describe : callable, optional
        The describing function (default :func:`compiled_spec`).

    Returns
    -------
    tuple
        ``(description or None, hook or None)``.
    """
    describe = describe or compiled_spec
    hook = getattr(plant, "measurement_noise", None)
    if callable(hook):
        inner = describe(getattr(plant, "plant", None), reference)
        return (inner, hook) if inner is not None else (None, None)
    return describe(plant, reference), None


def _run_compiled(
    spec: Spec, lo: int, hi: int, threads: int | None, compiled: tuple[Any, Any, Any]
) -> dict[str, Any]:
    """Run the runs ``lo .. hi - 1`` in the compiled loop (same results as the NumPy loop)."""
    m = hi - lo
    dt, steps = spec.dt, spec.steps
    ovr = {k: v[lo * spec.widths[k] : hi * spec.widths[k]] for k, v in spec.overrides.items()}
    bank = _fxtc._ControllerBank(spec.cfg, m, ovr or None, threads)
    pspec, fspec, ref = compiled
    end = np.ascontiguousarray(spec.end[lo:hi])
    x0 = np.ascontiguousarray(spec.x0[lo:hi])
    offsets = None
    if spec.noise is not None:
        drawn = np.asarray(spec.noise(steps + 1, m, x0.shape[1]), dtype=np.float64)
        offsets = np.zeros((m, steps + 1, 3))
        offsets[:, :, : x0.shape[1]] = drawn
    runs = _fxtc._CompiledRuns(
        bank, pspec, fspec, ref, x0, steps, dt, spec.substeps, end, spec.record_every,
        spec.effort_from, offsets,
    )  # fmt: skip
    chunk = max(1, min(steps + 1, 2_000_000 // max(m, 1)))
    interrupted_at: int | None = None
    k0 = 0
    try:
        while k0 <= steps:
            if spec.stop.is_set():
                interrupted_at = k0
                break
            k1 = min(steps + 1, k0 + chunk)
            runs.advance(k1)
            if spec.tick is not None:
                spec.tick(m * (k1 - k0) / (steps + 1))
            k0 = k1
    except KeyboardInterrupt:
        interrupted_at = k0
    out = runs.finish(bank)
    halt_msg: dict[int, tuple[str, str]] = {}
    for i in np.flatnonzero(out["failed_at"] >= 0).tolist():
        t = int(out["failed_at"][i]) * dt
        text = f"plant integration failed on [{t!r}, {t + dt!r}): math domain error"
        halt_msg[i] = (text, "NumericalError")
    rec: tuple[Any, Any, Any] = (None, None, None)
    if spec.record_every:
        rec = (out["x"], out["v"], out["z"])
    effort = (out["tv"], out["sumsq"], out["effort_samples"])
    return _collect(
        spec, lo, bank, halt_msg, interrupted_at, out["peak"], out["vmin"], out["vmax"], *rec,
        effort=effort,
    )  # fmt: skip


def run_block(spec: Spec, lo: int, hi: int, threads: int | None) -> dict[str, Any]:
    """Run the runs ``lo .. hi - 1`` to the end; return their per-run results."""
    total = spec.x0.shape[0]
    if spec.compiled is not None:
        block = take_runs(spec.raw_plant, lo, hi, total) if (lo, hi) != (0, total) else None
        compiled = spec.compiled if block is None else compiled_spec(block, spec.reference)
        if compiled is not None:
            return _run_compiled(spec, lo, hi, threads, compiled)
    m = hi - lo
    n, nx, dt, steps = spec.n, spec.x0.shape[1], spec.dt, spec.steps
    ovr = {k: v[lo * spec.widths[k] : hi * spec.widths[k]] for k, v in spec.overrides.items()}
    bank = _fxtc._ControllerBank(spec.cfg, m, ovr or None, threads)
    X0 = spec.x0[lo:hi]
    X = X0.copy()
    U = np.zeros(m)
    end = np.ascontiguousarray(spec.end[lo:hi])
    end_arg: float | FloatArray = float(end[0]) if np.all(end == end[0]) else end
    alive = np.ones(m, dtype=bool)
    dead_seen = False
    xpeak = np.zeros((m, nx))
    absx = np.empty((m, nx))
    vmin = np.full(m, np.inf)
    vmax = np.full(m, -np.inf)
    tv = np.zeros(m)
    sumsq = np.zeros(m)
    count = np.zeros(m, dtype=np.int64)
    v_last = np.zeros(m)
    everyone = np.ones(m, dtype=bool)
    halt_msg: dict[int, tuple[str, str]] = {}
    every = spec.record_every
    rec_x = rec_u = rec_z = None
    zbuf = None
    if every:
        K = steps // every + 1
        rec_x = np.full((m, K, nx), np.nan)
        rec_u = np.full((m, K), np.nan)
        rec_z = np.full((m, K, n), np.nan)
        zbuf = np.zeros((m, n))
    plant = spec.plant
    if (lo, hi) != (0, total):
        plant = PlantView(take_runs(spec.raw_plant, lo, hi, total), warn=False)

    def one(i: int) -> PlantView:
        """Return the plant of the block's run ``i`` alone (to find which runs fail)."""
        return PlantView(take_runs(spec.raw_plant, lo + i, lo + i + 1, total), warn=False)

    measure, actuate = plant.measure, plant.actuate
    interrupted_at: int | None = None
    tick_every = max(1, steps // 200)
    k = 0
    try:
        for k in range(steps + 1):
            if spec.stop.is_set():
                interrupted_at = k
                break
            t = k * dt
            try:
                xd, xd_dot, xd_ddot = spec.reference(t)
                XC = measure(X) if measure is not None else X
                XC = np.ascontiguousarray(XC, dtype=np.float64)
            except Exception as err:
                msg = (f"reference or measure failed at t = {t!r}: {type(err).__name__}: {err}",)
                bank.halt(k, alive)
                for i in np.flatnonzero(alive).tolist():
                    halt_msg[i] = (msg[0], "FxtcError")
                alive[:] = False
                break
            rec = bool(every) and k % every == 0
            stopped = bank.step(
                k, t, XC, xd, xd_dot, xd_ddot, dt, end_arg, U, zbuf if rec else None
            )
            if stopped:
                bank.running(alive)
                dead_seen = True
            if dead_seen:
                U[~alive] = 0.0
            V = actuate(U) if actuate is not None else U
            if dead_seen:
                np.minimum(vmin, V, out=vmin, where=alive)
                np.maximum(vmax, V, out=vmax, where=alive)
                np.abs(X, out=absx)
                np.maximum(xpeak, absx, out=xpeak, where=alive[:, None])
            else:
                np.minimum(vmin, V, out=vmin)
                np.maximum(vmax, V, out=vmax)
                np.abs(X, out=absx)
                np.maximum(xpeak, absx, out=xpeak)
            if k >= spec.effort_from:
                kept = alive if dead_seen else everyone
                with np.errstate(all="ignore"):
                    np.add(tv, np.abs(V - v_last), out=tv, where=kept & (count > 0))
                    np.add(sumsq, V * V, out=sumsq, where=kept)
                count += kept
                np.copyto(v_last, V, where=kept)
            if rec and rec_x is not None and rec_u is not None and rec_z is not None:
                j = k // every
                sel = alive if dead_seen else slice(None)
                rec_x[sel, j] = X[sel]
                rec_u[sel, j] = V[sel]
                if zbuf is not None:
                    rec_z[sel, j] = zbuf[sel]
            if spec.tick is not None and k % tick_every == 0 and k:
                spec.tick(m * tick_every / (steps + 1))
            if k == steps or not alive.any():
                break
            try:
                with np.errstate(all="ignore"):
                    Xn = _rk4(spec, plant, t, X, V)
            except _ShapeError as err:
                bank.halt(k + 1, alive)
                for i in np.flatnonzero(alive).tolist():
                    halt_msg[i] = _plant_error(err, t, dt)
                alive[:] = False
                break
            except Exception:
                Xn = X.copy()
                failed = np.zeros(m, dtype=bool)
                for i in np.flatnonzero(alive).tolist():
                    try:
                        with np.errstate(all="ignore"):
                            Xn[i] = _rk4(spec, one(i), t, X[i : i + 1], V[i : i + 1])[0]
                    except Exception as err:
                        failed[i] = True
                        halt_msg[i] = _plant_error(err, t, dt)
                if failed.any():
                    bank.halt(k + 1, failed)
                    bank.running(alive)
                    dead_seen = True
            if dead_seen:
                np.copyto(Xn, X0, where=~alive[:, None])  # park stopped runs at a finite state
            X = Xn
    except KeyboardInterrupt:
        interrupted_at = k
    return _collect(
        spec, lo, bank, halt_msg, interrupted_at, xpeak, vmin, vmax, rec_x, rec_u, rec_z,
        effort=(tv, sumsq, count),
    )  # fmt: skip


def _collect(
    spec: Spec,
    lo: int,
    bank: Any,
    halt_msg: dict[int, tuple[str, str]],
    interrupted_at: int | None,
    xpeak: FloatArray,
    vmin: FloatArray,
    vmax: FloatArray,
    rec_x: FloatArray | None,
    rec_u: FloatArray | None,
    rec_z: FloatArray | None,
    *,
    effort: tuple[FloatArray, FloatArray, npt.NDArray[np.int64]],
) -> dict[str, Any]:
    dt = spec.dt
    met = bank.metrics()
    st = bank.status()
    m = int(met["samples"].shape[0])
    end = spec.end[lo : lo + m]
    code, ks, stage, errs = st["code"], st["k"], st["stage"], st["error"]
    violation: list[str | None] = []
    kinds: list[str | None] = []
    vk: list[int | None] = []
    vstage: list[int | None] = []
    for i in range(m):
        if code[i] == 1:
            err = errs[i]
            violation.append(str(err))
            kinds.append(type(err).__name__)
            vk.append(int(ks[i]))
            vstage.append(int(stage[i]) if stage[i] >= 0 else None)
        elif code[i] == 2:
            text, kind = halt_msg.get(i, ("stopped", "FxtcError"))
            violation.append(text)
            kinds.append(kind)
            vk.append(int(ks[i]))
            vstage.append(None)
        elif interrupted_at is not None:
            violation.append(
                f"interrupted at sample {interrupted_at} (t = {interrupted_at * dt!r})"
            )
            kinds.append("KeyboardInterrupt")
            vk.append(interrupted_at)
            vstage.append(None)
        else:
            violation.append(None)
            kinds.append(None)
            vk.append(None)
            vstage.append(None)
    samples = met["samples"]
    has = samples > 0
    nan = np.nan
    out: dict[str, Any] = {}
    out["max_abs_z1"] = np.where(has, met["max_abs_z1"], nan)
    out["max_abs_z1_1s_to_fault"] = np.where(
        met["window_samples"] > 0, met["max_abs_z1_window"], nan
    )
    out["max_abs_z1_after_fault"] = np.where(met["after_samples"] > 0, met["max_abs_z1_after"], nan)
    vtime = np.array([nan if k is None else k * dt for k in vk])
    reached = np.array([k is None for k in vk]) | (vtime >= end)
    settle = met["settle"]
    for b, thr in enumerate(THRESHOLDS):
        j = settle[:, b]
        tc = np.arange(int(j.max(initial=0)) + 1, dtype=np.float64) * dt
        vals = np.where(j >= 0, tc[np.maximum(j, 0)], nan)
        out[f"t_c_{thr}"] = np.where(reached, vals, nan)
    with np.errstate(invalid="ignore"):
        out["u_min"] = np.where(has, vmin, nan)
        out["u_max"] = np.where(has, vmax, nan)
        if spec.bounds is not None:
            margins = np.asarray(spec.bounds)[None, :] - xpeak
            smin = np.min(margins, axis=1)  # NaN if any margin is NaN
            out["state_margin_min"] = np.where(has, smin, nan)
        else:
            out["state_margin_min"] = np.full(m, nan)
        out["barrier_margin_min"] = np.where(has, np.min(met["barrier_min"], axis=1), nan)
    tv, sumsq, count = effort
    with np.errstate(invalid="ignore", divide="ignore"):
        out["tv_u"] = np.where(count > 0, tv, nan)
        out["rms_u"] = np.where(count > 0, np.sqrt(sumsq / np.maximum(count, 1)), nan)
    finite_sig = np.isfinite(xpeak).all(axis=1) & np.isfinite(vmin) & np.isfinite(vmax)
    bad_kind = np.array([k in ("NumericalError", "InputError") for k in kinds], dtype=bool)
    out["violation"] = violation
    out["violation_stage"] = vstage
    out["violation_k"] = vk
    out["finite"] = (~has | finite_sig) & ~bad_kind
    out["ok"] = np.array([v is None for v in violation], dtype=bool)
    out["rec"] = (rec_x, rec_u, rec_z)
    return out
