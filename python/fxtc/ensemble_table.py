"""The metrics table of :func:`fxtc.simulate_many`: its columns, missing rows, the warning.

:data:`METRIC_COLUMNS` names the metric columns; :func:`missing_rows` gives the rows of the
runs of a cluster block that did not finish (marked ``"interrupted ..."``);
:func:`warn_failures` warns once when many runs failed with the same callback error, which
:func:`common_failure` finds.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc.errors import RunFailureWarning
from fxtc.result import THRESHOLDS

__all__ = ["METRIC_COLUMNS", "common_failure", "missing_rows", "warn_failures"]

FloatArray = npt.NDArray[np.float64]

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


def missing_rows(x0: FloatArray, columns: dict[str, FloatArray], lo: int, hi: int) -> Any:
    """Return the table rows of runs ``lo .. hi - 1`` of a block not finished on a cluster."""
    import pandas as pd  # type: ignore[import-untyped, unused-ignore]

    m = hi - lo
    data: dict[str, Any] = {"run": np.arange(lo, hi, dtype=np.int64)}
    for j in range(x0.shape[1]):
        data[f"x0_{j + 1}"] = x0[lo:hi, j]
    for name, values in columns.items():
        data[name] = values[lo:hi]
    text = f"interrupted: block of runs {lo}..{hi - 1} not finished on the cluster"
    for name in METRIC_COLUMNS:
        data[name] = np.full(m, np.nan)
    data["violation"] = np.array([text] * m, dtype=object)
    data["violation_stage"] = pd.array([None] * m, dtype="Int64")
    data["violation_k"] = pd.array([None] * m, dtype="Int64")
    data["finite"] = np.ones(m, dtype=bool)
    return pd.DataFrame(data)


def common_failure(violations: Any) -> tuple[int, int, str] | None:
    """Return the callback error that most runs failed with, when two or more did.

    A failure of the plant, its fault or ``measure``/``actuate`` counts; a barrier violation
    of the controller and an error of the reference (one error of the callable all runs
    share) are outcomes and do not.

    Parameters
    ----------
    violations : iterable
        The ``violation`` column of a metrics table.

    Returns
    -------
    tuple or None
        ``(count, total, error)``: the runs that failed with ``error`` (cut to 100
        characters), out of ``total`` runs; ``None`` when no error is shared by two runs.
    """
    causes: dict[str, int] = {}
    total = 0
    for v in violations:
        total += 1
        if not isinstance(v, str):
            continue
        if v.startswith(("plant integration failed on [", "sample ")) and "): " in v:
            cause = v.split("): ", 1)[1]
            if not cause.startswith("reference: "):  # one error of the shared reference
                causes[cause] = causes.get(cause, 0) + 1
    if not causes:
        return None
    cause, count = max(causes.items(), key=lambda item: item[1])
    if count < 2:
        return None
    return count, total, cause if len(cause) <= 100 else cause[:97] + "..."


def warn_failures(violations: Any, stacklevel: int = 2) -> None:
    """Warn once when runs failed with the same callback error (:class:`RunFailureWarning`).

    A failure of the plant, its fault or ``measure``/``actuate`` that several runs share is
    likely a bug of the model rather than an outcome: one warning gives the count and the
    error (see :func:`common_failure`).

    Parameters
    ----------
    violations : iterable
        The ``violation`` column of a metrics table.
    stacklevel : int, optional
        Passed to :func:`warnings.warn`.
    """
    found = common_failure(violations)
    if found is None:
        return
    count, total, text = found
    warnings.warn(
        f"simulate_many: {count} of {total} runs failed with the same error: {text}",
        RunFailureWarning,
        stacklevel=stacklevel + 1,
    )
