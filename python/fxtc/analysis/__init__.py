"""Analysis over initial states: Monte Carlo settling times and the fixed-time property.

* :mod:`fxtc.analysis.runs` - one run from one initial state and its classification
  (``"inadmissible"``, ``"violated"``, ``"admissible"``), sampling, parallel workers;
* :mod:`fxtc.analysis.monte_carlo` - :func:`monte_carlo_settling` over a box of ``x(0)``;
* :mod:`fxtc.analysis.fixed_time` - :func:`fixed_time_check` (settling time against the
  distance to the barrier, compared with ``T_max``) from starts with a chosen ``z_1(0)``
  that pass the first sample (:func:`fxtc.admissible_start`);
* :mod:`fxtc.analysis.plot` - :func:`plot_fixed_time`.

Every name is importable from :mod:`fxtc.analysis` itself.
"""

from __future__ import annotations

from fxtc.analysis.fixed_time import (
    DEFAULT_LEVELS,
    FixedTimeResult,
    check_identity_coordinates,
    fixed_time_check,
    fixed_time_starts,
)
from fxtc.analysis.monte_carlo import MonteCarloResult, monte_carlo_settling
from fxtc.analysis.plot import plot_fixed_time
from fxtc.analysis.runs import (
    ADMISSIBLE,
    INADMISSIBLE,
    STATUSES,
    VIOLATED,
    StartOutcome,
    estimate_nbar,
    sample_box,
    simulate_start,
    simulate_starts,
)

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
]
