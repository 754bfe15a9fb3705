"""The swept quantities of a sweep file, and how their tables are read.

:class:`Variable` (one ``[sweep.variables]`` entry), :class:`X0Domain` (``[sweep.x0]``) and
:class:`StopWhen` (``[sweep.stop_when]``); the readers check every key and name it in their
errors (``sweep.x0.radius = -1.0: must be > 0``).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from fxtc import _checks
from fxtc.config import CONFIG_KEYS
from fxtc.errors import ConfigError

__all__ = [
    "DISTRIBUTIONS",
    "SCALAR_FIELDS",
    "StopWhen",
    "Variable",
    "X0Domain",
    "check_name",
    "flatten",
    "key_error",
    "no_unknown",
    "parse_name",
    "read_int",
    "read_real",
    "read_table",
    "read_variable",
    "read_x0_domain",
]

#: Distributions of a variable.
DISTRIBUTIONS = ("uniform", "loguniform", "normal")

_X0_KEYS = ("domain", "center", "half_width", "min", "max", "radius", "points")
_VAR_KEYS = ("dist", "min", "max", "mean", "std", "points")
_VECTOR_FIELDS = ("kb", "c1", "c2", "c3", "a", "gamma", "r", "theta0", "tau")
SCALAR_FIELDS = ("alpha", "beta", "b")
_FAULT_NUMBERS = ("T0", "nu", "gain", "weight", "offset", "rho", "b", "value")


def key_error(key: str, message: str) -> ConfigError:
    """Return the file error ``"key: message"``."""
    return ConfigError(f"{key}: {message}", field=key)


def read_real(value: object, key: str) -> float:
    """Return a finite number of the file (a wrong type is a file error too)."""
    try:
        return _checks.finite(value, key)
    except TypeError:
        raise _checks.fail(key, value, "must be a number") from None


def read_int(value: object, key: str, low: int) -> int:
    """Return an integer ``>= low`` of the file."""
    try:
        return _checks.integer(value, key, minimum=low)
    except TypeError:
        raise _checks.fail(key, value, f"must be an integer >= {low}") from None


def read_table(value: object, key: str) -> dict[str, Any]:
    """Return a table of the file as a dict."""
    if not isinstance(value, Mapping):
        raise ConfigError(f"{key}: must be a table", field=key)
    return dict(value)


def no_unknown(table: Mapping[str, Any], allowed: Sequence[str], section: str) -> None:
    """Refuse a key of ``table`` not in ``allowed``."""
    for key in table:
        if key not in allowed:
            raise key_error(
                f"{section}.{key}", f"unknown key (expected one of {', '.join(allowed)})"
            )


@dataclass(frozen=True)
class Variable:
    """One swept quantity.

    Parameters
    ----------
    name : str
        Column name (``x0_1``, ``c1_2``, ``alpha``, ``fault.T0``, ...).
    dist : str
        ``"uniform"``, ``"loguniform"`` or ``"normal"``.
    a : float
        ``min`` (uniform, loguniform) or ``mean`` (normal).
    b : float
        ``max`` (uniform, loguniform) or ``std`` (normal).
    points : int
        Grid points of this variable (grid method only).
    """

    name: str
    dist: str
    a: float
    b: float
    points: int = 1

    @property
    def kind(self) -> str:
        """str: ``"x0"``, ``"controller"`` or ``"fault"`` (see :func:`parse_name`)."""
        return parse_name(self.name)[0]


@dataclass(frozen=True)
class X0Domain:
    """Initial states in a box or a ball.

    Parameters
    ----------
    domain : str
        ``"box"`` or ``"ball"``.
    center : tuple of float
        Centre (physical units).
    half_width : tuple of float
        Box half-widths per state (``> 0``); unused for a ball.
    radius : float
        Ball radius ``> 0``; unused for a box.
    points : int
        Grid points per state (grid method, box only).
    """

    domain: str
    center: tuple[float, ...]
    half_width: tuple[float, ...] = ()
    radius: float = 0.0
    points: int = 1

    @property
    def dims(self) -> int:
        """int: Number of unit-cube coordinates the domain consumes (``n`` box, ``n + 1`` ball)."""
        n = len(self.center)
        return n + 1 if self.domain == "ball" else n


@dataclass(frozen=True)
class StopWhen:
    """Stop once the standard error of a metric's mean falls below a tolerance.

    The test is made between blocks, on the finished blocks ``0..j`` in run order, so that
    where a sweep stops does not depend on the order in which blocks finish.

    Parameters
    ----------
    metric : str
        A column of the result table (e.g. ``"t_c_0.02"``); missing values are skipped.
    stderr : float
        Tolerance ``> 0`` of ``std(metric) / sqrt(count)``.
    min_runs : int, optional
        Never stop before this many values are available (default 30).
    """

    metric: str
    stderr: float
    min_runs: int = 30

    def __call__(self, table: Any) -> bool:
        """Evaluate the test on a table.

        Parameters
        ----------
        table : pandas.DataFrame
            The finished runs.

        Returns
        -------
        bool
            ``True`` when the sweep may stop.
        """
        if self.metric not in table.columns:
            return False
        values = table[self.metric].astype("float64").dropna()
        count = int(values.shape[0])
        if count < max(self.min_runs, 2):
            return False
        return bool(float(values.std(ddof=1)) / math.sqrt(count) < self.stderr)


def read_x0_domain(
    table: Mapping[str, Any], center0: Sequence[float], grid: bool, n: int
) -> X0Domain:
    """Read the ``[sweep.x0]`` table.

    Parameters
    ----------
    table : Mapping
        The table.
    center0 : sequence of float
        The scenario's initial state (the default centre).
    grid : bool
        Whether the method is ``"grid"``.
    n : int
        ``sweep.n`` (the default number of points per state on a grid).

    Returns
    -------
    X0Domain
        The domain.

    Raises
    ------
    fxtc.errors.ConfigError
        An unknown key, or an empty or invalid domain.
    """
    key = "sweep.x0"
    no_unknown(table, _X0_KEYS, key)
    domain = table.get("domain", "box")
    if domain not in ("box", "ball"):
        raise ConfigError(
            f"{key}.domain = {domain!r}: expected 'box' or 'ball'", field=f"{key}.domain"
        )
    nx = len(center0)

    def vector(name: str, value: object) -> tuple[float, ...]:
        if isinstance(value, int | float) and not isinstance(value, bool):
            return (read_real(value, f"{key}.{name}"),) * nx
        if isinstance(value, str) or not isinstance(value, Sequence) or len(value) != nx:
            raise ConfigError(
                f"{key}.{name} = {value!r}: must be a number or a list of {nx} numbers",
                field=f"{key}.{name}",
            )
        return tuple(read_real(v, f"{key}.{name}[{i}]") for i, v in enumerate(value))

    points = read_int(table.get("points", n), f"{key}.points", 1)
    if domain == "ball":
        for bad in ("half_width", "min", "max"):
            if bad in table:
                raise key_error(f"{key}.{bad}", "only for domain = 'box'")
        if grid:
            raise key_error(f"{key}.domain", "a ball cannot be sampled on a grid (use a box)")
        if "radius" not in table:
            raise key_error(f"{key}.radius", "missing (the radius of the ball)")
        radius = read_real(table["radius"], f"{key}.radius")
        if not radius > 0.0:
            raise ConfigError(f"{key}.radius = {radius!r}: must be > 0", field=f"{key}.radius")
        center = vector("center", table.get("center", list(center0)))
        return X0Domain("ball", center, radius=radius)
    if "radius" in table:
        raise key_error(f"{key}.radius", "only for domain = 'ball'")
    if "min" in table or "max" in table:
        if "center" in table or "half_width" in table:
            raise key_error(f"{key}.min", "give either min and max or center and half_width")
        if "min" not in table or "max" not in table:
            raise key_error(f"{key}.{'max' if 'min' in table else 'min'}", "missing")
        lo = vector("min", table["min"])
        hi = vector("max", table["max"])
        for i, (a, b) in enumerate(zip(lo, hi, strict=True)):
            if not a < b:
                raise ConfigError(
                    f"{key}.min[{i}] = {a!r} >= max[{i}] = {b!r}: the box is empty",
                    field=f"{key}.min",
                    index=i,
                )
        center = tuple(0.5 * (a + b) for a, b in zip(lo, hi, strict=True))
        half = tuple(0.5 * (b - a) for a, b in zip(lo, hi, strict=True))
        return X0Domain("box", center, half_width=half, points=points)
    if "half_width" not in table:
        raise key_error(f"{key}.half_width", "missing (or give min and max)")
    center = vector("center", table.get("center", list(center0)))
    half = vector("half_width", table["half_width"])
    for i, h in enumerate(half):
        if not h > 0.0:
            raise ConfigError(
                f"{key}.half_width[{i}] = {h!r}: must be > 0 (the box is empty)",
                field=f"{key}.half_width",
                index=i,
            )
    return X0Domain("box", center, half_width=half, points=points)


def flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Flatten dotted TOML keys (``fault.T0 = {...}``) into ``"fault.T0"``.

    A name given twice (JSON's ``"fault.T0"`` beside ``"fault": {"T0": ...}``) is refused.
    """
    out: dict[str, Any] = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping) and value and not (set(value) & set(_VAR_KEYS)):
            inner = flatten(value, f"{name}.")
        else:
            inner = {name: value}
        for sub, entry in inner.items():
            if sub in out:
                raise key_error(f"sweep.variables.{sub}", "given twice")
            out[sub] = entry
    return out


_INDEX = re.compile(r"[1-9][0-9]*", re.ASCII)


def parse_name(name: str) -> tuple[str, str, int | None]:
    """Split a variable name into what it sets: the one parser of variable names.

    Parameters
    ----------
    name : str
        ``x0_<i>``, ``<gain>_<i>``, ``alpha``/``beta``/``b`` or ``fault.<key>``; an index
        ``<i>`` is written in canonical form (ASCII digits, no leading zero: ``c1_2``, not
        ``c1_02``), or ``plant.<name>``.

    Returns
    -------
    tuple
        ``(kind, field, index)``: ``("x0", "x0", i - 1)``, ``("controller", gain, i - 1)``,
        ``("controller", scalar, None)``, ``("fault", key, None)`` or ``("plant", name,
        None)``; ``("unknown", name, None)`` for anything else (a non-canonical index
        included).
    """
    if name.startswith("fault."):
        return ("fault", name[6:], None)
    if name.startswith("plant."):
        return ("plant", name[6:], None)
    if name in SCALAR_FIELDS:
        return ("controller", name, None)
    head, sep, tail = name.rpartition("_")
    if sep and _INDEX.fullmatch(tail):
        if head == "x0":
            return ("x0", "x0", int(tail) - 1)
        if head in _VECTOR_FIELDS:
            return ("controller", head, int(tail) - 1)
    return ("unknown", name, None)


def check_name(
    name: str,
    order: int,
    fault_keys: Sequence[str],
    x0_domain: bool,
    plant_keys: Sequence[str] | None = None,
) -> None:
    """Check that a variable names a quantity that can be swept.

    Parameters
    ----------
    name : str
        The variable name.
    order : int
        Order of the plant.
    fault_keys : sequence of str
        The numbers the scenario's fault type accepts.
    x0_domain : bool
        Whether ``[sweep.x0]`` already samples the initial states.
    plant_keys : sequence of str or None, optional
        The attributes a user plant declares in ``per_run`` (``None``: a preset plant,
        whose parameters are not swept).

    Raises
    ------
    fxtc.errors.ConfigError
        If it names nothing that can be swept.
    """
    key = f"sweep.variables.{name}"
    known = (
        f"x0_1..x0_{order}, <gain>_<i> for {', '.join(_VECTOR_FIELDS)}, "
        f"{', '.join(SCALAR_FIELDS)}, fault.<key>, plant.<name>"
    )
    kind, field, index = parse_name(name)
    if kind == "plant":
        if plant_keys is None:
            raise key_error(key, "plant.<name> sweeps a parameter of a user plant (plant.class)")
        if field not in plant_keys:
            raise key_error(
                key,
                f"the plant does not declare {field!r} in per_run "
                f"(it declares {', '.join(plant_keys) or 'none'})"[:150],
            )
        return
    if kind == "fault":
        if field not in _FAULT_NUMBERS:
            raise key_error(
                key, f"unknown field to sweep (a fault accepts {', '.join(_FAULT_NUMBERS)})"
            )
        if field not in fault_keys:
            raise key_error(key, f"the fault type does not use {field!r}")
        return
    if kind == "x0":
        if x0_domain:
            raise key_error(key, "x0 is already sampled by [sweep.x0]")
        if index is None or index >= order:
            raise key_error(key, f"unknown field to sweep (states are x0_1..x0_{order})")
        return
    if kind == "controller":
        if index is None:
            return
        length = order - 1 if field == "tau" else order
        if index < length:
            return
        raise key_error(
            key, f"unknown field to sweep ({field} has entries {field}_1..{field}_{length})"
        )
    head, _, tail = name.rpartition("_")
    if head in ("x0", *_VECTOR_FIELDS) and tail.isdigit() and tail != "0":
        raise key_error(
            key,
            f"index {tail[:12]!r} is not canonical (write {head}_1, {head}_2, ...: ASCII "
            "digits, no leading zero)",
        )
    if name in CONFIG_KEYS:
        raise key_error(key, f"unknown field to sweep (name one entry, e.g. {name}_1)")
    raise key_error(key, f"unknown field to sweep (expected {known})")


def read_variable(name: str, entry: object, grid: bool, n: int) -> Variable:
    """Read one ``[sweep.variables]`` entry.

    Parameters
    ----------
    name : str
        The variable (column) name.
    entry : object
        Its table ``{dist, min, max}`` or ``{dist = "normal", mean, std}``.
    grid : bool
        Whether the method is ``"grid"``.
    n : int
        ``sweep.n`` (the default number of grid points).

    Returns
    -------
    Variable
        The variable.

    Raises
    ------
    fxtc.errors.ConfigError
        An unknown key, an empty range or an invalid distribution.
    """
    key = f"sweep.variables.{name}"
    if not isinstance(entry, Mapping):
        raise ConfigError(f"{key}: must be a table {{dist, min, max}}", field=key)
    no_unknown(entry, _VAR_KEYS, key)
    dist = entry.get("dist", "uniform")
    if dist not in DISTRIBUTIONS:
        raise ConfigError(
            f"{key}.dist = {dist!r}: expected one of {', '.join(DISTRIBUTIONS)}",
            field=f"{key}.dist",
        )
    points = read_int(entry.get("points", n), f"{key}.points", 1)
    if "points" in entry and not grid:
        raise key_error(f"{key}.points", "only for method = 'grid'")
    if dist == "normal":
        if grid:
            raise key_error(f"{key}.dist", "a normal distribution cannot be sampled on a grid")
        for bad in ("min", "max"):
            if bad in entry:
                raise key_error(f"{key}.{bad}", "a normal distribution takes mean and std")
        for req in ("mean", "std"):
            if req not in entry:
                raise key_error(f"{key}.{req}", "missing")
        mean = read_real(entry["mean"], f"{key}.mean")
        std = read_real(entry["std"], f"{key}.std")
        if not std > 0.0:
            raise ConfigError(f"{key}.std = {std!r}: must be > 0", field=f"{key}.std")
        return Variable(name, dist, mean, std, points)
    for bad in ("mean", "std"):
        if bad in entry:
            raise key_error(f"{key}.{bad}", f"a {dist} distribution takes min and max")
    for req in ("min", "max"):
        if req not in entry:
            raise key_error(f"{key}.{req}", "missing")
    lo = read_real(entry["min"], f"{key}.min")
    hi = read_real(entry["max"], f"{key}.max")
    if not lo < hi:
        raise ConfigError(
            f"{key}: min = {lo!r} >= max = {hi!r}: the range is empty", field=f"{key}.min"
        )
    if dist == "loguniform" and not lo > 0.0:
        raise ConfigError(
            f"{key}.min = {lo!r}: must be > 0 for a loguniform distribution", field=f"{key}.min"
        )
    return Variable(name, dist, lo, hi, points)
