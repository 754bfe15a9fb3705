"""``fxtc reproduce``: the names of :mod:`fxtc.study` and :mod:`fxtc.case` in one place.

:func:`reproduce` runs the paper's cases and writes ``metrics.json``, ``table1.md``, the
figures and (with ``extras``) the comparison with the baselines and the fixed-time check;
see :mod:`fxtc.study.run` for the files and their schema. The claims studies are one more
command, ``fxtc claims`` (:data:`CLAIMS_COMMAND`).
"""

# ruff: noqa: F401 - every import is a re-export, listed in __all__ below

from __future__ import annotations

from fxtc.case import CONTROLLERS, METRIC_KEYS, Case, controller_class, metrics_row
from fxtc.study.cases import (
    BASELINE_VARIANTS,
    EXTRA_OUTPUTS,
    EXTRAS_THRESHOLD,
    FT_CONTROLLERS,
    FT_DT,
    FT_LEVELS,
    MC_BOX,
    MC_DT,
    MC_SAMPLES,
    NBAR_T_END,
    baseline_cases,
    baseline_gains,
    default_cases,
    extras_factory,
    law_controller,
)
from fxtc.study.report import (
    PAPER_TABLE_I,
    format_baselines,
    format_fixed_time,
    format_metrics_table,
    format_table1,
)
from fxtc.study.run import CLAIMS_COMMAND, MAX_T_END, reproduce, run_case

#: Every name above (the names of this module are those of its sources).
__all__ = sorted(name for name in dir() if not name.startswith("_") and name != "annotations")
