"""Feasibility of a start: which initial states the barrier law accepts, and why.

The law is defined only inside its barriers, ``|z_i| < kb_i`` for every stage ``i``. At the
first sample the filters start at ``s_i(0) = varrho_{i-1}(0)``, so ``z_1(0) = x_1(0) - xd(0)``
and ``z_i(0) = x_i(0) - varrho_{i-1}(0)`` for ``i >= 2`` (see ``docs/law.md`` §3 and §8). A start
inside the state constraints ``|x_i| < kc_i`` may still be refused, because ``varrho_1(0)``
can be large; and an accepted start may later leave the state constraints, because the
barriers bound the errors ``z_i``, not the states ``x_i`` for ``i >= 2``.

* :func:`admissibility` reports, for one state, ``z_i(0)``, ``kb_i``, the margin
  ``kb_i - |z_i(0)|`` per stage, whether the first sample is accepted, and a nearby start
  that is;
* :func:`admissible_start` builds a start with a prescribed ``z_1(0)`` and ``z_i(0)`` (it
  probes a copy of the controller for ``varrho_{i-1}(0)``) and checks it;
* :func:`admissible_set` maps the accepted starts of Example A over the ``(x1, x2)`` plane
  at ``t = 0``, with the share of accepted starts that later leave the constraint box;
  :func:`plot_admissible_set` draws it;
* :func:`barriers_from_state_bounds` derives ``kb_i`` from state bounds ``kc_i`` where that
  can be done, and says when the full-state guarantee cannot hold.

Every function works on a copy of the controller: the caller's controller is never changed.
"""

from fxtc.feasibility.admissible_set import (
    AdmissibleSet,
    admissible_document,
    admissible_set,
    example_a_admissible,
    plot_admissible_set,
    plot_admissible_sets,
)
from fxtc.feasibility.start import (
    Admissibility,
    admissibility,
    admissible_start,
    barriers_from_state_bounds,
    varrho_bounds,
)

__all__ = [
    "Admissibility",
    "AdmissibleSet",
    "admissibility",
    "admissible_document",
    "admissible_set",
    "admissible_start",
    "barriers_from_state_bounds",
    "example_a_admissible",
    "plot_admissible_set",
    "plot_admissible_sets",
    "varrho_bounds",
]
