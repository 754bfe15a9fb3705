"""One closed-loop case: the plant, its fault, the controller, the reference and the horizon.

A :class:`Case` is plain, picklable data, and :meth:`Case.build` is the one way to turn it
into the objects :func:`fxtc.simulate` runs. The study (``fxtc reproduce``,
:mod:`fxtc.study`), scenario files (``fxtc simulate``, :mod:`fxtc.scenario`) and the
command line all describe their runs as cases, and :func:`metrics_row` turns a case and
its result into one ``metrics.json`` entry.

The controller of a case is named by its ``mode``: ``"paper"`` or ``"compensated"`` for
the fixed-time law (the preset gains of the example, updated with ``controller``), or a
baseline of :mod:`fxtc.baselines` with the Example A gains: ``"dsc"``, ``"blf"`` (with
feedforward) and ``"dsc-noff"``, ``"blf-noff"`` (without).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from fxtc import _checks, baselines, faults, plants, presets
from fxtc._fxtc import Controller
from fxtc.config import MODES, validate_config
from fxtc.errors import ConfigError
from fxtc.protocol import StepController
from fxtc.reference import ReferenceController
from fxtc.references import Reference, Sine, from_spec

__all__ = [
    "BASELINE_MODES",
    "CASE_KEYS",
    "CONTROLLERS",
    "EXAMPLES",
    "FAULT_TYPES",
    "METRIC_KEYS",
    "RESULT_KEYS",
    "USER",
    "Case",
    "controller_class",
    "json_safe",
    "metrics_row",
]

#: Controller implementations of the law selectable by name.
CONTROLLERS = ("compiled", "reference")

#: The example plants: case name -> preset name.
EXAMPLES = {"A": "example_a", "electromechanical": "electromechanical"}
#: The ``example`` of a case whose plant is a user class (``plant_params["class"]``).
USER = "user"

#: Fault types of a case.
FAULT_TYPES = ("none", "incipient", "abrupt", "loss_of_effectiveness", "bias", "stuck")

#: Modes that name a baseline: mode -> (kind, feedforward).
BASELINE_MODES = {
    "dsc": ("dsc", True),
    "dsc-noff": ("dsc", False),
    "blf": ("blf", True),
    "blf-noff": ("blf", False),
}

#: Keys of a ``metrics.json`` case that describe the case.
CASE_KEYS = ("name", "example", "fault", "mode", "dt", "T0")
#: Keys of a ``metrics.json`` case taken from :meth:`fxtc.SimulationResult.metrics`.
RESULT_KEYS = (
    *("t_c", "max_abs_z1", "max_abs_z1_1s_to_fault", "max_abs_z1_after_fault"),
    *("u_min", "u_max", "state_margin", "barrier_margin", "violation", "finite"),
)
#: Key order of one ``metrics.json`` case.
METRIC_KEYS = CASE_KEYS + RESULT_KEYS

#: Default reference of each example: ``Sine(amplitude, omega)``.
_REFERENCES = {"A": (0.5, 1.0), "electromechanical": (1.0, 1.0)}


def controller_class(controller: str) -> Any:
    """Return the implementation of the law selected by name.

    Parameters
    ----------
    controller : {"compiled", "reference"}
        ``"compiled"`` for :class:`fxtc.Controller`, ``"reference"`` for
        :class:`fxtc.reference.ReferenceController`.

    Returns
    -------
    type
        A class with ``from_config(cfg)``.

    Raises
    ------
    fxtc.errors.ConfigError
        For any other name.
    """
    classes = {"compiled": Controller, "reference": ReferenceController}
    return classes[_checks.choice(controller, "controller", CONTROLLERS)]


@dataclass(frozen=True)
class Case:
    """One closed-loop case.

    Parameters
    ----------
    name : str
        File-name safe identifier.
    example : str
        ``"A"``, ``"electromechanical"`` or ``"user"`` (a class named by
        ``plant_params["class"]``, imported only with ``allow_code``).
    fault : str
        One of :data:`FAULT_TYPES`.
    mode : str
        ``"paper"`` or ``"compensated"`` (the law), or a key of :data:`BASELINE_MODES`.
    dt : float
        Sampling period [s].
    T0 : float or None
        Fault onset [s] (``None``: no fault).
    t_end : float
        Final time [s].
    x0 : tuple of float
        Initial physical state.
    nu : float or None
        Evolution rate of an incipient profile.
    substeps : int
        RK4 steps per sample.
    fault_params : dict
        Other parameters of the fault: ``gain``, ``weight``, ``offset`` (additive faults),
        ``profile`` (``"abrupt"`` or ``"incipient"``), ``rho``, ``b``, ``value``.
    plant_params : dict
        Keyword arguments of the electromechanical plant (physical parameters,
        ``disturbances``), or of a user plant with its ``class``.
    reference : dict
        ``amplitude``, ``omega``, ``phase``, ``offset`` of the sine reference (default:
        the example's).
    controller : dict
        Keys of the controller configuration that override the preset of the law.
    title : str or None
        Name of the controller in tables (default: the mode).
    allow_code : bool
        Whether a ``reference`` of ``type = "python"`` may import and call the code it
        names (default ``False``; see :func:`fxtc.references.from_spec`). The consent is
        part of the case, so it travels with it to the processes and workers that build it.
    """

    name: str
    example: str
    fault: str
    mode: str
    dt: float
    T0: float | None
    t_end: float
    x0: tuple[float, ...]
    nu: float | None = None
    substeps: int = 1
    fault_params: dict[str, Any] = field(default_factory=dict)
    plant_params: dict[str, Any] = field(default_factory=dict)
    reference: dict[str, Any] = field(default_factory=dict)
    controller: dict[str, Any] = field(default_factory=dict)
    title: str | None = None
    allow_code: bool = False

    @property
    def samples(self) -> int:
        """int: Number of controller calls."""
        return round(self.t_end / self.dt) + 1

    @property
    def is_baseline(self) -> bool:
        """bool: Whether the controller is a baseline of :mod:`fxtc.baselines`."""
        return self.mode in BASELINE_MODES

    @property
    def label(self) -> str:
        """str: Human-readable description for tables."""
        ex = {"A": "A", USER: str(self.plant_params.get("class", USER))}.get(self.example, "EM")
        fault = f"incipient nu={self.nu:g}" if self.fault == "incipient" and self.nu else self.fault
        onset = "" if self.T0 is None else f", T0={self.T0:g}"
        x0 = ""
        if self.example != "A":
            x0 = ", x0=[" + ",".join(f"{v:g}" for v in self.x0) + "]"
        return f"{ex}, {fault}{onset}{x0}"

    # ------------------------------------------------------------------ parts
    def make_fault(self) -> Any:
        """Build the actuator fault (``None`` for ``"none"``).

        Returns
        -------
        object or None
            A fault of :mod:`fxtc.faults`.

        Raises
        ------
        fxtc.errors.ConfigError
            An unknown fault type or profile, a missing ``T0``, or an invalid parameter.
        """
        kind = _checks.choice(self.fault, "fault", FAULT_TYPES)
        if kind == "none":
            return None
        if self.T0 is None:
            raise ConfigError(f"case {self.name!r}: a {kind} fault needs T0", field="T0")
        p = self.fault_params
        default_profile = kind if kind in ("incipient", "abrupt") else "abrupt"
        shape = _checks.choice(
            p.get("profile", default_profile), "profile", ("abrupt", "incipient")
        )
        profile: Any = faults.Abrupt(self.T0)
        if shape == "incipient":
            profile = faults.Incipient(self.T0, 8.0 if self.nu is None else self.nu)
        if kind in ("incipient", "abrupt"):
            chi = faults.PaperChi(p.get("gain", 5.0), p.get("weight", 0.3), p.get("offset", 5.0))
            return faults.AdditiveFault(profile, chi)
        if kind == "loss_of_effectiveness":
            return faults.LossOfEffectiveness(profile, _required(p, "rho"))
        if kind == "bias":
            return faults.Bias(profile, _required(p, "b"))
        return faults.Stuck(self.T0, _required(p, "value"))

    def make_plant(self) -> Any:
        """Build the plant of the example, with the case's fault.

        Returns
        -------
        fxtc.plants.ExampleA or fxtc.plants.Electromechanical
            The plant.

        Raises
        ------
        fxtc.errors.ConfigError
            An unknown example, or an invalid fault or plant parameter.
        """
        if self.example == USER:
            plant = self.make_user_plant()
            fault = self.make_fault()
            return plant if fault is None else faults.with_fault(plant, fault)
        example = _checks.choice(self.example, "example", tuple(EXAMPLES))
        fault = self.make_fault()
        if example == "A":
            if self.plant_params:
                first = next(iter(self.plant_params))
                raise ConfigError(f"{first}: only for the electromechanical plant", field=first)
            return plants.ExampleA(fault)
        return plants.Electromechanical(fault, **self.plant_params)

    def make_user_plant(self) -> Any:
        """Import and build the user plant ``plant_params["class"]`` (without the fault).

        Returns
        -------
        object
            ``Class(**parameters)``, the other entries of :attr:`plant_params` its keywords.

        Raises
        ------
        fxtc.errors.ConfigError
            Without :attr:`allow_code` (before anything is imported), a ``class`` that is
            not ``"package.module:Class"`` or cannot be imported, or parameters the class
            refuses.
        """
        params = dict(self.plant_params)
        path = params.pop("class", None)
        if not self.allow_code:
            raise ConfigError(
                "plant.class: names code to import; pass --allow-code (allow_code=True) to run it",
                field="plant.class",
            )
        if not isinstance(path, str) or path.count(":") != 1:
            raise ConfigError(
                f"plant.class = {path!r}: expected 'package.module:Class'"[:190],
                field="plant.class",
            )
        module, _, name = path.partition(":")
        try:
            cls = getattr(importlib.import_module(module), name)
        except (ImportError, AttributeError) as err:
            raise ConfigError(
                f"plant.class = {path!r}: cannot import it ({type(err).__name__})"[:190],
                field="plant.class",
            ) from err
        try:
            return cls(**params)
        except (TypeError, ValueError) as err:
            raise ConfigError(f"plant: {name}(...) refused its parameters: {err}"[:190]) from err

    def make_reference(self) -> Reference:
        """Build the reference of the case.

        A sine (the example's, updated with :attr:`reference`), or the signal
        :attr:`reference` describes when it names another ``type``.

        Returns
        -------
        callable
            ``t -> (xd, xd_dot, xd_ddot)``: a :class:`fxtc.Sine`, or any type of
            :func:`fxtc.references.from_spec`.

        Raises
        ------
        fxtc.errors.ConfigError
            A ``python`` reference without :attr:`allow_code`, or an invalid reference.
        """
        if self.reference.get("type", "sine") != "sine":
            return from_spec(self.reference, allow_code=self.allow_code)
        amplitude, omega = _REFERENCES.get(self.example, (0.5, 1.0))
        r = self.reference
        return Sine(
            r.get("amplitude", amplitude),
            r.get("omega", omega),
            r.get("phase", 0.0),
            r.get("offset", 0.0),
        )

    def controller_config(self) -> dict[str, Any]:
        """Return the validated configuration of the law (not for a baseline).

        Returns
        -------
        dict
            The example's preset in the case's mode, updated with :attr:`controller`, as
            normalised by :func:`fxtc.config.validate_config`.

        Raises
        ------
        fxtc.errors.ConfigError
            An invalid mode or configuration (the core's message).
        """
        if self.example == USER:  # a user plant: the [controller] table is the whole configuration
            return validate_config({**self.controller, "mode": self.mode})
        preset = presets.PRESETS[EXAMPLES[_checks.choice(self.example, "example", tuple(EXAMPLES))]]
        base = preset(self.mode if self.mode in MODES else "paper")
        return validate_config({**base, **self.controller, "mode": self.mode})

    def make_controller(self, implementation: str = "compiled") -> StepController:
        """Build a fresh controller of the case.

        Parameters
        ----------
        implementation : {"compiled", "reference"}, optional
            Implementation of the law (ignored for a baseline).

        Returns
        -------
        StepController
            The law (:class:`fxtc.Controller` or the reference) or the baseline.

        Raises
        ------
        fxtc.errors.ConfigError
            An invalid mode, implementation or configuration.
        """
        if self.is_baseline:
            kind, feedforward = BASELINE_MODES[self.mode]
            return baselines.example_a_baseline(kind, feedforward)
        cls = controller_class(implementation)
        ctrl: StepController = cls.from_config(self.controller_config())
        return ctrl

    def build(self, implementation: str = "compiled") -> tuple[Any, StepController, Reference]:
        """Build the plant, a fresh controller and the reference.

        Parameters
        ----------
        implementation : {"compiled", "reference"}, optional
            Implementation of the law.

        Returns
        -------
        plant : object
            The plant with its fault.
        controller : StepController
            The controller.
        reference : callable
            The reference.
        """
        return self.make_plant(), self.make_controller(implementation), self.make_reference()


def _required(params: Mapping[str, Any], key: str) -> Any:
    if key not in params:
        raise ConfigError(f"fault.{key}: missing", field=f"fault.{key}")
    return params[key]


def json_safe(value: Any) -> Any:
    """Return ``value`` with every non-finite float (nested too) replaced by ``None``.

    Parameters
    ----------
    value : object
        Numbers, dicts, lists and tuples (tuples become lists).

    Returns
    -------
    object
        A JSON-serialisable copy.
    """
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_safe(x) for k, x in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(x) for x in value]
    return value


def metrics_row(case: Case, metrics: Mapping[str, Any]) -> dict[str, Any]:
    """Combine a case and its metrics into one ``metrics.json`` entry.

    Parameters
    ----------
    case : Case
        The case.
    metrics : Mapping
        Output of :meth:`fxtc.SimulationResult.metrics`.

    Returns
    -------
    dict
        The entry, keys in the order of :data:`METRIC_KEYS` (a baseline's entry starts
        with ``"controller"``, its title); non-finite numbers become ``None``.
    """
    row = {
        "name": case.name,
        "example": case.example,
        "fault": case.fault,
        "mode": case.mode,
        "dt": case.dt,
        "T0": case.T0,
        **{k: metrics[k] for k in RESULT_KEYS},
    }
    out = {k: json_safe(row[k]) for k in METRIC_KEYS}
    if case.is_baseline:
        out = {"controller": case.title or case.mode, **out}
    return out
