"""The knobs of a gain search: which configuration entries vary, and over what range.

Notation: a knob is named after the configuration field and, for a list field, the 1-based
entry, ``c1_2`` being entry 2 of ``c1`` (the column names of
:attr:`fxtc.EnsembleResult.metrics`). Positive gains are searched log-uniformly over
``[v / SPAN, v * SPAN]`` around the template's value ``v``; the exponents over the ranges the
law accepts without a warning (``alpha`` in ``[0.6, 0.99]``, ``beta`` in ``[1.1, 3]``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from fxtc.ensemble_inputs import BASELINE_KINDS, BASELINE_LIST_FIELDS, LIST_FIELDS, SCALAR_FIELDS
from fxtc.errors import ConfigError

__all__ = ["SPAN", "Knob", "default_knobs", "knobs_from_ranges"]

#: Positive gains are searched over ``[v / SPAN, v * SPAN]`` around the template's value.
SPAN = 5.0
#: Fields of the law searched by default (``b`` and ``kb`` are the plant's, not gains).
LAW_GAINS = ("c1", "c2", "c3", "a", "gamma", "r", "tau", "theta0")
#: Ranges of the exponents, inside what the law accepts without a warning.
EXPONENTS = {"alpha": (0.6, 0.99), "beta": (1.1, 3.0)}
#: The range of an entry whose template value is zero (``theta0``), searched linearly.
ZERO_RANGE = (0.0, 1.0)


@dataclass(frozen=True)
class Knob:
    """One searched configuration entry.

    Parameters
    ----------
    field : str
        The configuration field (``"c1"``, ``"alpha"``, ``"k"``, ...).
    index : int or None
        0-based entry of a list field, ``None`` for a scalar field.
    low, high : float
        The searched range, ``low < high``.
    log : bool
        Search in the logarithm (both bounds then ``> 0``).
    """

    field: str
    index: int | None
    low: float
    high: float
    log: bool

    @property
    def name(self) -> str:
        """str: ``field`` for a scalar, ``field_<index + 1>`` for a list entry."""
        return self.field if self.index is None else f"{self.field}_{self.index + 1}"


def _fields(template: Mapping[str, Any]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    if template.get("kind") in BASELINE_KINDS:
        return (), BASELINE_LIST_FIELDS
    return SCALAR_FIELDS, LIST_FIELDS


def _around(field: str, index: int | None, value: float) -> Knob:
    if value > 0.0:
        return Knob(field, index, value / SPAN, value * SPAN, True)
    return Knob(field, index, *ZERO_RANGE, False)


def default_knobs(template: Mapping[str, Any]) -> list[Knob]:
    """Return every gain of a configuration as a knob.

    Parameters
    ----------
    template : mapping
        A law configuration (``Controller.to_config()``) or a baseline configuration
        (``{"kind": "dsc" | "blf" | "integral", ...}``).

    Returns
    -------
    list of Knob
        The law: every entry of ``c1, c2, c3, a, gamma, r, tau, theta0``, and ``alpha``,
        ``beta``; a baseline: every entry of its gains (``k``, ``tau``, ``c``, ``ki``).
    """
    knobs: list[Knob] = []
    if template.get("kind") in BASELINE_KINDS:
        for field in BASELINE_LIST_FIELDS:
            if field == "kb":
                continue
            for j, v in enumerate(template.get(field) or ()):
                knobs.append(_around(field, j, float(v)))
        return knobs
    for field in LAW_GAINS:
        for j, v in enumerate(template.get(field) or ()):
            knobs.append(_around(field, j, float(v)))
    for field, (lo, hi) in EXPONENTS.items():
        knobs.append(Knob(field, None, lo, hi, False))
    return knobs


def _bound(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"knobs.{name}: expected two numbers, got {value!r}"[:190])
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f"knobs.{name}: bounds must be finite, got {v!r}")
    return v


def knobs_from_ranges(
    template: Mapping[str, Any], ranges: Mapping[str, Sequence[float]]
) -> list[Knob]:
    """Build knobs from ``{"c1_1": [low, high], "alpha": [low, high], ...}``.

    Parameters
    ----------
    template : mapping
        The configuration the names refer to.
    ranges : mapping of str to two numbers
        Per knob name (canonical: ``field`` or ``field_<1-based index>``) its range; a range
        with both bounds ``> 0`` is searched in the logarithm.

    Returns
    -------
    list of Knob
        One knob per entry, in the given order.

    Raises
    ------
    ConfigError
        For an unknown or non-canonical name, an entry outside the field, or a bad range.
    """
    scalars, lists = _fields(template)
    knobs: list[Knob] = []
    for name, rng in ranges.items():
        field, _, idx = name.rpartition("_")
        if name in scalars:
            field, index = name, None
        elif field in lists and idx.isascii() and idx.isdigit() and not idx.startswith("0"):
            index = int(idx) - 1
            width = len(template.get(field) or ())
            if index >= width:
                raise ConfigError(f"knobs.{name}: {field} has {width} entries, got entry {idx}")
        else:
            raise ConfigError(f"knobs.{name}: not a searchable field of this configuration")
        if not isinstance(rng, Sequence) or isinstance(rng, str) or len(rng) != 2:
            raise ConfigError(f"knobs.{name}: expected [low, high], got {rng!r}"[:190])
        lo, hi = _bound(rng[0], name), _bound(rng[1], name)
        if not lo < hi:
            raise ConfigError(f"knobs.{name}: expected low < high, got [{lo!r}, {hi!r}]")
        knobs.append(Knob(field, index, lo, hi, lo > 0.0))
    if not knobs:
        raise ConfigError("knobs: expected at least one knob")
    return knobs
