"""Monte Carlo over given initial states of Example A, for the study (``fxtc reproduce``).

:func:`monte_carlo_starts` runs full-length Example A runs (no fault) from given starts
through the engine and returns an :class:`fxtc.analysis.MonteCarloResult`, the type the
study's Monte Carlo section reads. The per-state peaks ``max_abs_x`` come from the recorded
states; the filter slopes ``nbar`` are not available (NaN), since the engine does not keep
the virtual controls.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd  # type: ignore[import-untyped, unused-ignore]

from fxtc import plants, presets
from fxtc.analysis import ADMISSIBLE, INADMISSIBLE, VIOLATED, MonteCarloResult, StartOutcome
from fxtc.ensemble import simulate_many
from fxtc.errors import ConfigError
from fxtc.references import Sine

__all__ = ["monte_carlo_starts", "outcomes_from_table"]

_BANDS = (0.05, 0.02, 0.01)


def outcomes_from_table(table: pd.DataFrame, threshold: float, xd0: float, dt: float) -> list[Any]:
    """Turn rows of the metrics table into :class:`fxtc.analysis.StartOutcome` records.

    Parameters
    ----------
    table : pandas.DataFrame
        Rows with ``x0_1..``, ``violation``, ``violation_stage``, ``violation_k``,
        ``t_c_<threshold>`` and ``state_margin_min``.
    threshold : float
        Settling band, one of 0.05, 0.02, 0.01.
    xd0 : float
        Reference at ``t = 0`` (for ``z1_0 = x0_1 - xd0``).
    dt : float
        Sampling period [s] (the violation time is ``violation_k * dt``).

    Returns
    -------
    list of fxtc.analysis.StartOutcome
        One per row (``max_abs_x`` and ``nbar`` are ``None``).
    """
    tc_col = f"t_c_{threshold}"
    xcols = sorted(
        (c for c in table.columns if c.startswith("x0_") and c[3:].isdigit()),
        key=lambda c: int(c[3:]),
    )
    out = []
    for rec in table.to_dict("records"):
        viol = rec.get("violation")
        stopped = isinstance(viol, str)
        k = rec.get("violation_k")
        k_int = (
            None if k is None or (isinstance(k, float) and math.isnan(k)) or k is pd.NA else int(k)
        )
        status = ADMISSIBLE if not stopped else (INADMISSIBLE if k_int == 0 else VIOLATED)
        stage = rec.get("violation_stage")
        stage_int = (
            None
            if stage is None or stage is pd.NA or (isinstance(stage, float) and math.isnan(stage))
            else int(stage)
        )
        tc = rec.get(tc_col)
        margin = rec.get("state_margin_min")
        x0 = tuple(float(rec[c]) for c in xcols)
        out.append(
            StartOutcome(
                x0=x0,
                z1_0=x0[0] - xd0,
                status=status,
                error_kind=(
                    None
                    if not stopped
                    else viol.split(":")[0]
                    if "barrier" not in viol
                    else "BarrierViolation"
                ),
                violation_index=stage_int,
                violation_time=None if k_int is None else k_int * dt,
                settling_time=None
                if status != ADMISSIBLE or tc is None or (isinstance(tc, float) and math.isnan(tc))
                else float(tc),
                max_abs_x=None,
                state_exceeded=bool(
                    margin is not None
                    and not (isinstance(margin, float) and math.isnan(margin))
                    and margin <= 0.0
                ),
                nbar=None,
            )
        )
    return out


def monte_carlo_starts(
    x0: npt.ArrayLike,
    *,
    mode: str = "paper",
    t_end: float = 20.0,
    dt: float = 1e-3,
    threshold: float = 0.05,
    threads: int | None = None,
    info: Mapping[str, Any] | None = None,
    peaks: bool = True,
) -> Any:
    """Full-length Example A runs from given starts (the study's Monte Carlo).

    Parameters
    ----------
    x0 : array_like
        ``(M, 2)`` initial states (e.g. :func:`fxtc.analysis.sample_box`).
    mode : {"paper", "compensated"}, optional
        Control-law mode.
    t_end : float, optional
        Length of each run [s] (default 20).
    dt : float, optional
        Sampling period [s].
    threshold : float, optional
        Settling band (0.05, 0.02 or 0.01); the settling time is ``t_c`` of that band.
    threads : int or None, optional
        Engine threads (default: all cores).
    info : Mapping, optional
        Metadata stored in the result (e.g. ``box``, ``seed``); ``state_bounds`` defaults to
        Example A's.
    peaks : bool, optional
        Record every sample of ``x`` to give the exact per-state peaks ``max_abs_x``
        (default; memory ``16 M (t_end/dt)`` bytes per state). Otherwise ``max_abs_x`` is
        NaN.

    Returns
    -------
    fxtc.analysis.MonteCarloResult
        Per-start classes, settling times, violations and peaks, in the order of ``x0``
        (``nbar`` is NaN: the engine does not keep the virtual controls).

    Raises
    ------
    fxtc.errors.ConfigError
        For a band other than 0.05, 0.02 or 0.01, or an ``x0`` that is not ``(M, 2)``.
    """
    if threshold not in _BANDS:
        raise ConfigError(f"threshold = {threshold!r}: must be 0.05, 0.02 or 0.01", "threshold")
    starts = np.asarray(x0, dtype=np.float64)
    if starts.ndim != 2 or starts.shape[1] != 2 or starts.shape[0] < 1:
        raise ConfigError(f"x0 has shape {starts.shape}: expected (M, 2), M >= 1", "x0")
    ref = Sine(0.5, 1.0)
    result = simulate_many(
        plants.ExampleA(),
        presets.example_a_config(mode),
        starts,
        t_end,
        dt,
        ref,
        threads=threads,
        progress=False,
        record_every=1 if peaks else 0,
    )
    table = result.metrics
    outcomes = outcomes_from_table(table, threshold, ref(0.0)[0], dt)
    if peaks and result.x is not None:
        peak = np.fmax.reduce(np.abs(result.x), axis=1)  # NaN only where nothing was recorded
        outcomes = [
            o if np.isnan(p).all() else dataclasses.replace(o, max_abs_x=tuple(map(float, p)))
            for o, p in zip(outcomes, peak, strict=True)
        ]
    meta = {"state_bounds": list(plants.ExampleA.state_bounds), **dict(info or {})}
    return MonteCarloResult.from_outcomes(outcomes, threshold, t_end, dt, meta)
