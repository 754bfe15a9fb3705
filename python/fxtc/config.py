"""Controller configuration: the schema and its TOML/JSON files (``docs/law.md`` §15.1).

One schema is used everywhere (a Python ``dict``, a JSON object, a TOML document, and the
``config`` object of every conformance vector file):

==================  ==========================================================================
key                 meaning
==================  ==========================================================================
``order``           system order ``n >= 1`` (an integer)
``mode``            ``"paper"`` (default) or ``"compensated"``
``filter_init``     ``"virtual"`` (default) or ``"state"`` (``docs/law.md`` §3)
``discretisation``  ``"explicit"`` (default) or ``"implicit"`` (``docs/law.md`` §8.1)
``alpha``           fractional fixed-time exponent, in ``(0, 1)``
``beta``            high-order fixed-time exponent, ``> 1``
``b``               normalising constant of the minimal learning parameter, ``> 0``
``kb``              ``n`` barrier bounds ``kb_i > 0`` of the error surfaces ``|z_i| < kb_i``
``c1``              ``n`` gains ``c_i1 > 0`` of the ``alpha``-power terms
``c2``              ``n`` gains ``c_i2 > 0`` of the ``beta``-power terms
``c3``              ``n`` robust gains ``c_i3 > 0``
``a``               ``n`` Young constants ``a_i > 0`` of the NN term
``gamma``           ``n`` adaptation gains ``gamma_i > 0``
``r``               ``n`` leakage rates ``r_i >= 0``
``tau``             ``n - 1`` filter time constants ``tau_i > 0`` of ``s_2 .. s_n`` [s]
``theta0``          ``n`` initial estimates ``Theta_hat_i(0) >= 0``
``rbf``             ``n`` objects ``{"centers": l_i rows of d_i numbers, "width": eta_i > 0}``
                    with ``d_1 = 3`` and ``d_i = i + 2``; or, in the compact form, ``n``
                    objects ``{"nodes": l_i, "low": lo, "high": hi, "width": eta_i}`` (a
                    diagonal grid of ``l_i`` centres from ``lo`` to ``hi`` in every input
                    dimension, :func:`fxtc.presets.diagonal_centers`), or one such object for
                    every stage
==================  ==========================================================================

The normalised copy (and :func:`dump_config`, and ``Controller.to_config``) always writes
the explicit centres, whichever form was given.

The value rules live in one place, the compiled core: :func:`validate_config` hands the
mapping to it and returns its normalised copy, or raises the core's
:class:`fxtc.errors.ConfigError` naming the field, the index and the value (``"kb[1] =
-1.0: must be > 0"``, ``"rbf[0].width = 0.0: must be > 0"``). :func:`load_config`,
scenario files (:mod:`fxtc.scenario`), :meth:`fxtc.Controller.from_config` and
:class:`fxtc.reference.ReferenceController` all give the same verdict and the same message
for the same configuration. ``alpha < 0.6`` is valid; :meth:`fxtc.Controller.from_config`
warns about it with a :class:`fxtc.errors.FxtcWarning` (the paper's Remark 4 asks for
``alpha`` in ``(0.6, 1)``).

This module reads and writes files: a file that cannot be read, is not UTF-8, does not
parse, nests too deeply, holds an integer of more than 300 digits or repeats a JSON key is
refused with a one-line :class:`~fxtc.errors.ConfigError` naming the file.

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

or, with the compact form, one line for every stage::

    rbf = { nodes = 11, low = -5.0, high = 5.0, width = 2.0 }
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from fxtc import _fxtc
from fxtc.errors import ConfigError

__all__ = [
    "CONFIG_KEYS",
    "MAX_DOCUMENT_BYTES",
    "MODES",
    "dump_config",
    "load_config",
    "read_document",
    "validate_config",
]

#: The two control-law modes (``docs/law.md`` §6 and §9).
MODES = ("paper", "compensated")

#: Keys of the configuration schema, in canonical order (as the core writes them).
CONFIG_KEYS: tuple[str, ...] = tuple(_fxtc.preset_config("example_a"))

#: Largest configuration or scenario file read [bytes].
MAX_DOCUMENT_BYTES = 16 * 1024 * 1024

#: Longest integer literal read from a file [digits].
_MAX_DIGITS = 300

#: Longest reason quoted from a parser.
_MAX_REASON = 120


def validate_config(cfg: Mapping[str, Any], *, source: str | None = None) -> dict[str, Any]:
    """Validate a controller configuration with the core's rules; return a normalised copy.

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
        (``order`` an ``int``) and every vector a ``list``; RBF networks with their
        explicit ``centers`` (a compact ``{nodes, low, high, width}`` entry is expanded).

    Raises
    ------
    fxtc.errors.ConfigError
        If any field is missing, unknown, of the wrong type or length, non-finite or out of
        range. The error's ``field``, ``index`` and ``value`` attributes locate the problem;
        the message is the core's, the same as :meth:`fxtc.Controller.from_config`'s.
    TypeError
        If `cfg` is not a mapping.
    """
    try:
        return _fxtc.validate_config(cfg)
    except ConfigError as err:
        if source is None:
            raise
        raise ConfigError(f"{source}: {err}", err.field, err.index, err.value) from err


def _reason(err: BaseException) -> str:
    """Return a parser's message on one short line."""
    text = " ".join(str(err).split())
    if "digits" in text and "integer" in text:
        return f"an integer has more than {_MAX_DIGITS} digits"
    return text if len(text) <= _MAX_REASON else text[: _MAX_REASON - 3] + "..."


def _json_int(literal: str) -> int:
    if len(literal.lstrip("-")) > _MAX_DIGITS:
        raise ValueError(f"an integer has more than {_MAX_DIGITS} digits")
    return int(literal)


def _json_object(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"duplicate key {key!r}")
        out[key] = value
    return out


def _check_digits(doc: Any, depth: int = 0) -> None:
    """Refuse TOML integers of more than ``_MAX_DIGITS`` digits (JSON ones never parse)."""
    if isinstance(doc, int) and not isinstance(doc, bool):
        if doc.bit_length() > _MAX_DIGITS * 3.33:
            raise ValueError(f"an integer has more than {_MAX_DIGITS} digits")
    elif isinstance(doc, dict):
        for v in doc.values():
            _check_digits(v, depth + 1)
    elif isinstance(doc, list):
        for v in doc:
            _check_digits(v, depth + 1)


def read_document(path: str | Path) -> dict[str, Any]:
    """Read a TOML (``.toml``) or JSON (``.json``) file into a dict.

    Parameters
    ----------
    path : str or pathlib.Path
        The file. The format is chosen by the suffix. A UTF-8 byte-order mark at the
        start is skipped.

    Returns
    -------
    dict
        The parsed top-level table/object.

    Raises
    ------
    fxtc.errors.ConfigError
        If the file cannot be read, is larger than :data:`MAX_DOCUMENT_BYTES`, is not UTF-8,
        has an unknown suffix, does not parse (a repeated JSON key, an integer of more than
        300 digits and nesting too deep for the parser included), or its top level is not a
        table/object. The message is one line naming the file.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".toml", ".json"):
        raise ConfigError(f"{p}: unknown configuration format {suffix!r} (use .toml or .json)")
    try:
        with p.open("rb") as fh:
            raw = fh.read(MAX_DOCUMENT_BYTES + 1)
    except OSError as err:
        raise ConfigError(f"{p}: cannot read: {err.strerror or err}") from None
    if len(raw) > MAX_DOCUMENT_BYTES:
        raise ConfigError(f"{p}: larger than {MAX_DOCUMENT_BYTES} bytes")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(f"{p}: not UTF-8 text (byte {err.start})") from None
    text = text.removeprefix("\ufeff")  # a byte-order mark, as some editors write
    try:
        if suffix == ".toml":
            doc = tomllib.loads(text)
            _check_digits(doc)
        else:
            doc = json.loads(text, object_pairs_hook=_json_object, parse_int=_json_int)
    except RecursionError:
        raise ConfigError(f"{p}: cannot parse: nested too deeply") from None
    except ValueError as err:  # TOMLDecodeError, JSONDecodeError and the hooks' errors
        raise ConfigError(f"{p}: cannot parse: {_reason(err)}") from None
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
        If the configuration is invalid, the suffix is neither ``.toml`` nor ``.json``, or
        the file cannot be written.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".toml", ".json"):
        raise ConfigError(f"{p}: unknown configuration format {suffix!r} (use .toml or .json)")
    clean = validate_config(cfg)
    if suffix == ".json":
        text = json.dumps(clean, indent=2) + "\n"
    else:
        # Every key the normalised copy holds (the optional ones only when not the default).
        lines = [f"{key} = {_toml_value(value)}" for key, value in clean.items() if key != "rbf"]
        for net in clean["rbf"]:
            lines += ["", "[[rbf]]", f"width = {_toml_value(net['width'])}", "centers = ["]
            lines += [f"    {_toml_value(row)}," for row in net["centers"]]
            lines.append("]")
        text = "\n".join(lines) + "\n"
    try:
        p.write_text(text, encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"{p}: cannot write: {err.strerror or err}") from None
    return p
