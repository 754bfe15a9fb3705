"""The controller families compared by :mod:`fxtc.claims`, for Example A.

Every family is named by a string: ``"paper"`` and ``"compensated"`` (the law,
:func:`fxtc.presets.example_a_config`), ``"dsc"``, ``"blf"`` (:mod:`fxtc.baselines`) and
``"integral"`` (:class:`fxtc.claims.integral.IntegralBaseline`). :func:`run_family` runs
``M`` closed loops of one family with per-run gains through :func:`fxtc.simulate_many`,
where the law and the baselines are lanes of the same compiled bank.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc import baselines, presets
from fxtc._docs import shared_parameters
from fxtc.baselines import EXAMPLE_A_BLF_GAINS, EXAMPLE_A_DSC_GAINS
from fxtc.claims.batch import RunTable, run_batch
from fxtc.claims.integral import EXAMPLE_A_INTEGRAL_GAINS, IntegralBaseline

__all__ = [
    "FAMILIES",
    "LAW_MODES",
    "baseline_config",
    "default_gains",
    "example_a_controllers",
    "run_family",
]

#: The law's modes.
LAW_MODES = ("paper", "compensated")
#: Every family compared.
FAMILIES = ("paper", "compensated", "dsc", "blf", "integral")


def default_gains(family: str) -> dict[str, list[float]]:
    """Return the hand-tuned Example A gains of a baseline family.

    Parameters
    ----------
    family : {"dsc", "blf", "integral"}
        The baseline.

    Returns
    -------
    dict
        Gain lists (``k``, ``tau`` and ``c``/``kb`` or ``ki``).
    """
    table = {"dsc": EXAMPLE_A_DSC_GAINS, "blf": EXAMPLE_A_BLF_GAINS}
    table["integral"] = EXAMPLE_A_INTEGRAL_GAINS
    return {k: list(v) for k, v in table[family].items()}


def example_a_controllers() -> dict[str, Any]:
    """Return the hand-tuned Example A controllers compared by the sweep.

    Returns
    -------
    dict
        ``paper``, ``compensated`` (the law's presets), ``dsc``, ``blf`` and ``integral``
        (with the reported barriers ``kb = [0.6, 1]``), fresh objects.
    """
    return {
        "paper": presets.example_a("paper"),
        "compensated": presets.example_a("compensated"),
        "dsc": baselines.example_a_baseline("dsc"),
        "blf": baselines.example_a_baseline("blf"),
        "integral": IntegralBaseline.from_config({**EXAMPLE_A_INTEGRAL_GAINS, "kb": [0.6, 1.0]}),
    }


def baseline_config(family: str) -> dict[str, Any]:
    """Return the hand-tuned Example A configuration of a baseline, with ``kb = [0.6, 1]``.

    Parameters
    ----------
    family : {"dsc", "blf", "integral"}
        The baseline.

    Returns
    -------
    dict
        ``{"kind": family, "k": ..., "tau": ..., "kb": ..., "feedforward": True}`` and
        ``c`` (BLF) or ``ki`` (integral), for :func:`fxtc.simulate_many`.
    """
    cfg: dict[str, Any] = {"kind": family, **default_gains(family), "feedforward": True}
    cfg.setdefault("kb", [0.6, 1.0])
    return cfg


@shared_parameters
def run_family(
    family: str,
    plant: Any,
    x0: npt.ArrayLike,
    t_end: float,
    dt: float,
    reference: Callable[[float], Any],
    *,
    gains: Mapping[str, npt.ArrayLike] | None = None,
    m: int | None = None,
    T0: float | None = None,
    config: Mapping[str, Any] | None = None,
    keep_z1: bool = False,
) -> RunTable:
    """Run ``M`` closed loops of one family on Example A-like plants.

    Parameters
    ----------
    family : str
        One of :data:`FAMILIES`.
    {plant/many, x0/many, horizon, reference}
    gains : mapping, optional
        Per-run gains ``(M, len)`` (law: configuration fields such as ``c1``; baselines: the
        fields of :data:`fxtc.claims.batch.KINDS`); default the hand-tuned gains.
    m : int, optional
        Number of runs when neither `x0` nor `gains` say it.
    T0 : float, optional
        Fault onset of the error windows (default: the plant's, else none).
    config : mapping, optional
        Base configuration of the law (default the Example A preset of the mode).
    {keep_z1}

    Returns
    -------
    RunTable
        The metrics of every run.
    """
    x0a = np.asarray(x0, dtype=np.float64)
    if family in LAW_MODES:
        cfg = dict(config) if config is not None else presets.example_a_config(family)
        return run_batch(
            plant, cfg, x0a, t_end, dt, reference, overrides=gains, m=m, T0=T0, keep_z1=keep_z1
        )
    cfg = baseline_config(family)
    onset = T0
    if onset is None:
        fault = getattr(plant, "fault", None)
        onset = getattr(fault, "onset", None) if fault is not None else None
    T0_b = math.inf if onset is None else float(onset)
    ovr = None if gains is None else {k: np.atleast_2d(np.asarray(v)) for k, v in gains.items()}
    return run_batch(
        plant, cfg, x0a, t_end, dt, reference, overrides=ovr, m=m, T0=T0_b, keep_z1=keep_z1
    )
