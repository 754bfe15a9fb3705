"""Neuroadaptive fixed-time control of full-state-constrained strict-feedback systems.

The compiled :class:`Controller` implements the control law; the pure-Python modules around it
serve research use:

* :mod:`fxtc.plants` - the paper's example plants (Example A, the electromechanical system);
* :mod:`fxtc.faults` - actuator-fault profiles and models, :func:`fxtc.faults.with_fault`;
* :mod:`fxtc.presets` - the gains of both examples;
* :func:`simulate` / :class:`SimulationResult` / :class:`Sine` - sampled-data closed loops
  and their metrics;
* :func:`simulate_many` / :class:`EnsembleResult` - many runs at compiled speed, metrics
  computed online;
* :mod:`fxtc.plotting` - the paper's figures (matplotlib);
* :mod:`fxtc.reference` - a pure-NumPy implementation of the same law (test oracle);
* :mod:`fxtc.config` - configuration validation and TOML/JSON files;
* :mod:`fxtc.baselines` - baseline controllers (dynamic surface, asymptotic barrier) with
  the same step interface;
* :mod:`fxtc.analysis` - Monte Carlo over initial states and the fixed-time check.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from fxtc import config, faults, plants, plotting, presets
from fxtc._fxtc import Controller
from fxtc.config import load_config
from fxtc.ensemble import EnsembleResult, simulate_many
from fxtc.errors import (
    BarrierViolation,
    ConfigError,
    FxtcError,
    FxtcWarning,
    InputError,
    NumericalError,
)
from fxtc.simulation import SimulationResult, Sine, simulate

try:
    __version__ = version("fxtc")
except PackageNotFoundError:  # running from a source tree
    __version__ = "0.1.0"

__all__ = [
    "BarrierViolation",
    "ConfigError",
    "Controller",
    "EnsembleResult",
    "FxtcError",
    "FxtcWarning",
    "InputError",
    "NumericalError",
    "SimulationResult",
    "Sine",
    "__version__",
    "config",
    "faults",
    "load_config",
    "plants",
    "plotting",
    "presets",
    "simulate",
    "simulate_many",
]
