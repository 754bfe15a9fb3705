"""Controller configuration: validation and TOML/JSON files.

One schema is used everywhere (a Python ``dict``, a JSON object, a TOML document, and the
``config`` object of every conformance vector file):

==========  ==========================================================================
key         meaning
==========  ==========================================================================
``order``   system order ``n >= 1`` (an integer)
``mode``    ``"paper"`` (default) or ``"compensated"``
``alpha``   fractional fixed-time exponent, in ``(0, 1)``
``beta``    high-order fixed-time exponent, ``> 1``
``b``       normalising constant of the minimal learning parameter, ``> 0``
``kb``      ``n`` barrier bounds ``kb_i > 0`` of the error surfaces ``|z_i| < kb_i``
``c1``      ``n`` gains ``c_i1 > 0`` of the ``alpha``-power terms
``c2``      ``n`` gains ``c_i2 > 0`` of the ``beta``-power terms
``c3``      ``n`` robust gains ``c_i3 > 0``
``a``       ``n`` Young constants ``a_i > 0`` of the NN term
``gamma``   ``n`` adaptation gains ``gamma_i > 0``
``r``       ``n`` leakage rates ``r_i >= 0``
``tau``     ``n - 1`` filter time constants ``tau_i > 0`` of ``s_2 .. s_n`` [s]
``theta0``  ``n`` initial estimates ``Theta_hat_i(0) >= 0``
``rbf``     ``n`` objects ``{"centers": l_i rows of d_i numbers, "width": eta_i > 0}``
            with ``d_1 = 3`` and ``d_i = i + 2``
==========  ==========================================================================

Every number must be finite. :func:`validate_config` returns a normalised copy (floats,
lists) or raises :class:`fxtc.errors.ConfigError` naming the field, the index and the value,
with messages such as ``"kb[1] = -1.0: must be > 0"`` or ``"rbf[0].width = 0.0: must be > 0"``.
``alpha < 0.6`` is accepted with a :class:`fxtc.errors.FxtcWarning` (the paper's Remark 4
asks for ``alpha`` in ``(0.6, 1)``). Members of a network are reported with the field name
``"rbf[i].width"`` / ``"rbf[i].centers"`` and ``index = i``.

TOML layout of a controller configuration (the ``rbf`` list is an array of tables)::

    order = 2
    mode = "paper"
    alpha = 0.6
    beta = 2.0
    b = 1.0
    kb = [0.6, 1.0]
    ...
    [[rbf]]
    width = 2.0
    centers = [[-5.0, -5.0, -5.0], [0.0, 0.0, 0.0], [5.0, 5.0, 5.0]]
"""

from __future__ import annotations

import json
import math
import numbers
import tomllib
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fxtc.errors import ConfigError, FxtcWarning

__all__ = [
    "CONFIG_KEYS",
    "MODES",
    "Scenario",
    "dump_config",
    "load_config",
    "load_scenario",
    "read_document",
    "scenario_from_dict",
    "validate_config",
]

#: The two control-law modes (spec sections 6 and 9).
MODES = ("paper", "compensated")

#: Keys of the configuration schema, in canonical order.
CONFIG_KEYS = (
    "order",
    "mode",
    "alpha",
    "beta",
    "b",
    "kb",
    "c1",
    "c2",
    "c3",
    "a",
    "gamma",
    "r",
    "tau",
    "theta0",
    "rbf",
)

_POSITIVE_VECTORS = ("kb", "c1", "c2", "c3", "a", "gamma")
_NONNEGATIVE_VECTORS = ("r", "theta0")


def _real(value: object, where: str, field: str, index: int | None) -> float:
    """Return ``value`` as a finite float or raise a ConfigError naming ``where``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(
            f"{where} = {value!r}: must be a real number", field=field, index=index, value=value
        )
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f"{where} = {v!r}: must be finite", field=field, index=index, value=v)
    return v


def _vector(cfg: Mapping[str, Any], field: str, length: int) -> list[float]:
    """Read a list of ``length`` finite floats from ``cfg[field]``."""
    raw = cfg[field]
    if isinstance(raw, str | bytes) or not isinstance(raw, Sequence):
        # numpy arrays are accepted through tolist(); anything else is refused.
        tolist = getattr(raw, "tolist", None)
        if tolist is None:
            raise ConfigError(
                f"{field} = {raw!r}: must be a list of {length} numbers", field=field, value=raw
            )
        raw = tolist()
        if not isinstance(raw, list):
            raise ConfigError(
                f"{field} = {raw!r}: must be a list of {length} numbers", field=field, value=raw
            )
    if len(raw) != length:
        raise ConfigError(
            f"{field}: expected {length} entries, got {len(raw)}", field=field, value=len(raw)
        )
    return [_real(v, f"{field}[{i}]", field, i) for i, v in enumerate(raw)]


def _rbf(cfg: Mapping[str, Any], n: int) -> list[dict[str, Any]]:
    """Validate the list of ``n`` RBF networks."""
    raw = cfg["rbf"]
    if isinstance(raw, str | bytes | Mapping) or not isinstance(raw, Sequence):
        raise ConfigError(f"rbf = {raw!r}: must be a list of {n} objects", field="rbf", value=raw)
    if len(raw) != n:
        raise ConfigError(f"rbf: expected {n} entries, got {len(raw)}", field="rbf", value=len(raw))
    out: list[dict[str, Any]] = []
    for i, net in enumerate(raw):
        if not isinstance(net, Mapping):
            raise ConfigError(
                f"rbf[{i}] = {net!r}: must be an object with 'centers' and 'width'",
                field="rbf",
                index=i,
                value=net,
            )
        unknown = sorted(set(net) - {"centers", "width"})
        if unknown:
            raise ConfigError(
                f"rbf[{i}]: unknown key {unknown[0]!r} (expected 'centers' and 'width')",
                field="rbf",
                index=i,
                value=unknown[0],
            )
        for key in ("centers", "width"):
            if key not in net:
                raise ConfigError(f"rbf[{i}].{key}: missing", field=f"rbf[{i}].{key}", index=i)
        d = 3 if i == 0 else i + 3  # d_1 = 3, d_i = i + 2 with 1-based i
        width = _real(net["width"], f"rbf[{i}].width", f"rbf[{i}].width", i)
        if not width > 0.0:
            raise ConfigError(
                f"rbf[{i}].width = {width!r}: must be > 0",
                field=f"rbf[{i}].width",
                index=i,
                value=width,
            )
        if not math.isfinite(2.0 / (width * width)):
            raise ConfigError(
                f"rbf[{i}].width = {width!r}: a constant derived from it is not finite (overflow)",
                field=f"rbf[{i}].width",
                index=i,
                value=width,
            )
        rows = net["centers"]
        tolist = getattr(rows, "tolist", None)
        if tolist is not None and not isinstance(rows, list):
            rows = tolist()
        if isinstance(rows, str | bytes) or not isinstance(rows, Sequence) or len(rows) == 0:
            raise ConfigError(
                f"rbf[{i}].centers = {rows!r}: must be a non-empty list of rows of {d} numbers",
                field=f"rbf[{i}].centers",
                index=i,
                value=rows,
            )
        centers: list[list[float]] = []
        for j, row in enumerate(rows):
            if isinstance(row, str | bytes) or not isinstance(row, Sequence):
                raise ConfigError(
                    f"rbf[{i}].centers row {j} = {row!r}: must be a list of {d} numbers",
                    field=f"rbf[{i}].centers",
                    index=i,
                    value=row,
                )
            if len(row) != d:
                raise ConfigError(
                    f"rbf[{i}].centers row {j}: expected {d} entries, got {len(row)}",
                    field=f"rbf[{i}].centers",
                    index=i,
                    value=len(row),
                )
            centers.append(
                [
                    _real(v, f"rbf[{i}].centers[{j * d + k}]", f"rbf[{i}].centers", i)
                    for k, v in enumerate(row)
                ]
            )
        out.append({"centers": centers, "width": width})
    return out


def validate_config(cfg: Mapping[str, Any], *, source: str | None = None) -> dict[str, Any]:
    """Validate a controller configuration and return a normalised copy.

    Parameters
    ----------
    cfg : Mapping
        Configuration in the schema described in this module's docstring. ``mode`` may be
        omitted (default ``"paper"``); every other key is required and unknown keys are
        refused.
    source : str, optional
        Name of the file the configuration came from; prefixed to error messages.

    Returns
    -------
    dict
        A new dict with the keys in canonical order, every number a Python ``float``
        (``order`` an ``int``) and every vector a ``list``.

    Raises
    ------
    fxtc.errors.ConfigError
        If any field is missing, unknown, of the wrong type or length, non-finite or out of
        range. The error's ``field``, ``index`` and ``value`` attributes locate the problem.
    """
    try:
        return _validate(cfg)
    except ConfigError as err:
        if source is None:
            raise
        raise ConfigError(f"{source}: {err}", err.field, err.index, err.value) from err


def _validate(cfg: Mapping[str, Any]) -> dict[str, Any]:
    if not isinstance(cfg, Mapping):
        raise ConfigError(f"configuration must be a mapping, got {type(cfg).__name__}")
    unknown = sorted(str(k) for k in cfg if k not in CONFIG_KEYS)
    if unknown:
        raise ConfigError(
            f"{unknown[0]}: unknown configuration key (expected one of {', '.join(CONFIG_KEYS)})",
            field=unknown[0],
        )
    for key in CONFIG_KEYS:
        if key != "mode" and key not in cfg:
            raise ConfigError(f"{key}: missing", field=key)

    order = cfg["order"]
    if isinstance(order, bool) or not isinstance(order, numbers.Integral):
        raise ConfigError(f"order = {order!r}: must be an integer", field="order", value=order)
    n = int(order)
    if n < 1:
        raise ConfigError(f"order = {n}: must be >= 1", field="order", value=n)

    mode = cfg.get("mode", "paper")
    if mode not in MODES:
        raise ConfigError(
            f'mode = {mode!r}: unknown mode, expected "paper" or "compensated"',
            field="mode",
            value=mode,
        )

    alpha = _real(cfg["alpha"], "alpha", "alpha", None)
    if not 0.0 < alpha < 1.0:
        raise ConfigError(f"alpha = {alpha!r}: must lie in (0, 1)", field="alpha", value=alpha)
    beta = _real(cfg["beta"], "beta", "beta", None)
    if not beta > 1.0:
        raise ConfigError(f"beta = {beta!r}: must be > 1", field="beta", value=beta)
    b = _real(cfg["b"], "b", "b", None)
    if not b > 0.0:
        raise ConfigError(f"b = {b!r}: must be > 0", field="b", value=b)

    out: dict[str, Any] = {"order": n, "mode": mode, "alpha": alpha, "beta": beta, "b": b}
    for key in _POSITIVE_VECTORS:
        vec = _vector(cfg, key, n)
        for i, v in enumerate(vec):
            if not v > 0.0:
                raise ConfigError(f"{key}[{i}] = {v!r}: must be > 0", field=key, index=i, value=v)
        out[key] = vec
    for key in _NONNEGATIVE_VECTORS:
        vec = _vector(cfg, key, n)
        for i, v in enumerate(vec):
            if not v >= 0.0:
                raise ConfigError(f"{key}[{i}] = {v!r}: must be >= 0", field=key, index=i, value=v)
        out[key] = vec
    tau = _vector(cfg, "tau", n - 1)
    for i, v in enumerate(tau):
        if not v > 0.0:
            raise ConfigError(f"tau[{i}] = {v!r}: must be > 0", field="tau", index=i, value=v)
    out["tau"] = tau
    out["rbf"] = _rbf(cfg, n)

    # Constants derived once by an implementation must be finite too.
    for i in range(n):
        kb = out["kb"][i]
        if not math.isfinite(kb * kb):
            raise ConfigError(
                f"kb[{i}] = {kb!r}: a constant derived from it is not finite (overflow)",
                field="kb",
                index=i,
                value=kb,
            )
        a2 = 2.0 * out["a"][i] * out["a"][i]
        for key, num in (("gamma", out["gamma"][i]), ("b", b)):
            if a2 == 0.0 or not math.isfinite(num / a2):
                raise ConfigError(
                    f"a[{i}] = {out['a'][i]!r}: {key}/(2 a^2) is not finite (overflow)",
                    field="a",
                    index=i,
                    value=out["a"][i],
                )
        if not math.isfinite(b * out["c3"][i]):
            raise ConfigError(
                f"c3[{i}] = {out['c3'][i]!r}: b*c3 is not finite (overflow)",
                field="c3",
                index=i,
                value=out["c3"][i],
            )

    # Reorder to the canonical key order (mode second).
    ordered = {key: out[key] for key in CONFIG_KEYS}
    if alpha < 0.6:
        warnings.warn(
            f"alpha = {alpha!r} < 0.6: the paper's Remark 4 asks for alpha in (0.6, 1)",
            FxtcWarning,
            stacklevel=3,
        )
    return ordered


def read_document(path: str | Path) -> dict[str, Any]:
    """Read a TOML (``.toml``) or JSON (``.json``) file into a dict.

    Parameters
    ----------
    path : str or pathlib.Path
        The file. The format is chosen by the suffix.

    Returns
    -------
    dict
        The parsed top-level table/object.

    Raises
    ------
    fxtc.errors.ConfigError
        If the file cannot be read, has an unknown suffix, does not parse, or its top level is
        not a table/object. The message names the file.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".toml", ".json"):
        raise ConfigError(f"{p}: unknown configuration format {suffix!r} (use .toml or .json)")
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"{p}: cannot read: {err.strerror or err}") from err
    try:
        doc = tomllib.loads(text) if suffix == ".toml" else json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as err:
        raise ConfigError(f"{p}: cannot parse: {err}") from err
    if not isinstance(doc, dict):
        raise ConfigError(f"{p}: the top level must be a table/object")
    return doc


def load_config(path: str | Path) -> dict[str, Any]:
    """Load and validate a controller configuration from a TOML or JSON file.

    Parameters
    ----------
    path : str or pathlib.Path
        A ``.toml`` or ``.json`` file holding one configuration (schema of this module).

    Returns
    -------
    dict
        The validated, normalised configuration (see :func:`validate_config`).

    Raises
    ------
    fxtc.errors.ConfigError
        If the file cannot be read or parsed, or the configuration is invalid; the message
        names the file and the field.
    """
    return validate_config(read_document(path), source=str(path))


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ConfigError(f"cannot write the non-finite number {value!r}")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, Sequence):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise ConfigError(f"cannot write a value of type {type(value).__name__} to TOML")


def dump_config(cfg: Mapping[str, Any], path: str | Path) -> Path:
    """Validate a configuration and write it as TOML (``.toml``) or JSON (``.json``).

    Parameters
    ----------
    cfg : Mapping
        Configuration in the schema of this module.
    path : str or pathlib.Path
        Destination; the suffix selects the format.

    Returns
    -------
    pathlib.Path
        The path written. ``load_config(path)`` returns a configuration equal to
        ``validate_config(cfg)``.

    Raises
    ------
    fxtc.errors.ConfigError
        If the configuration is invalid or the suffix is neither ``.toml`` nor ``.json``.
    """
    p = Path(path)
    clean = validate_config(cfg)
    suffix = p.suffix.lower()
    if suffix == ".json":
        p.write_text(json.dumps(clean, indent=2) + "\n", encoding="utf-8")
    elif suffix == ".toml":
        lines = [f"{key} = {_toml_value(clean[key])}" for key in CONFIG_KEYS if key != "rbf"]
        for net in clean["rbf"]:
            lines += ["", "[[rbf]]", f"width = {_toml_value(net['width'])}", "centers = ["]
            lines += [f"    {_toml_value(row)}," for row in net["centers"]]
            lines.append("]")
        p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    else:
        raise ConfigError(f"{p}: unknown configuration format {suffix!r} (use .toml or .json)")
    return p


# ---------------------------------------------------------------------------- scenarios

_SCENARIO_SECTIONS = ("name", "plant", "fault", "controller", "reference", "simulation")
_PLANT_PRESETS = ("example_a", "electromechanical")
_FAULT_TYPES = ("none", "incipient", "abrupt", "loss_of_effectiveness", "bias", "stuck")
_EM_PARAMETERS = ("J", "m", "M0", "L0", "R0", "B0", "L", "R", "Kt", "KB", "G")


@dataclass
class Scenario:
    """A closed-loop case read from a scenario file (see :func:`load_scenario`).

    Parameters
    ----------
    name : str
        Case name (file-name safe).
    example : str
        ``"A"`` or ``"electromechanical"``.
    plant : object
        The plant, with its fault built in.
    fault : str
        Fault type (``"none"``, ``"incipient"``, ``"abrupt"``, ...).
    T0 : float or None
        Fault onset [s].
    controller : dict
        Validated controller configuration.
    reference : callable
        ``t -> (xd, xd_dot, xd_ddot)``.
    x0 : tuple of float
        Initial physical state.
    dt : float
        Sampling period [s].
    t_end : float
        Final time [s].
    substeps : int
        RK4 steps per sample.
    """

    name: str
    example: str
    plant: Any
    fault: str
    T0: float | None
    controller: dict[str, Any]
    reference: Any
    x0: tuple[float, ...]
    dt: float
    t_end: float
    substeps: int = 1


def _table(doc: Mapping[str, Any], key: str, source: str) -> dict[str, Any]:
    val = doc.get(key, {})
    if not isinstance(val, Mapping):
        raise ConfigError(f"{source}: [{key}] must be a table", field=key)
    return dict(val)


def _no_unknown(
    table: Mapping[str, Any], allowed: Sequence[str], section: str, source: str
) -> None:
    for key in table:
        if key not in allowed:
            raise ConfigError(
                f"{source}: {section}.{key}: unknown key (expected one of {', '.join(allowed)})",
                field=f"{section}.{key}",
            )


def _number(table: Mapping[str, Any], key: str, section: str, source: str, default: Any) -> float:
    if key not in table:
        if default is None:
            raise ConfigError(f"{source}: {section}.{key}: missing", field=f"{section}.{key}")
        return float(default)
    return _real(table[key], f"{source}: {section}.{key}", f"{section}.{key}", None)


def scenario_from_dict(doc: Mapping[str, Any], source: str = "<scenario>") -> Scenario:
    """Build a :class:`Scenario` from a parsed scenario document.

    Parameters
    ----------
    doc : Mapping
        The document (layout of ``examples/scenario_example_a.toml``): ``name`` and the tables
        ``[plant]``, ``[fault]``, ``[controller]``, ``[reference]``, ``[simulation]``.
    source : str, optional
        Name used in error messages (the file name).

    Returns
    -------
    Scenario
        The case, ready for :func:`fxtc.simulate`.

    Raises
    ------
    fxtc.errors.ConfigError
        For any unknown, missing or invalid entry; the message names the file and the
        ``section.key``.
    """
    from fxtc import faults, plants, presets
    from fxtc.simulation import Sine

    _no_unknown(doc, _SCENARIO_SECTIONS, "scenario", source)
    plant_t = _table(doc, "plant", source)
    fault_t = _table(doc, "fault", source)
    ctrl_t = _table(doc, "controller", source)
    ref_t = _table(doc, "reference", source)
    sim_t = _table(doc, "simulation", source)

    preset = plant_t.get("preset", "example_a")
    if preset not in _PLANT_PRESETS:
        raise ConfigError(
            f"{source}: plant.preset = {preset!r}: expected one of {', '.join(_PLANT_PRESETS)}",
            field="plant.preset",
            value=preset,
        )
    is_em = preset == "electromechanical"
    _no_unknown(
        plant_t,
        ("preset", "x0", "disturbances", *(_EM_PARAMETERS if is_em else ())),
        "plant",
        source,
    )

    ftype = fault_t.get("type", "none")
    if ftype not in _FAULT_TYPES:
        raise ConfigError(
            f"{source}: fault.type = {ftype!r}: expected one of {', '.join(_FAULT_TYPES)}",
            field="fault.type",
            value=ftype,
        )
    allowed = {
        "none": ("type",),
        "incipient": ("type", "T0", "nu", "gain", "weight", "offset"),
        "abrupt": ("type", "T0", "gain", "weight", "offset"),
        "loss_of_effectiveness": ("type", "T0", "profile", "nu", "rho"),
        "bias": ("type", "T0", "profile", "nu", "b"),
        "stuck": ("type", "T0", "value"),
    }[ftype]
    _no_unknown(fault_t, allowed, "fault", source)
    fault: Any = None
    T0: float | None = None
    onset = 0.0
    try:
        if ftype != "none":
            onset = _number(fault_t, "T0", "fault", source, None)
            T0 = onset
        if ftype in ("incipient", "abrupt"):
            chi = faults.PaperChi(
                _number(fault_t, "gain", "fault", source, 5.0),
                _number(fault_t, "weight", "fault", source, 0.3),
                _number(fault_t, "offset", "fault", source, 5.0),
            )
            profile: Any = (
                faults.Incipient(onset, _number(fault_t, "nu", "fault", source, 8.0))
                if ftype == "incipient"
                else faults.Abrupt(onset)
            )
            fault = faults.AdditiveFault(profile, chi)
        elif ftype in ("loss_of_effectiveness", "bias"):
            kind = fault_t.get("profile", "abrupt")
            if kind == "incipient":
                profile = faults.Incipient(onset, _number(fault_t, "nu", "fault", source, 8.0))
            elif kind == "abrupt":
                profile = faults.Abrupt(onset)
            else:
                raise ConfigError(
                    f"{source}: fault.profile = {kind!r}: expected 'incipient' or 'abrupt'",
                    field="fault.profile",
                    value=kind,
                )
            if ftype == "bias":
                fault = faults.Bias(profile, _number(fault_t, "b", "fault", source, None))
            else:
                fault = faults.LossOfEffectiveness(
                    profile, _number(fault_t, "rho", "fault", source, None)
                )
        elif ftype == "stuck":
            fault = faults.Stuck(onset, _number(fault_t, "value", "fault", source, None))
    except ConfigError as err:
        if str(err).startswith(source):
            raise
        raise ConfigError(f"{source}: fault.{err}", err.field, err.index, err.value) from err

    disturbances = plant_t.get("disturbances", True)
    if not isinstance(disturbances, bool):
        raise ConfigError(
            f"{source}: plant.disturbances = {disturbances!r}: must be true or false",
            field="plant.disturbances",
        )
    plant: Any
    if is_em:
        params = {
            k: _number(plant_t, k, "plant", source, None) for k in _EM_PARAMETERS if k in plant_t
        }
        try:
            plant = plants.Electromechanical(fault, disturbances=disturbances, **params)
        except ConfigError as err:
            raise ConfigError(f"{source}: plant.{err}", err.field, err.index, err.value) from err
    else:
        if "disturbances" in plant_t:
            raise ConfigError(
                f"{source}: plant.disturbances: only for the electromechanical preset",
                field="plant.disturbances",
            )
        plant = plants.ExampleA(fault)
    x0_raw = plant_t.get("x0", list(plant.x0))
    if isinstance(x0_raw, str) or not isinstance(x0_raw, Sequence) or len(x0_raw) != plant.order:
        raise ConfigError(
            f"{source}: plant.x0 = {x0_raw!r}: must be a list of {plant.order} numbers",
            field="plant.x0",
            value=x0_raw,
        )
    x0 = tuple(_real(v, f"{source}: plant.x0[{i}]", "plant.x0", i) for i, v in enumerate(x0_raw))

    mode = ctrl_t.get("mode", "paper")
    if mode not in MODES:
        raise ConfigError(
            f'{source}: controller.mode = {mode!r}: expected "paper" or "compensated"',
            field="controller.mode",
            value=mode,
        )
    _no_unknown(ctrl_t, [k for k in CONFIG_KEYS if k != "order"], "controller", source)
    base = presets.PRESETS[preset](mode)
    base.update({k: v for k, v in ctrl_t.items() if k != "mode"})
    try:
        controller = validate_config(base)
    except ConfigError as err:
        raise ConfigError(f"{source}: controller.{err}", err.field, err.index, err.value) from err

    rtype = ref_t.get("type", "sine")
    if rtype != "sine":
        raise ConfigError(
            f"{source}: reference.type = {rtype!r}: only 'sine' is supported",
            field="reference.type",
            value=rtype,
        )
    _no_unknown(ref_t, ("type", "amplitude", "omega", "phase", "offset"), "reference", source)
    reference = Sine(
        _number(ref_t, "amplitude", "reference", source, 1.0 if is_em else 0.5),
        _number(ref_t, "omega", "reference", source, 1.0),
        _number(ref_t, "phase", "reference", source, 0.0),
        _number(ref_t, "offset", "reference", source, 0.0),
    )

    _no_unknown(sim_t, ("dt", "t_end", "substeps"), "simulation", source)
    dt = _number(sim_t, "dt", "simulation", source, 1e-4 if is_em else 1e-3)
    t_end = _number(sim_t, "t_end", "simulation", source, 20.0)
    for key, val in (("dt", dt), ("t_end", t_end)):
        if not val > 0.0:
            raise ConfigError(
                f"{source}: simulation.{key} = {val!r}: must be > 0", field=f"simulation.{key}"
            )
    substeps = sim_t.get("substeps", 1)
    if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
        raise ConfigError(
            f"{source}: simulation.substeps = {substeps!r}: must be an integer >= 1",
            field="simulation.substeps",
        )

    name = doc.get("name", "scenario")
    if not isinstance(name, str) or not name or any(c in name for c in "/\\\0"):
        raise ConfigError(f"{source}: name = {name!r}: must be a file-name safe string", "name")
    return Scenario(
        name=name,
        example="electromechanical" if is_em else "A",
        plant=plant,
        fault=ftype,
        T0=T0,
        controller=controller,
        reference=reference,
        x0=x0,
        dt=dt,
        t_end=t_end,
        substeps=substeps,
    )


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario file (TOML or JSON) for ``fxtc simulate``.

    Parameters
    ----------
    path : str or pathlib.Path
        The scenario file; see ``examples/scenario_example_a.toml`` for the layout.

    Returns
    -------
    Scenario
        The case.

    Raises
    ------
    fxtc.errors.ConfigError
        If the file cannot be read or an entry is invalid (the message names the file and
        the entry).
    """
    return scenario_from_dict(read_document(path), source=str(path))
