"""The band-width diagnostic of finite-time behaviour: settling time against the band.

From one start, ``t_c(b)`` is the first sample time after which ``|z_1| < b`` holds to the
end of the run. Over geometric bands ``b_0 > b_1 > ...`` the *time per e-fold*

    (t_c(b_{k+1}) - t_c(b_k)) / ln(b_k / b_{k+1})

is constant for an exponential law (``|z_1| ~ e^{-t/T}`` gives ``T``), grows as the error
approaches a floor, and *falls* toward zero for a finite- or fixed-time law
(``|z_1|^{1-alpha}`` decreases linearly in time, so each e-fold takes less time than the one
before) until the error meets its floor (ripple of the reference tracking, sampling). Unlike
a sweep of the initial error, this separates the two behaviours from a single start, at a
sampling period small enough (``dt = 1e-4``) for the sampling floor to be far below the
bands.

It tests finite-time behaviour, not fixed time (uniformity of the settling time in
``V(0)``), and is no evidence of fixed time. It can give false positives: an error that
heads for a zero crossing with a finite slope passes the bands at a time per e-fold
proportional to the band, whatever the controller (a linear one included). One start and no
monotonicity check cannot rule that out (`docs/analysis.md`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc._docs import shared_parameters
from fxtc.claims.controllers import run_family
from fxtc.plants import ExampleA
from fxtc.simulation import Sine

__all__ = ["DEFAULT_BANDS", "band_diagnostic", "settling_times", "time_per_efold"]

FloatArray = npt.NDArray[np.float64]

#: A band pair counts as above the floor when its lower band exceeds FLOOR_FACTOR times the
#: floor (``max |z_1|`` over the last second of the run).
FLOOR_FACTOR = 1.2

#: Bands of the diagnostic: 12 geometric steps from 0.1 to 0.001.
DEFAULT_BANDS: tuple[float, ...] = tuple(float(b) for b in np.geomspace(0.1, 1e-3, 13))


def settling_times(
    t: npt.ArrayLike, z1: npt.ArrayLike, bands: Sequence[float]
) -> list[float | None]:
    """First time after which ``|z_1| < b`` holds until the end, for every band.

    Parameters
    ----------
    t : array_like
        ``(K,)`` sample times.
    z1 : array_like
        ``(K,)`` error ``z_1`` (a NaN, a stopped run, counts as outside every band).
    bands : sequence of float
        Band half-widths ``b > 0``.

    Returns
    -------
    list of float or None
        ``t_c(b)`` per band (``None``: ``|z_1| >= b`` at the last sample).
    """
    ta = np.asarray(t, dtype=np.float64)
    a = np.abs(np.asarray(z1, dtype=np.float64))
    a = np.where(np.isnan(a), np.inf, a)
    out: list[float | None] = []
    for b in bands:
        outside = np.flatnonzero(~(a < b))
        if outside.size == 0:
            out.append(float(ta[0]))
        elif outside[-1] + 1 >= ta.size:
            out.append(None)
        else:
            out.append(float(ta[outside[-1] + 1]))
    return out


def time_per_efold(bands: Sequence[float], t_c: Sequence[float | None]) -> list[float | None]:
    """Time per e-fold between consecutive bands.

    Parameters
    ----------
    bands : sequence of float
        Decreasing bands.
    t_c : sequence of float or None
        Their settling times.

    Returns
    -------
    list of float or None
        ``len(bands) - 1`` values ``(t_c[k+1] - t_c[k]) / ln(b_k / b_{k+1})`` (``None``
        where a settling time is missing).
    """
    out: list[float | None] = []
    for k in range(len(bands) - 1):
        a, b = t_c[k], t_c[k + 1]
        if a is None or b is None:
            out.append(None)
        else:
            out.append((b - a) / math.log(bands[k] / bands[k + 1]))
    return out


@shared_parameters
def band_diagnostic(
    families: Sequence[str] = ("paper", "compensated", "blf", "dsc", "integral"),
    *,
    x0: Sequence[float] = (0.2, -0.3),
    bands: Sequence[float] = DEFAULT_BANDS,
    t_end: float = 3.0,
    dt: float = 1e-4,
    reference: Callable[[float], Any] | None = None,
) -> dict[str, dict[str, Any]]:
    """Run the diagnostic on Example A (no fault) for the hand-tuned controllers.

    Parameters
    ----------
    families : sequence of str
        Controllers (:data:`fxtc.claims.controllers.FAMILIES`).
    x0 : sequence of float
        The common start.
    bands : sequence of float
        Decreasing bands.
    t_end : float
        Horizon [s].
    {dt, reference/default}

    Returns
    -------
    dict
        Per family: ``bands``, ``t_c``, ``time_per_efold``, ``floor`` (``max |z_1|`` over
        the last second), ``time_per_efold_above_floor`` (``None`` for the pairs whose lower
        band is not above :data:`FLOOR_FACTOR` times the floor, where the time measures the
        ripple, not the convergence), ``status`` and the run's ``x0``, ``dt``, ``t_end``.
    """
    ref = reference or Sine(0.5, 1.0)
    out: dict[str, dict[str, Any]] = {}
    for fam in families:
        table = run_family(fam, ExampleA(), [list(x0)], t_end, dt, ref, keep_z1=True)
        t, row = table.info["t"], table.info["z1"][0]
        stop = np.flatnonzero(np.isnan(row))
        tc = settling_times(t, row, bands)
        tail = np.abs(row[t >= t[-1] - 1.0])
        floor = float(np.nanmax(tail)) if tail.size and not np.all(np.isnan(tail)) else None
        efold = time_per_efold(bands, tc)
        above = [
            v if floor is not None and bands[k + 1] > FLOOR_FACTOR * floor else None
            for k, v in enumerate(efold)
        ]
        out[fam] = {
            "bands": [float(b) for b in bands],
            "t_c": tc,
            "time_per_efold": efold,
            "time_per_efold_above_floor": above,
            "floor_factor": FLOOR_FACTOR,
            "floor": floor,
            "status": f"stopped at t = {stop[0] * dt:.4g} s" if stop.size else None,
            "x0": list(x0),
            "dt": dt,
            "t_end": t_end,
        }
    return out


def first_last(efold: Sequence[float | None]) -> tuple[float | None, float | None]:
    """First and last defined time per e-fold.

    Parameters
    ----------
    efold : sequence of float or None
        Output of :func:`time_per_efold`.

    Returns
    -------
    tuple
        ``(first, last)`` defined values (``None`` when there is none).
    """
    vals = [v for v in efold if v is not None]
    return (vals[0], vals[-1]) if vals else (None, None)
