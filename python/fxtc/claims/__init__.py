"""The paper's claims, tested: feasibility, fixed-time evidence, baselines, robustness.

``fxtc claims --out DIR`` (:func:`fxtc.claims.run.run_claims`) writes every result file;
`docs/analysis.md` explains them and `docs/results.md` sorts the claims into supported,
vacuous, refuted and not tested, each with its limits. :class:`Saturation`, the fault model
``|u| <= U`` the robustness study uses, is :class:`fxtc.faults.Saturation`, re-exported
here. The modules:

* :mod:`~fxtc.claims.bound` - ``Delta``, ``V_inf`` and the bound (72) beside ``T_max``;
* :mod:`~fxtc.claims.band` - the band-width diagnostic (time per e-fold);
* :mod:`~fxtc.claims.sweep` - the initial-error sweep from common plant states;
* :mod:`~fxtc.claims.tuning` - the equal-count gain search and the Pareto fronts;
* :mod:`~fxtc.claims.robustness` - noise, sampling, saturation, mismatch, fault sweeps;
* :mod:`~fxtc.claims.integral` - :class:`IntegralBaseline`, a baseline with integral action;
* :mod:`~fxtc.claims.batch` - many runs of every family, and the metric definitions.
"""

from __future__ import annotations

from fxtc.claims.bound import fixed_time_residual
from fxtc.claims.integral import IntegralBaseline
from fxtc.faults import Saturation

__all__ = ["IntegralBaseline", "Saturation", "fixed_time_residual"]
