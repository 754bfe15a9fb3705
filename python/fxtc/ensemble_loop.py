"""The loops of :func:`fxtc.simulate_many`: one block of runs, compiled or in NumPy.

:func:`run_block` advances the runs ``lo .. hi - 1`` of a :class:`Spec` to the end. The
compiled loop (``fxtc._fxtc._CompiledRuns``) covers :class:`fxtc.ExampleA` and
:class:`fxtc.Electromechanical` with the fault models of :mod:`fxtc.faults` (saturation
included) and a :class:`fxtc.references.Sine` reference (:func:`compiled_spec`), and such a
plant seen through assumed coordinates or a noisy measurement (:func:`engine_spec`; both in
:mod:`fxtc.ensemble_compiled`); every other plant goes through its ``rhs_many`` in the
NumPy loop. Both give the same bits, and both compute the effort metrics (``tv_u``,
``rms_u``) online.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc import _fxtc
from fxtc.ensemble_compiled import compiled_spec, engine_spec
from fxtc.ensemble_plant import PlantView, Unusable, error_name, take
from fxtc.errors import FxtcError
from fxtc.faults import take_runs
from fxtc.result import THRESHOLDS

__all__ = ["PlantView", "Spec", "Unusable", "compiled_spec", "engine_spec", "run_block", "take"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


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
    records: tuple[FloatArray, FloatArray, FloatArray] | None = None
    #: First sample of the window of ``tv_u`` and ``rms_u``.
    effort_from: int = 0
    #: ``noise(samples, runs, n_x)``: the measurement offsets of a noisy plant that runs
    #: compiled (:func:`engine_spec`).
    noise: Callable[[int, int, int], Any] | None = None


def _plant_error(err: BaseException, t: float, dt: float) -> tuple[str, str]:
    """Message and class name of a plant failure, as :func:`fxtc.simulate` records it."""
    if isinstance(err, ArithmeticError | ValueError):
        return f"plant integration failed on [{t!r}, {t + dt!r}): {err}", "NumericalError"
    return f"plant integration failed on [{t!r}, {t + dt!r}): {error_name(err)}: {err}", (
        "FxtcError"
    )


def _rk4(spec: Spec, plant: PlantView, t: float, X: FloatArray, V: FloatArray) -> FloatArray:
    rhs, what, copy = plant.rhs, plant.rhs_name, plant.copy
    h = spec.dt / spec.substeps
    h2 = 0.5 * h
    h6 = h / 6.0
    shape = X.shape
    for m in range(spec.substeps):
        ts = t + m * h
        k1 = take(rhs(ts, X, V), what, shape, copy)
        k2 = take(rhs(ts + h2, X + h2 * k1, V), what, shape, copy)
        k3 = take(rhs(ts + h2, X + h2 * k2, V), what, shape, copy)
        k4 = take(rhs(ts + h, X + h * k3, V), what, shape, copy)
        X = X + h6 * (k1 + 2.0 * (k2 + k3) + k4)
    return X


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


def _sample_text(err: BaseException, t: float, k: int, source: str = "") -> tuple[str, str]:
    """Message and class name of a callback's failure at sample ``k``.

    The text is :func:`fxtc.simulate`'s (``"sample k (t = ...): Type: message"``, the class
    name kept for an fxtc error too, such as a sweep's timeout); a reference error says
    ``reference:`` after the sample (one error of the callable every run shares).
    """
    fxtc_own = isinstance(err, FxtcError) and not isinstance(err, Unusable)
    kind = type(err).__name__ if fxtc_own else "FxtcError"
    return f"sample {k} (t = {t!r}): {source}{error_name(err)}: {err}", kind


def _measure_row(
    one: Callable[[int], PlantView], X: FloatArray, name: str, n: int, copy: bool, i: int
) -> FloatArray:
    measure = one(i).measure
    if measure is None:
        return X[i]  # type: ignore[no-any-return]
    row: FloatArray = take(measure(X[i : i + 1]), name, (1, n), copy)[0]
    return row


def _actuate_row(
    one: Callable[[int], PlantView], U: FloatArray, name: str, copy: bool, i: int
) -> FloatArray:
    actuate = one(i).actuate
    if actuate is None:
        return U[i : i + 1]
    row: FloatArray = take(actuate(U[i : i + 1]), name, (1,), copy)[0]
    return row


def _rk4_row(
    spec: Spec,
    one: Callable[[int], PlantView],
    t: float,
    X: FloatArray,
    V: FloatArray,
    i: int,
) -> FloatArray:
    row: FloatArray = _rk4(spec, one(i), t, X[i : i + 1], V[i : i + 1])[0]
    return row


def _rows(
    call: Callable[[int], FloatArray], alive: BoolArray, out: FloatArray
) -> dict[int, BaseException]:
    """Fill ``out[i] = call(i)`` for every live run ``i``; return the errors of the others."""
    errors: dict[int, BaseException] = {}
    for i in np.flatnonzero(alive).tolist():
        try:
            with np.errstate(all="ignore"):
                out[i] = call(i)
        except Exception as err:
            errors[i] = err
    return errors


def run_block(spec: Spec, lo: int, hi: int, threads: int | None) -> dict[str, Any]:
    """Run the runs ``lo .. hi - 1`` to the end; return their per-run results.

    A callback's error of one run (plant, fault, ``measure``, ``actuate``) stops that run
    alone (the block's call is repeated run by run to find it); a reference error stops every
    run of the block at that sample, as it would stop each :func:`fxtc.simulate`. An output
    that no run can use (a wrong shape, complex values) at the first sample is raised.
    """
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
        rec_x, rec_u, rec_z = _record_arrays(spec, lo, hi)
        zbuf = np.zeros((m, n))
    plant = spec.plant
    if (lo, hi) != (0, total):
        plant = PlantView(take_runs(spec.raw_plant, lo, hi, total), warn=False)
    single: dict[int, PlantView] = {}

    def one(i: int) -> PlantView:
        """Return the plant of the block's run ``i`` alone (to find which runs fail)."""
        view = single.get(i)
        if view is None:
            view = PlantView(take_runs(spec.raw_plant, lo + i, lo + i + 1, total), warn=False)
            single[i] = view
        return view

    def stop_runs(errors: dict[int, BaseException], k_stop: int, text: Callable[..., Any]) -> None:
        nonlocal dead_seen
        if not errors:
            return
        mask = np.zeros(m, dtype=bool)
        for i, err in errors.items():
            mask[i] = True
            halt_msg[i] = text(err)
        bank.halt(k_stop, mask)
        bank.running(alive)
        dead_seen = True

    measure, actuate, copy = plant.measure, plant.actuate, plant.copy
    # The bank counts sample k in its metrics before actuate(u_k) runs, and fxtc.simulate
    # counts no sample whose actuate failed: with a user's actuate the metrics are kept before
    # each step, and a run that fails there gets those back (``restore``).
    keep = actuate is not None and copy
    restore: dict[int, dict[str, Any]] = {}
    interrupted_at: int | None = None
    tick_every = max(1, steps // 200)
    k = 0
    try:
        for k in range(steps + 1):
            if spec.stop.is_set():
                interrupted_at = k
                break
            t = k * dt
            sample = partial(_sample_text, t=t, k=k)
            by_reference = partial(_sample_text, t=t, k=k, source="reference: ")
            try:
                xd, xd_dot, xd_ddot = spec.reference(t)
            except Exception as err:
                stop_runs(dict.fromkeys(np.flatnonzero(alive).tolist(), err), k, by_reference)
                break
            XC = X
            if measure is not None:
                name = plant.measure_name
                try:
                    XC = take(measure(X), name, (m, n), copy)
                except Unusable as err:
                    if k == 0:
                        raise
                    XC = np.zeros((m, n))
                    stop_runs(dict.fromkeys(np.flatnonzero(alive).tolist(), err), k, sample)
                except Exception:
                    XC = np.zeros((m, n))
                    errors = _rows(
                        partial(_measure_row, one, X, name, n, copy),
                        alive,
                        XC,
                    )
                    stop_runs(errors, k, sample)
                if not alive.any():
                    break
            rec = bool(every) and k % every == 0
            before = bank.metrics() if keep else None
            try:
                stopped = bank.step(
                    k, t, XC, xd, xd_dot, xd_ddot, dt, end_arg, U, zbuf if rec else None
                )
            except (TypeError, ValueError) as err:  # the reference's values (checked first)
                stop_runs(dict.fromkeys(np.flatnonzero(alive).tolist(), err), k, by_reference)
                break
            if stopped:
                bank.running(alive)
                dead_seen = True
            if dead_seen:
                U[~alive] = 0.0
            V = U
            if actuate is not None:
                name = plant.actuate_name
                try:
                    V = take(actuate(U), name, (m,), copy)
                except Unusable as err:
                    if k == 0:
                        raise
                    V = U.copy()
                    errors = dict.fromkeys(np.flatnonzero(alive).tolist(), err)
                    stop_runs(errors, k, sample)
                    _keep_rows(restore, before, errors)
                except Exception:
                    V = U.copy()
                    errors = _rows(
                        partial(_actuate_row, one, U, name, copy),
                        alive,
                        V,
                    )
                    stop_runs(errors, k, sample)
                    _keep_rows(restore, before, errors)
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
            integration = partial(_plant_error, t=t, dt=dt)
            try:
                with np.errstate(all="ignore"):
                    Xn = _rk4(spec, plant, t, X, V)
            except Unusable as err:
                if k == 0:
                    raise
                stop_runs(dict.fromkeys(np.flatnonzero(alive).tolist(), err), k + 1, integration)
                break
            except Exception:
                Xn = X.copy()
                errors = _rows(
                    partial(_rk4_row, spec, one, t, X, V),
                    alive,
                    Xn,
                )
                stop_runs(errors, k + 1, integration)
            if dead_seen:
                np.copyto(Xn, X0, where=~alive[:, None])  # park stopped runs at a finite state
            X = Xn
    except KeyboardInterrupt:
        interrupted_at = k
    return _collect(
        spec, lo, bank, halt_msg, interrupted_at, xpeak, vmin, vmax, rec_x, rec_u, rec_z,
        restore, effort=(tv, sumsq, count),
    )  # fmt: skip


def _keep_rows(
    restore: dict[int, dict[str, Any]], before: dict[str, Any] | None, rows: dict[int, Any]
) -> None:
    """Keep the metrics of ``rows`` from before this sample's step (``before``, if kept)."""
    if before is None:
        return
    for i in rows:
        restore[i] = {key: np.copy(values[i]) for key, values in before.items()}


def _record_arrays(spec: Spec, lo: int, hi: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Return the trajectory arrays of runs ``lo .. hi - 1`` (views of the call's, if any)."""
    if spec.records is not None:
        x, u, z = spec.records
        return x[lo:hi], u[lo:hi], z[lo:hi]
    K = spec.steps // spec.record_every + 1
    m, nx = hi - lo, spec.x0.shape[1]
    return np.full((m, K, nx), np.nan), np.full((m, K), np.nan), np.full((m, K, spec.n), np.nan)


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
    restore: dict[int, dict[str, Any]] | None = None,
    *,
    effort: tuple[FloatArray, FloatArray, npt.NDArray[np.int64]],
) -> dict[str, Any]:
    dt = spec.dt
    met = bank.metrics()
    for i, row in (restore or {}).items():  # runs whose actuate failed after the step
        for key, value in row.items():
            met[key][i] = value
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
