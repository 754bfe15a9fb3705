"""Which runs the compiled loop of :func:`fxtc.simulate_many` covers, and their description.

:func:`compiled_spec` describes :class:`fxtc.ExampleA` and :class:`fxtc.Electromechanical`
with a fault of :mod:`fxtc.faults` and a :class:`fxtc.references.Sine` reference as the
tuples ``fxtc._fxtc._CompiledRuns`` takes; :func:`engine_spec` adds the measurement-noise
hook of a noisy plant. Anything else returns ``None`` and runs in the NumPy loop of
:mod:`fxtc.ensemble_loop`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from fxtc.faults import (
    Abrupt,
    AdditiveFault,
    Bias,
    CompositeFault,
    Incipient,
    LossOfEffectiveness,
    PaperChi,
    Saturation,
    Stuck,
)
from fxtc.plants import Electromechanical, ExampleA
from fxtc.references import Sine

__all__ = ["compiled_spec", "engine_spec"]


def _param(value: Any) -> Any:
    return np.ascontiguousarray(value, dtype=np.float64) if isinstance(value, np.ndarray) else value


def _profile_spec(profile: Any) -> tuple[Any, ...] | None:
    if type(profile) is Abrupt:
        return ("abrupt", _param(profile.T0))
    if type(profile) is Incipient:
        return ("incipient", _param(profile.T0), _param(profile.nu))
    return None


def _fault_spec(fault: Any) -> tuple[Any, ...] | None:
    """Describe the fault as a tuple tree for the compiled loop (``None``: not compiled)."""
    if fault is None:
        return ("none",)
    kind = type(fault)
    if kind is CompositeFault:
        parts = [_fault_spec(f) for f in fault.faults]
        return None if any(p is None for p in parts) else ("composite", parts)
    if kind is Stuck:
        return ("stuck", _param(fault.T0), _param(fault.value))
    if kind is Saturation:
        return (
            "saturation",
            _param(fault.limit),
            -np.inf if fault.T0 is None else _param(fault.T0),
        )
    prof = _profile_spec(getattr(fault, "profile", None))
    if prof is None:
        return None
    if kind is AdditiveFault and type(fault.chi) is PaperChi:
        chi = fault.chi
        return ("additive", prof, _param(chi.gain), _param(chi.weight), _param(chi.offset))
    if kind is LossOfEffectiveness:
        return ("loss", prof, _param(fault.rho))
    if kind is Bias:
        return ("bias", prof, _param(fault.b))
    return None


def compiled_spec(plant: Any, reference: Any) -> tuple[Any, Any, Any] | None:
    """Plant, fault and reference of the compiled loop, or ``None`` for the NumPy loop.

    The compiled loop covers :class:`fxtc.ExampleA` and
    :class:`fxtc.Electromechanical` with any fault of :mod:`fxtc.faults` (the
    paper's ``chi``) and a :class:`fxtc.Sine` reference, computed with the operations of
    their Python code (same bits). A wrapper of an ``Electromechanical`` plant whose
    ``assumed_coordinates()`` returns ``(dm, l_dm)`` (floats: measure ``x3 / dm``, actuate
    ``l_dm u``) and whose ``plant`` is that plant is compiled too.
    """
    if type(reference) is not Sine:
        return None
    assumed: tuple[Any, ...] = ()
    coords = getattr(plant, "assumed_coordinates", None)
    if callable(coords):
        found = coords()
        if found is None or type(plant.plant) is not Electromechanical:
            return None
        plant, assumed = plant.plant, (float(found[0]), float(found[1]))
    if type(plant) is ExampleA:
        pspec: tuple[Any, ...] = ("example_a",)
    elif type(plant) is Electromechanical:
        pspec = (
            "electromechanical",
            plant._bm,
            plant._nm,
            plant._inv_dm,
            plant._inv_l,
            plant._kb_emf,
            plant._r,
            plant._l_dm,
            plant.disturbances,
            *assumed,
        )
    else:
        return None
    fspec = _fault_spec(plant.fault)
    if fspec is None:
        return None
    ref = (reference.amplitude, reference.omega, reference.phase, reference.offset)
    return pspec, fspec, ref


def engine_spec(
    plant: Any, reference: Any, describe: Callable[[Any, Any], Any] | None = None
) -> tuple[tuple[Any, Any, Any] | None, Callable[[int, int, int], Any] | None]:
    """Return the compiled description of :func:`compiled_spec` and a measurement-noise hook.

    A plant with ``measurement_noise(samples, runs, n_x)`` (the ``(runs, samples, n_x)``
    offsets added to the state before it is measured, drawn as its ``measure_many`` draws
    them sample by sample) whose ``plant`` compiles runs compiled with those offsets; any
    other plant is described by :func:`compiled_spec` alone.

    Parameters
    ----------
    plant : object
        The plant of :func:`fxtc.simulate_many`.
    reference : callable
        Its reference.
    describe : callable, optional
        The describing function (default :func:`compiled_spec`).

    Returns
    -------
    tuple
        ``(description or None, hook or None)``.
    """
    describe = describe or compiled_spec
    hook = getattr(plant, "measurement_noise", None)
    if callable(hook):
        inner = describe(getattr(plant, "plant", None), reference)
        return (inner, hook) if inner is not None else (None, None)
    return describe(plant, reference), None
