"""Scenario files for ``fxtc simulate``: one :class:`fxtc.case.Case` in TOML or JSON.

A scenario has a ``name`` and the tables ``[plant]``, ``[fault]``, ``[controller]``,
``[reference]`` and ``[simulation]`` (layout and defaults in
``examples/scenario_example_a.toml``). This module checks the structure of the document:
known sections and keys, the types of the scenario's own numbers. The controller
configuration is checked by the core (:func:`fxtc.config.validate_config`), the fault and
plant parameters by their classes. Every error is a :class:`fxtc.errors.ConfigError`
whose message starts with the file name and names the entry (``section.key``).

``[plant]`` names a preset, or a user plant class behind an explicit opt-in
(``allow_code=True``, ``--allow-code``), since it imports code::

    [plant]
    class = "package.module:Class"   # built as Class(**the other keys but x0)
    gain = 1.2
    x0 = [0.2, -0.3]                 # default: the class's x0

A user plant's ``[controller]`` table is its whole configuration (``order``, ``rbf``...).
Without the opt-in such a file is refused with one line naming ``plant.class``, before
anything is imported.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from fxtc import _checks
from fxtc._atomic import output_name
from fxtc.case import FAULT_TYPES, Case
from fxtc.config import CONFIG_KEYS, read_document
from fxtc.errors import ConfigError, FxtcError
from fxtc.references import REFERENCE_TYPES, from_spec

__all__ = ["load_scenario", "scenario_from_dict"]

_SECTIONS = ("name", "plant", "fault", "controller", "reference", "simulation")
_PLANTS = {"example_a": "A", "electromechanical": "electromechanical"}
_EM_PARAMETERS = ("J", "m", "M0", "L0", "R0", "B0", "L", "R", "Kt", "KB", "G")
_FAULT_KEYS = {
    "none": ("type",),
    "incipient": ("type", "T0", "nu", "gain", "weight", "offset"),
    "abrupt": ("type", "T0", "gain", "weight", "offset"),
    "loss_of_effectiveness": ("type", "T0", "profile", "nu", "rho"),
    "bias": ("type", "T0", "profile", "nu", "b"),
    "stuck": ("type", "T0", "value"),
}
_REFERENCE_KEYS = ("type", "amplitude", "omega", "phase", "offset")
_SIMULATION_KEYS = ("dt", "t_end", "substeps")


class _Reader:
    """Checks entries of one document; every error names the file and the entry."""

    def __init__(self, source: str) -> None:
        self.source = source

    def error(self, err: Exception, prefix: str = "") -> ConfigError:
        """Turn any error of an entry into a ConfigError naming the file."""
        field = getattr(err, "field", None)
        index = getattr(err, "index", None)
        value = getattr(err, "value", None)
        out = ConfigError(f"{self.source}: {prefix}{err}", field, index, value)
        out.__cause__ = err
        return out

    def table(self, doc: Mapping[str, Any], key: str, allowed: Sequence[str]) -> dict[str, Any]:
        val = doc.get(key, {})
        if not isinstance(val, Mapping):
            raise ConfigError(f"{self.source}: [{key}] must be a table", field=key)
        self.known(val, allowed, key)
        return dict(val)

    def known(self, table: Mapping[str, Any], allowed: Sequence[str], section: str) -> None:
        for key in table:
            if key not in allowed:
                raise ConfigError(
                    f"{self.source}: {section}.{key}: unknown key"
                    f" (expected one of {', '.join(allowed)})",
                    field=f"{section}.{key}",
                )

    def choice(self, table: Mapping[str, Any], key: str, section: str, choices: Any) -> str:
        value = table.get(key, next(iter(choices)))
        try:
            return _checks.choice(value, f"{section}.{key}", tuple(choices))
        except (TypeError, ConfigError) as err:
            raise self.error(err) from err

    def number(
        self, table: Mapping[str, Any], key: str, section: str, *, positive: bool = False
    ) -> float:
        check = _checks.positive if positive else _checks.finite
        try:
            return check(table[key], f"{section}.{key}")
        except (TypeError, ConfigError) as err:
            raise self.error(err) from err

    def numbers(
        self, table: Mapping[str, Any], keys: Sequence[str], section: str
    ) -> dict[str, float]:
        return {k: self.number(table, k, section) for k in keys if k in table}


def _reference(rd: _Reader, doc: Mapping[str, Any], allow_code: bool) -> dict[str, Any]:
    """Read ``[reference]``: a sine's numbers, or another type's whole table (checked now).

    A sine keeps its numbers only (the example's defaults fill the rest); any other type of
    :func:`fxtc.references.from_spec` is kept as its table.
    """
    ref_t = doc.get("reference", {})
    if not isinstance(ref_t, Mapping):
        raise ConfigError(f"{rd.source}: [reference] must be a table", field="reference")
    kinds = ("sine", *(k for k in REFERENCE_TYPES if k != "sine"))  # "sine" is the default
    kind = rd.choice(ref_t, "type", "reference", kinds)
    if kind == "sine":
        rd.known(ref_t, _REFERENCE_KEYS, "reference")
        return rd.numbers(ref_t, _REFERENCE_KEYS[1:], "reference")
    try:
        from_spec(ref_t, allow_code=allow_code)
    except (TypeError, ConfigError) as err:
        raise rd.error(err) from err
    return dict(ref_t)


def scenario_from_dict(
    doc: Mapping[str, Any], source: str = "<scenario>", *, allow_code: bool = False
) -> Case:
    """Build the :class:`~fxtc.case.Case` of a parsed scenario document.

    Parameters
    ----------
    doc : Mapping
        The document (layout of ``examples/scenario_example_a.toml``): ``name`` and the
        tables ``[plant]``, ``[fault]``, ``[controller]``, ``[reference]``,
        ``[simulation]``.
    source : str, optional
        Name used in error messages (the file name).
    allow_code : bool, optional
        Let a ``[reference]`` of ``type = "python"`` import and call the code it names
        (default ``False``: such a table is refused before anything is imported; the
        consent is kept in the case, :attr:`fxtc.case.Case.allow_code`).

    Returns
    -------
    fxtc.case.Case
        The case; ``case.build()`` gives the plant, the controller and the reference.

    Raises
    ------
    fxtc.errors.ConfigError
        For any unknown, missing or invalid entry; the message names the file and the
        ``section.key``.
    """
    rd = _Reader(source)
    if not isinstance(doc, Mapping):
        raise ConfigError(f"{source}: the top level must be a table/object")
    rd.known(doc, _SECTIONS, "scenario")
    plant_t = doc.get("plant", {})
    if not isinstance(plant_t, Mapping):
        raise ConfigError(f"{source}: [plant] must be a table", field="plant")
    user = "class" in plant_t
    if user and not allow_code:  # refused before anything is imported
        raise ConfigError(
            f"{source}: plant.class: names code to import; pass --allow-code "
            "(allow_code=True) to run it",
            field="plant.class",
        )
    example = "user" if user else _PLANTS[rd.choice(plant_t, "preset", "plant", _PLANTS)]
    is_em = example == "electromechanical"
    plant_keys = ("preset", "x0", *(("disturbances", *_EM_PARAMETERS) if is_em else ()))
    if user:
        plant_keys = tuple(k for k in plant_t if k != "preset")
    plant_t = rd.table(doc, "plant", plant_keys)
    plant_params: dict[str, Any] = rd.numbers(plant_t, _EM_PARAMETERS, "plant")
    if user:  # the class and its keyword arguments, checked by the class itself
        plant_params = {k: v for k, v in plant_t.items() if k != "x0"}
    elif "disturbances" in plant_t:
        try:
            plant_params["disturbances"] = _checks.boolean(
                plant_t["disturbances"], "plant.disturbances"
            )
        except TypeError as err:
            raise rd.error(err) from err

    fault_t = doc.get("fault", {})
    if not isinstance(fault_t, Mapping):
        raise ConfigError(f"{source}: [fault] must be a table", field="fault")
    ftype = rd.choice(fault_t, "type", "fault", FAULT_TYPES)
    fault_t = rd.table(doc, "fault", _FAULT_KEYS[ftype])
    fault_params: dict[str, Any] = rd.numbers(
        fault_t, ("gain", "weight", "offset", "rho", "b", "value"), "fault"
    )
    if "profile" in fault_t:
        fault_params["profile"] = rd.choice(fault_t, "profile", "fault", ("abrupt", "incipient"))
    T0 = None
    if ftype != "none":
        if "T0" not in fault_t:
            raise ConfigError(f"{source}: fault.T0: missing", field="fault.T0")
        T0 = rd.number(fault_t, "T0", "fault")
    nu = rd.number(fault_t, "nu", "fault") if "nu" in fault_t else None
    needed = {"loss_of_effectiveness": "rho", "bias": "b", "stuck": "value"}.get(ftype)
    for key in () if needed is None else (needed,):
        if key not in fault_t:
            raise ConfigError(f"{source}: fault.{key}: missing", field=f"fault.{key}")

    ctrl_t = rd.table(doc, "controller", [k for k in CONFIG_KEYS if user or k != "order"])
    reference = _reference(rd, doc, allow_code)
    sim_t = rd.table(doc, "simulation", _SIMULATION_KEYS)
    dt = (
        rd.number(sim_t, "dt", "simulation", positive=True)
        if "dt" in sim_t
        else (1e-4 if is_em else 1e-3)
    )
    t_end = rd.number(sim_t, "t_end", "simulation", positive=True) if "t_end" in sim_t else 20.0
    try:
        substeps = _checks.integer(sim_t.get("substeps", 1), "simulation.substeps", minimum=1)
        name = _checks.text(doc.get("name", "scenario"), "name")
    except (TypeError, ConfigError) as err:
        raise rd.error(err) from err
    try:
        output_name(name, "name")
    except ConfigError as err:
        raise rd.error(err) from err

    mode = ctrl_t.get("mode", "paper")
    case = Case(
        name=name,
        example=example,
        fault=ftype,
        mode=mode,
        dt=dt,
        T0=T0,
        t_end=t_end,
        x0=(),
        nu=nu,
        substeps=substeps,
        fault_params=fault_params,
        plant_params=plant_params,
        reference=reference,
        controller={k: v for k, v in ctrl_t.items() if k != "mode"},
        allow_code=allow_code,
    )
    try:
        case.make_fault()
    except (TypeError, FxtcError) as err:
        raise rd.error(err, "fault.") from err
    try:
        plant = case.make_plant()
    except (TypeError, FxtcError) as err:
        raise rd.error(err, "" if user else "plant.") from err
    try:
        case.controller_config()
    except (TypeError, ConfigError) as err:
        raise rd.error(err, "controller.") from err
    if "x0" not in plant_t and getattr(plant, "x0", None) is None:
        raise ConfigError(f"{source}: plant.x0: missing (the plant has no x0)", field="plant.x0")
    x0_raw = plant_t.get("x0", list(getattr(plant, "x0", ())))
    try:
        width = getattr(plant, "order", None) or len(case.controller_config()["kb"])
        x0 = tuple(_checks.vector(x0_raw, "plant.x0", width))
    except (TypeError, ConfigError) as err:
        raise rd.error(err) from err
    return replace(case, x0=x0)


def load_scenario(path: str | Path, *, allow_code: bool = False) -> Case:
    """Read a scenario file (TOML or JSON) for ``fxtc simulate``.

    Parameters
    ----------
    path : str or pathlib.Path
        The scenario file; see ``examples/scenario_example_a.toml`` for the layout.
    allow_code : bool, optional
        Let the file name code to import (``fxtc simulate --allow-code``; see
        :func:`scenario_from_dict`).

    Returns
    -------
    fxtc.case.Case
        The case.

    Raises
    ------
    fxtc.errors.ConfigError
        If the file cannot be read or an entry is invalid (the message names the file and
        the entry).
    """
    return scenario_from_dict(read_document(path), source=str(path), allow_code=allow_code)
