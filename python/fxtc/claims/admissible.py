"""The admissible starts of Example A for both modes and both filter initialisations.

A grid over the constraint box ``|x_1| < 0.6, |x_2| < 1`` at ``t = 0`` is mapped by
:func:`fxtc.feasibility.example_a_admissible` (2 s, ``dt = 1e-3``, no fault). A start is
*admissible* when its first sample is accepted (`docs/law.md` §3.1); among the admissible
starts, the result counts those whose state later reaches a bound and those the law stops
later, and the peak ``|u|``. ``filter_init = "state"`` (`docs/law.md` §3.2) is measured when
the installed core supports it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fxtc import Controller, presets
from fxtc._docs import shared_parameters
from fxtc.feasibility import example_a_admissible

__all__ = ["admissible_sets", "filter_init_supported"]


def filter_init_supported() -> bool:
    """Whether the compiled controller accepts ``filter_init = "state"``.

    Returns
    -------
    bool
        ``True`` if a configuration with ``filter_init = "state"`` builds.
    """
    cfg = presets.example_a_config("paper")
    cfg["filter_init"] = "state"
    try:
        ctrl = Controller(cfg)
    except Exception:
        return False
    return bool(ctrl.to_config().get("filter_init") == "state")


@shared_parameters
def admissible_sets(
    grid: tuple[int, int] = (41, 41), *, horizon: float = 2.0, dt: float = 1e-3
) -> dict[str, Any]:
    """Map the admissible set for every mode and filter initialisation.

    Parameters
    ----------
    {grid/admissible, horizon/admissible, dt/admissible}

    Returns
    -------
    dict
        ``{"<filter_init>": {"<mode>": (summary dict, fxtc.feasibility.AdmissibleSet)}}``;
        the summary has ``fraction_admissible``, ``fraction_admissible_exceeding_x_bounds``,
        ``fraction_admissible_violated``, ``grid``, ``box``, ``horizon``, ``dt``,
        ``filter_init``, ``fraction_feasible`` (share of the grid that starts, is never
        stopped and stays inside the box), ``peak_u_max`` and ``peak_u_median`` (over the
        admissible starts).
    """
    inits = ["virtual"] + (["state"] if filter_init_supported() else [])
    out: dict[str, Any] = {}
    for init in inits:
        out[init] = {}
        sets = example_a_admissible(grid, horizon=horizon, dt=dt, filter_init=init)
        for mode, aset in sets.items():
            summary = aset.to_dict()
            summary["filter_init"] = init
            feasible = aset.admissible & ~aset.violated & ~aset.exceeds
            summary["fraction_feasible"] = float(np.mean(feasible))
            peak = aset.peak_u
            pk = peak[np.isfinite(peak)] if peak is not None else np.empty(0)
            summary["peak_u_max"] = float(pk.max()) if pk.size else None
            summary["peak_u_median"] = float(np.median(pk)) if pk.size else None
            out[init][mode] = (summary, aset)
    return out
