"""Actuator-fault models.

A *time profile* is a callable ``kappa(t)`` in ``[0, 1]`` with an onset time ``T0``
(attribute ``T0``): :class:`Incipient` (the paper's (2)/(76)) and :class:`Abrupt` (its limit
``nu -> inf``, implemented as an exact unit step).

A *fault* is any object with ``apply(t, x, u) -> u_applied``: it maps the commanded input
``u`` (held by the zero-order hold) to the input the plant actually receives, given the time
``t`` and the plant state ``x`` (both at the RK4 stage being evaluated). Faults also expose
``onset`` (the time the fault starts, or ``None``). Available models:

=========================  =================================================================
class                      applied input
=========================  =================================================================
:class:`AdditiveFault`     ``u + kappa(t) chi(x, u)`` (the paper's fault, ``docs/law.md`` §1)
:class:`LossOfEffectiveness` ``(1 - rho kappa(t)) u``
:class:`Bias`              ``u + kappa(t) b``
:class:`Stuck`             ``u`` before ``T0``, a constant ``value`` from ``T0`` on
:class:`Saturation`        ``clip(u, -limit, limit)`` (from ``T0`` on, if given)
:class:`CompositeFault`    the faults applied one after the other
=========================  =================================================================

Every parameter is one number for all runs or an ``(M,)`` array for
:func:`fxtc.simulate_many`; ``select(i)`` gives the model of run ``i``. A user plant's own
per-run parameters are the attributes it names in ``per_run`` (``docs/own_plant.md``);
:func:`select` gives its plant of run ``i`` too. The modules:
:mod:`~fxtc.faults.profiles` (time profiles), :mod:`~fxtc.faults.models` (the input maps),
:mod:`~fxtc.faults.saturation`, :mod:`~fxtc.faults.plant` (composition and the faulty plant).

For a plant in the strict-feedback form (1) with unit input gain, substituting the applied
input for ``u`` gives exactly ``x_n_dot = u + f_n(x) + kappa chi(x, u)``. For the
electromechanical plant the fault acts on the voltage, ``V_a = V + kappa chi(x, V)``
(``docs/law.md`` §11 item 19). :func:`with_fault` wraps any plant; :class:`fxtc.plants.ExampleA` and
:class:`fxtc.plants.Electromechanical` also accept ``fault=`` directly.
"""

from fxtc.faults._params import Param, apply_many, profile_many, select
from fxtc.faults.models import AdditiveFault, Bias, Fault, LossOfEffectiveness, PaperChi, Stuck
from fxtc.faults.plant import CompositeFault, FaultyPlant, check_runs, take_runs, with_fault
from fxtc.faults.profiles import Abrupt, Incipient, Profile
from fxtc.faults.saturation import Saturation

__all__ = [
    "Abrupt",
    "AdditiveFault",
    "Bias",
    "CompositeFault",
    "Fault",
    "FaultyPlant",
    "Incipient",
    "LossOfEffectiveness",
    "PaperChi",
    "Param",
    "Profile",
    "Saturation",
    "Stuck",
    "apply_many",
    "check_runs",
    "profile_many",
    "select",
    "take_runs",
    "with_fault",
]
