"""Neuroadaptive fixed-time control of full-state-constrained strict-feedback systems.

The compiled :class:`Controller` implements the control law; the pure-Python modules around it
serve research use:

* :mod:`fxtc.plants` - the paper's example plants (Example A, the electromechanical system);
* :mod:`fxtc.faults` - actuator-fault profiles and models, :func:`fxtc.faults.with_fault`;
* :mod:`fxtc.presets` - the gains of both examples;
* :func:`simulate` / :class:`SimulationResult` - sampled-data closed loops and their metrics;
* :mod:`fxtc.references` - reference signals (:class:`Sine` and the others);
* :func:`admissibility` / :func:`admissible_start` - which starts the barriers accept
  (:mod:`fxtc.feasibility`);
* :func:`simulate_many` / :class:`EnsembleResult` - many runs at compiled speed, metrics
  computed online;
* :mod:`fxtc.plotting` - the paper's figures (matplotlib);
* :mod:`fxtc.reference` - a pure-NumPy implementation of the same law (test oracle);
* :mod:`fxtc.config` - the configuration schema and its TOML/JSON files (validated by the
  core);
* :mod:`fxtc.scenario` - scenario files of ``fxtc simulate``;
* :mod:`fxtc.case` - :class:`~fxtc.case.Case`, one closed-loop case, and how to build it;
* :mod:`fxtc.protocol` - :class:`StepController`, the interface every controller satisfies;
* :mod:`fxtc.baselines` - baseline controllers (dynamic surface, asymptotic barrier) with
  the same step interface;
* :mod:`fxtc.analysis` - Monte Carlo over initial states and the fixed-time check;
* :mod:`fxtc.study` - the paper's simulation study (``fxtc reproduce``).
"""

from __future__ import annotations

import importlib
import types

from fxtc import _fxtc, config, faults, plants, plotting, presets
from fxtc._fxtc import Controller, StepRecord
from fxtc.config import load_config
from fxtc.ensemble import EnsembleResult, simulate_many
from fxtc.errors import (
    BarrierViolation,
    ConfigError,
    FxtcError,
    FxtcWarning,
    InputError,
    NumericalError,
    RunFailureWarning,
)
from fxtc.feasibility import admissibility, admissible_start
from fxtc.protocol import StepController
from fxtc.references import Sine
from fxtc.simulation import SimulationResult, simulate

#: Submodules imported on first attribute access (``fxtc.montecarlo.run(...)`` works after
#: ``import fxtc``) rather than at ``import fxtc``, which stays light for real-time loops.
_LAZY_SUBMODULES = frozenset(
    {
        "analysis",
        "baselines",
        "case",
        "claims",
        "control",
        "feasibility",
        "montecarlo",
        "protocol",
        "reference",
        "references",
        "reproduce",
        "scenario",
        "study",
        "tune",
    }
)


def __getattr__(name: str) -> types.ModuleType:
    """Import a lazy submodule of :mod:`fxtc` on first access.

    Parameters
    ----------
    name : str
        The attribute looked up on the package.

    Returns
    -------
    types.ModuleType
        The submodule ``fxtc.<name>``.

    Raises
    ------
    AttributeError
        If `name` is neither an attribute nor a lazy submodule of the package.
    """
    if name in _LAZY_SUBMODULES:
        return importlib.import_module(f"fxtc.{name}")
    raise AttributeError(f"module 'fxtc' has no attribute {name!r}")


def __dir__() -> list[str]:
    """List the package's attributes, its lazy submodules included.

    Returns
    -------
    list of str
        The names :func:`dir` shows for :mod:`fxtc`.
    """
    return sorted(set(globals()) | _LAZY_SUBMODULES)


#: The package version: the crate version of the workspace ``Cargo.toml``, its single source.
__version__: str = _fxtc.__version__

__all__ = [
    "BarrierViolation",
    "ConfigError",
    "Controller",
    "EnsembleResult",
    "FxtcError",
    "FxtcWarning",
    "InputError",
    "NumericalError",
    "RunFailureWarning",
    "SimulationResult",
    "Sine",
    "StepController",
    "StepRecord",
    "__version__",
    "admissibility",
    "admissible_start",
    "config",
    "faults",
    "load_config",
    "plants",
    "plotting",
    "presets",
    "simulate",
    "simulate_many",
]
