"""Gains from requirements: a multi-objective search of a configuration on scenarios.

:func:`tune` searches the knobs of a configuration (default every gain of the law, or of a
baseline) with Optuna (an optional dependency: ``pip install "fxtc[tune]"``) on
:func:`fxtc.simulate_many`, scoring each configuration by the worst case of its objectives
over a set of training :class:`Scenario` s, under requirements given as constraints, and
reports its Pareto front on held-out scenarios. ``fxtc tune SPEC.toml`` runs it from a file
(:mod:`fxtc.tune.spec`). The modules: :mod:`~fxtc.tune.knobs`, :mod:`~fxtc.tune.scenarios`,
:mod:`~fxtc.tune.search`, :mod:`~fxtc.tune.result`, :mod:`~fxtc.tune.spec`.
"""

from fxtc.tune.knobs import Knob, default_knobs, knobs_from_ranges
from fxtc.tune.result import TuneResult
from fxtc.tune.scenarios import METRICS, Scenario, evaluate, sample_scenarios
from fxtc.tune.search import OBJECTIVES, tune

__all__ = [
    "METRICS",
    "OBJECTIVES",
    "Knob",
    "Scenario",
    "TuneResult",
    "default_knobs",
    "evaluate",
    "knobs_from_ranges",
    "sample_scenarios",
    "tune",
]
