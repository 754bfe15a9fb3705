"""The cases of the study: the paper's runs, the baselines, and the extras' settings.

Cases (``docs/law.md`` §10 and §14), each 20 s:

* Example A (74), ``x(0) = [0.2, -0.3]``, ``xd = 0.5 sin t``, ``dt = 1e-3``: incipient fault
  (``nu = 8``) and abrupt fault, each at ``T0 = 10`` and ``T0 = 4``, in both modes (8 cases);
* the electromechanical system (77), ``x(0) = [0.2, 0, 0]``, ``xd = sin t``, ``dt = 1e-4``,
  abrupt voltage fault at ``T0 = 10``, both modes (2 cases); with ``extra=True`` also the
  start at rest ``x(0) = 0`` (2 more cases);
* the baselines of :mod:`fxtc.baselines` on the Example A cases at ``T0 = 10``
  (:func:`baseline_cases`).

Every case is a :class:`fxtc.case.Case`.
"""

from __future__ import annotations

import functools
from typing import Any

from fxtc import baselines, presets
from fxtc.case import Case, controller_class

__all__ = [
    "BASELINE_VARIANTS",
    "EXTRAS_THRESHOLD",
    "EXTRA_OUTPUTS",
    "FT_CONTROLLERS",
    "FT_DT",
    "FT_LEVELS",
    "MC_BOX",
    "MC_DT",
    "MC_SAMPLES",
    "NBAR_T_END",
    "baseline_cases",
    "baseline_gains",
    "default_cases",
    "extras_factory",
    "law_controller",
]

#: Baselines of ``baselines.md``: ``(mode of the case, label)``.
BASELINE_VARIANTS = (
    ("dsc", "DSC"),
    ("dsc-noff", "DSC, no feedforward"),
    ("blf", "BLF"),
    ("blf-noff", "BLF, no feedforward"),
)
#: Monte Carlo over initial states: samples per mode, box of ``x(0)``, sampling period.
MC_SAMPLES = 200
MC_BOX = ((-0.6, 0.6), (-1.0, 1.0))
MC_DT = 1e-3
#: Fixed-time check: distances ``|z_1(0)|/kb_1``, sampling period, controllers.
FT_LEVELS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99)
FT_DT = 1e-4
FT_CONTROLLERS = ("paper", "compensated", "blf")
#: The Monte Carlo and the law's fixed-time runs last ``t_end`` (20 s), through the engine.
#: Window of the ``Nbar`` estimate of the fixed-time sweep [s] (its first seconds).
NBAR_T_END = 2.0
#: Settling band of the extras.
EXTRAS_THRESHOLD = 0.05
#: Files written by the extras.
EXTRA_OUTPUTS = (
    "baselines.md",
    "baselines.json",
    "fixed_time.md",
    "fixed_time.json",
    "fixed_time.png",
)


def default_cases(t_end: float = 20.0, extra: bool = False) -> list[Case]:
    """Return the cases of the reproduction.

    Parameters
    ----------
    t_end : float, optional
        Final time of every case [s] (default 20).
    extra : bool, optional
        Also run the electromechanical system from rest, ``x(0) = [0, 0, 0]``.

    Returns
    -------
    list of fxtc.case.Case
        Example A: 2 faults x 2 onsets x 2 modes; electromechanical: 2 modes (4 with
        ``extra``).
    """
    cases = []
    for fault in ("incipient", "abrupt"):
        for T0 in (10.0, 4.0):
            for mode in ("paper", "compensated"):
                cases.append(
                    Case(
                        name=f"A_{fault}_T0-{T0:g}_{mode}",
                        example="A",
                        fault=fault,
                        mode=mode,
                        dt=1e-3,
                        T0=T0,
                        t_end=t_end,
                        x0=(0.2, -0.3),
                        nu=8.0 if fault == "incipient" else None,
                    )
                )
    starts = [((0.2, 0.0, 0.0), "")]
    if extra:
        starts.append(((0.0, 0.0, 0.0), "_rest"))
    for x0, tag in starts:
        for mode in ("paper", "compensated"):
            cases.append(
                Case(
                    name=f"EM_abrupt_T0-10{tag}_{mode}",
                    example="electromechanical",
                    fault="abrupt",
                    mode=mode,
                    dt=1e-4,
                    T0=10.0,
                    t_end=t_end,
                    x0=x0,
                )
            )
    return cases


def baseline_cases(t_end: float = 20.0) -> list[Case]:
    """Return the baseline runs: Example A, both faults at ``T0 = 10``, every variant.

    Parameters
    ----------
    t_end : float, optional
        Final time [s] (default 20).

    Returns
    -------
    list of fxtc.case.Case
        ``2 faults x len(BASELINE_VARIANTS)`` cases, named ``A_{fault}_T0-10_{mode}``,
        whose ``mode`` names the baseline and ``title`` its label.
    """
    out = []
    for case in default_cases(t_end):
        if case.example != "A" or case.T0 != 10.0 or case.mode != "paper":
            continue
        stem = case.name.rsplit("_", 1)[0]
        for mode, label in BASELINE_VARIANTS:
            out.append(
                Case(
                    name=f"{stem}_{mode}",
                    example=case.example,
                    fault=case.fault,
                    mode=mode,
                    dt=case.dt,
                    T0=case.T0,
                    t_end=case.t_end,
                    x0=case.x0,
                    nu=case.nu,
                    title=label,
                )
            )
    return out


def law_controller(controller: str, mode: str) -> Any:
    """Build the fixed-time law with the Example A gains (a picklable factory target).

    Parameters
    ----------
    controller : {"compiled", "reference"}
        Implementation.
    mode : {"paper", "compensated"}
        Mode of the law.

    Returns
    -------
    object
        A new controller.
    """
    return controller_class(controller).from_config(presets.example_a_config(mode))


def baseline_gains(name: str) -> dict[str, list[float]]:
    """Return the Example A gains of a baseline of the extras.

    Parameters
    ----------
    name : {"dsc", "blf"}
        The baseline.

    Returns
    -------
    dict
        ``k`` and ``tau`` (and ``c``, ``kb`` for ``"blf"``), lists of floats.
    """
    gains = baselines.EXAMPLE_A_BLF_GAINS if name == "blf" else baselines.EXAMPLE_A_DSC_GAINS
    return {k: [float(x) for x in v] for k, v in gains.items()}


def extras_factory(name: str, controller: str = "compiled") -> Any:
    """Return a picklable factory of an Example A controller of the extras.

    Parameters
    ----------
    name : str
        ``"paper"`` or ``"compensated"`` (the fixed-time law), ``"dsc"`` or ``"blf"`` (a
        baseline with feedforward).
    controller : {"compiled", "reference"}, optional
        Implementation of the fixed-time law.

    Returns
    -------
    functools.partial
        Called with no argument, it builds a fresh controller.
    """
    if name in ("paper", "compensated"):
        return functools.partial(law_controller, controller, name)
    return functools.partial(baselines.example_a_baseline, name)
