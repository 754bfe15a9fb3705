"""``fxtc reproduce``: the names of :mod:`fxtc.study` and :mod:`fxtc.case` in one place.

:func:`reproduce` runs the paper's cases and writes ``metrics.json``, ``table1.md``, the
figures and (with ``extras``) the comparison with the baselines and the fixed-time check;
see :mod:`fxtc.study.run` for the files and their schema.
"""

from __future__ import annotations

from fxtc.case import CONTROLLERS, METRIC_KEYS, Case, controller_class, metrics_row
from fxtc.study.cases import (
    BASELINE_VARIANTS,
    EXTRA_OUTPUTS,
    EXTRAS_T_END,
    EXTRAS_THRESHOLD,
    FT_CONTROLLERS,
    FT_DT,
    FT_LEVELS,
    MC_BOX,
    MC_DT,
    MC_SAMPLES,
    baseline_cases,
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
from fxtc.study.run import MAX_T_END, reproduce, run_case

__all__ = [
    "BASELINE_VARIANTS",
    "CONTROLLERS",
    "EXTRAS_THRESHOLD",
    "EXTRAS_T_END",
    "EXTRA_OUTPUTS",
    "FT_CONTROLLERS",
    "FT_DT",
    "FT_LEVELS",
    "MAX_T_END",
    "MC_BOX",
    "MC_DT",
    "MC_SAMPLES",
    "METRIC_KEYS",
    "PAPER_TABLE_I",
    "Case",
    "baseline_cases",
    "controller_class",
    "default_cases",
    "extras_factory",
    "format_baselines",
    "format_fixed_time",
    "format_metrics_table",
    "format_table1",
    "law_controller",
    "metrics_row",
    "reproduce",
    "run_case",
]
