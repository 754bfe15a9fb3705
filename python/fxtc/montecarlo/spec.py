"""The sweep file of ``fxtc montecarlo``: a scenario plus a ``[sweep]`` table.

A sweep file is a scenario file (the layout of ``examples/scenario_example_a.toml``:
``name``, ``[plant]``, ``[fault]``, ``[controller]``, ``[reference]``, ``[simulation]``) with
one more table describing what varies from run to run::

    [sweep]
    method = "sobol"            # "grid" | "random" | "lhs" | "sobol"
    n = 1024                    # runs (grid: points per variable)
    seed = 0                    # root seed of the design
    block_size = 256            # runs per block (optional)
    timeout = 600.0             # seconds per block (optional; checked at every sample)
    continue_on_error = false   # a failed block does not stop the sweep
    retries = 2                 # dask: retries of a failed block

    [sweep.x0]                  # initial states in a box or a ball (optional)
    domain = "box"              # "box" | "ball"
    center = [0.2, -0.3]        # default: plant.x0
    half_width = 0.05           # box: a number or one per state (or min = [...], max = [...])
    # radius = 0.05             # ball (Euclidean)

    [sweep.variables]           # name = {dist, min, max}
    c1_1 = {dist = "loguniform", min = 1.0, max = 4.0}
    fault.T0 = {dist = "uniform", min = 5.0, max = 15.0}

    [sweep.stop_when]           # optional early stop, checked between blocks
    metric = "t_c_0.02"
    stderr = 0.005
    min_runs = 200

Variables are named after the column they fill in the result table:

* ``x0_<i>`` - the ``i``-th initial state (1-based; not together with ``[sweep.x0]``);
* ``<field>_<i>`` - entry ``i`` of a vector gain of the controller (``kb``, ``c1``, ``c2``,
  ``c3``, ``a``, ``gamma``, ``r``, ``theta0``, ``tau``), ``alpha``, ``beta`` or ``b`` for the
  scalars (see ``docs/law.md`` §15.1);
* ``fault.<key>`` - a number of the ``[fault]`` table that its type accepts (``T0``, ``nu``,
  ``gain``, ``weight``, ``offset``, ``rho``, ``b``, ``value``).

Distributions: ``uniform`` and ``loguniform`` (``min < max``; ``min > 0`` for the latter) and
``normal`` (``mean``, ``std > 0``; not on a grid). On a grid a variable may give its own
``points``. Every error names the key, for example ``sweep.x0.radius = -1: must be > 0``.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fxtc.config import CONFIG_KEYS, read_document, validate_config
from fxtc.errors import ConfigError
from fxtc.scenario import scenario_from_dict as case_from_dict

__all__ = [
    "DISTRIBUTIONS",
    "MAX_RUNS",
    "METHODS",
    "MonteCarloSpec",
    "StopWhen",
    "Variable",
    "X0Domain",
    "load_spec",
    "spec_from_dict",
]

#: Sampling methods of ``[sweep] method``.
METHODS = ("grid", "random", "lhs", "sobol")
#: Distributions of a variable.
DISTRIBUTIONS = ("uniform", "loguniform", "normal")
#: Largest number of runs of one sweep (checked before anything is allocated).
MAX_RUNS = 10_000_000

_SWEEP_KEYS = (
    "method",
    "n",
    "seed",
    "block_size",
    "timeout",
    "continue_on_error",
    "retries",
    "x0",
    "variables",
    "stop_when",
)
_X0_KEYS = ("domain", "center", "half_width", "min", "max", "radius", "points")
_VAR_KEYS = ("dist", "min", "max", "mean", "std", "points")
_STOP_KEYS = ("metric", "stderr", "min_runs")
_VECTOR_FIELDS = ("kb", "c1", "c2", "c3", "a", "gamma", "r", "theta0", "tau")
_SCALAR_FIELDS = ("alpha", "beta", "b")
_FAULT_NUMBERS = ("T0", "nu", "gain", "weight", "offset", "rho", "b", "value")
#: Default block size bounds (runs).
_MIN_BLOCK = 256
_MAX_BLOCK = 4096


def _err(key: str, message: str) -> ConfigError:
    return ConfigError(f"{key}: {message}", field=key)


def _real(value: object, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{key} = {value!r}: must be a number", field=key, value=value)
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f"{key} = {v!r}: must be finite", field=key, value=v)
    return v


def _int(value: object, key: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < low:
        raise ConfigError(f"{key} = {value!r}: must be an integer >= {low}", field=key, value=value)
    return int(value)


def _table(value: object, key: str) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(f"{key}: must be a table", field=key)
    return dict(value)


def _no_unknown(table: Mapping[str, Any], allowed: Sequence[str], section: str) -> None:
    for key in table:
        if key not in allowed:
            raise _err(f"{section}.{key}", f"unknown key (expected one of {', '.join(allowed)})")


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
        """str: ``"x0"``, ``"controller"`` or ``"fault"``."""
        if self.name.startswith("fault."):
            return "fault"
        if self.name.startswith("x0_"):
            return "x0"
        return "controller"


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


@dataclass(frozen=True)
class MonteCarloSpec:
    """A validated sweep (see the module docstring for the file layout).

    Parameters
    ----------
    doc : dict
        The whole document as read (plain TOML/JSON values); workers rebuild everything from it.
    source : str
        Name used in messages (the file name).
    method : str
        ``"grid"``, ``"random"``, ``"lhs"`` or ``"sobol"``.
    n : int
        Runs (grid: points per variable, unless a variable gives ``points``).
    seed : int
        Root seed.
    x0 : X0Domain or None
        Domain of the initial states, if sampled as a whole.
    variables : tuple of Variable
        The other swept quantities, in file order.
    n_runs : int
        Total number of runs.
    block_size : int
        Runs per block.
    timeout : float or None
        Seconds allowed per block.
    continue_on_error : bool
        Whether a failed or timed-out block lets the sweep go on.
    retries : int
        Retries of a failed block on a cluster.
    stop_when : StopWhen or None
        Early stop from the file.
    """

    doc: dict[str, Any]
    source: str
    method: str
    n: int
    seed: int
    x0: X0Domain | None
    variables: tuple[Variable, ...]
    n_runs: int
    block_size: int
    timeout: float | None = None
    continue_on_error: bool = False
    retries: int = 2
    stop_when: StopWhen | None = None
    _hash: str = field(default="", repr=False, compare=False)

    # ------------------------------------------------------------------ derived
    @property
    def hash(self) -> str:
        """str: SHA-256 (hex, 16 digits) of the canonical document and the fxtc version."""
        return self._hash

    @property
    def n_blocks(self) -> int:
        """int: Number of blocks."""
        return -(-self.n_runs // self.block_size)

    def block_range(self, index: int) -> tuple[int, int]:
        """Return the runs ``[start, stop)`` of a block.

        Parameters
        ----------
        index : int
            Block index ``0 .. n_blocks - 1``.

        Returns
        -------
        tuple of int
            ``(start, stop)``.
        """
        start = index * self.block_size
        return start, min(start + self.block_size, self.n_runs)

    @property
    def columns(self) -> tuple[str, ...]:
        """Tuple of str: Names of the design columns, in order."""
        names: list[str] = []
        if self.x0 is not None:
            names += [f"x0_{i + 1}" for i in range(len(self.x0.center))]
        names += [v.name for v in self.variables]
        return tuple(names)

    def scenario(self) -> Scenario:
        """Build the base scenario (no variable applied).

        Returns
        -------
        Scenario
            Plant, controller configuration, reference, ``x0``, ``dt``, ``t_end``.
        """
        return scenario_from_dict(_scenario_doc(self.doc), source=self.source)

    def scenario_for(self, values: Mapping[str, float]) -> Scenario:
        """Build the scenario of one run.

        Parameters
        ----------
        values : Mapping
            Column name -> value of the run (a subset of :attr:`columns`).

        Returns
        -------
        Scenario
            The base scenario with the values applied.
        """
        return scenario_from_dict(_apply(self.doc, values), source=self.source)


@dataclass(frozen=True)
class Scenario:
    """The parts of one run of a sweep, built from a scenario document.

    Parameters
    ----------
    name, example, fault : str
        Case name, ``"A"`` or ``"electromechanical"``, fault type.
    plant : object
        The plant with its fault.
    T0 : float or None
        Fault onset [s].
    controller : dict
        The validated controller configuration.
    reference : callable
        ``t -> (xd, xd_dot, xd_ddot)``.
    x0 : tuple of float
        Initial physical state.
    dt, t_end : float
        Sampling period and final time [s].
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


def scenario_from_dict(doc: Mapping[str, Any], source: str = "<scenario>") -> Scenario:
    """Build the :class:`Scenario` of a scenario document (via :mod:`fxtc.scenario`).

    Parameters
    ----------
    doc : Mapping
        The scenario document (no ``[sweep]``).
    source : str, optional
        Name used in error messages.

    Returns
    -------
    Scenario
        Plant, controller configuration, reference, ``x0``, ``dt``, ``t_end``.
    """
    case = case_from_dict(doc, source=source)
    return Scenario(
        name=case.name,
        example=case.example,
        plant=case.make_plant(),
        fault=case.fault,
        T0=case.T0,
        controller=case.controller_config(),
        reference=case.make_reference(),
        x0=case.x0,
        dt=case.dt,
        t_end=case.t_end,
        substeps=case.substeps,
    )


def _scenario_doc(doc: Mapping[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in doc.items() if k != "sweep"}


def _apply(doc: Mapping[str, Any], values: Mapping[str, float]) -> dict[str, Any]:
    """Return a scenario document with the run's values substituted."""
    out = copy.deepcopy(_scenario_doc(doc))
    base: dict[str, Any] | None = None
    for name, value in values.items():
        v = float(value)
        if name.startswith("fault."):
            out.setdefault("fault", {})[name[6:]] = v
        elif name.startswith("x0_"):
            plant = out.setdefault("plant", {})
            if "x0" not in plant:
                if base is None:
                    base = _base_scenario(doc)
                plant["x0"] = list(base["x0"])
            plant["x0"] = list(plant["x0"])
            plant["x0"][int(name[3:]) - 1] = v
        else:
            ctrl = out.setdefault("controller", {})
            field_, idx = _split_gain(name)
            if idx is None:
                ctrl[field_] = v
            else:
                if field_ not in ctrl:
                    if base is None:
                        base = _base_scenario(doc)
                    ctrl[field_] = list(base["controller"][field_])
                ctrl[field_] = list(ctrl[field_])
                ctrl[field_][idx] = v
    return out


def _base_scenario(doc: Mapping[str, Any]) -> dict[str, Any]:
    scn = scenario_from_dict(_scenario_doc(doc))
    return {"x0": list(scn.x0), "controller": scn.controller}


def _split_gain(name: str) -> tuple[str, int | None]:
    if name in _SCALAR_FIELDS:
        return name, None
    head, _, tail = name.rpartition("_")
    return head, int(tail) - 1


# ---------------------------------------------------------------------------- parsing
def _x0_domain(table: Mapping[str, Any], center0: Sequence[float], grid: bool, n: int) -> X0Domain:
    key = "sweep.x0"
    _no_unknown(table, _X0_KEYS, key)
    domain = table.get("domain", "box")
    if domain not in ("box", "ball"):
        raise ConfigError(
            f"{key}.domain = {domain!r}: expected 'box' or 'ball'", field=f"{key}.domain"
        )
    nx = len(center0)

    def vector(name: str, value: object) -> tuple[float, ...]:
        if isinstance(value, numbers.Real) and not isinstance(value, bool):
            return (_real(value, f"{key}.{name}"),) * nx
        if isinstance(value, str) or not isinstance(value, Sequence) or len(value) != nx:
            raise ConfigError(
                f"{key}.{name} = {value!r}: must be a number or a list of {nx} numbers",
                field=f"{key}.{name}",
            )
        return tuple(_real(v, f"{key}.{name}[{i}]") for i, v in enumerate(value))

    points = _int(table.get("points", n), f"{key}.points", 1)
    if domain == "ball":
        for bad in ("half_width", "min", "max"):
            if bad in table:
                raise _err(f"{key}.{bad}", "only for domain = 'box'")
        if grid:
            raise _err(f"{key}.domain", "a ball cannot be sampled on a grid (use a box)")
        if "radius" not in table:
            raise _err(f"{key}.radius", "missing (the radius of the ball)")
        radius = _real(table["radius"], f"{key}.radius")
        if not radius > 0.0:
            raise ConfigError(f"{key}.radius = {radius!r}: must be > 0", field=f"{key}.radius")
        center = vector("center", table.get("center", list(center0)))
        return X0Domain("ball", center, radius=radius)
    if "radius" in table:
        raise _err(f"{key}.radius", "only for domain = 'ball'")
    if "min" in table or "max" in table:
        if "center" in table or "half_width" in table:
            raise _err(f"{key}.min", "give either min and max or center and half_width")
        if "min" not in table or "max" not in table:
            raise _err(f"{key}.{'max' if 'min' in table else 'min'}", "missing")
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
        raise _err(f"{key}.half_width", "missing (or give min and max)")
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


def _flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Flatten dotted TOML keys (``fault.T0 = {...}``) into ``"fault.T0"``."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping) and value and not (set(value) & set(_VAR_KEYS)):
            out.update(_flatten(value, f"{name}."))
        else:
            out[name] = value
    return out


def _check_name(name: str, order: int, fault_keys: Sequence[str], x0_domain: bool) -> None:
    key = f"sweep.variables.{name}"
    known = (
        f"x0_1..x0_{order}, <gain>_<i> for {', '.join(_VECTOR_FIELDS)}, "
        f"{', '.join(_SCALAR_FIELDS)}, fault.<key>"
    )
    if name.startswith("fault."):
        sub = name[6:]
        if sub not in _FAULT_NUMBERS:
            raise _err(key, f"unknown field to sweep (a fault accepts {', '.join(_FAULT_NUMBERS)})")
        if sub not in fault_keys:
            raise _err(key, f"the fault type does not use {sub!r}")
        return
    if name.startswith("x0_"):
        if x0_domain:
            raise _err(key, "x0 is already sampled by [sweep.x0]")
        tail = name[3:]
        if not (tail.isdigit() and 1 <= int(tail) <= order):
            raise _err(key, f"unknown field to sweep (states are x0_1..x0_{order})")
        return
    if name in _SCALAR_FIELDS:
        return
    head, _, tail = name.rpartition("_")
    if head in _VECTOR_FIELDS and tail.isdigit():
        length = order - 1 if head == "tau" else order
        if 1 <= int(tail) <= length:
            return
        raise _err(key, f"unknown field to sweep ({head} has entries {head}_1..{head}_{length})")
    if name in CONFIG_KEYS:
        raise _err(key, f"unknown field to sweep (name one entry, e.g. {name}_1)")
    raise _err(key, f"unknown field to sweep (expected {known})")


def _variable(name: str, entry: object, grid: bool, n: int) -> Variable:
    key = f"sweep.variables.{name}"
    if not isinstance(entry, Mapping):
        raise ConfigError(f"{key}: must be a table {{dist, min, max}}", field=key)
    _no_unknown(entry, _VAR_KEYS, key)
    dist = entry.get("dist", "uniform")
    if dist not in DISTRIBUTIONS:
        raise ConfigError(
            f"{key}.dist = {dist!r}: expected one of {', '.join(DISTRIBUTIONS)}",
            field=f"{key}.dist",
        )
    points = _int(entry.get("points", n), f"{key}.points", 1)
    if "points" in entry and not grid:
        raise _err(f"{key}.points", "only for method = 'grid'")
    if dist == "normal":
        if grid:
            raise _err(f"{key}.dist", "a normal distribution cannot be sampled on a grid")
        for bad in ("min", "max"):
            if bad in entry:
                raise _err(f"{key}.{bad}", "a normal distribution takes mean and std")
        for req in ("mean", "std"):
            if req not in entry:
                raise _err(f"{key}.{req}", "missing")
        mean = _real(entry["mean"], f"{key}.mean")
        std = _real(entry["std"], f"{key}.std")
        if not std > 0.0:
            raise ConfigError(f"{key}.std = {std!r}: must be > 0", field=f"{key}.std")
        return Variable(name, dist, mean, std, points)
    for bad in ("mean", "std"):
        if bad in entry:
            raise _err(f"{key}.{bad}", f"a {dist} distribution takes min and max")
    for req in ("min", "max"):
        if req not in entry:
            raise _err(f"{key}.{req}", "missing")
    lo = _real(entry["min"], f"{key}.min")
    hi = _real(entry["max"], f"{key}.max")
    if not lo < hi:
        raise ConfigError(
            f"{key}: min = {lo!r} >= max = {hi!r}: the range is empty", field=f"{key}.min"
        )
    if dist == "loguniform" and not lo > 0.0:
        raise ConfigError(
            f"{key}.min = {lo!r}: must be > 0 for a loguniform distribution", field=f"{key}.min"
        )
    return Variable(name, dist, lo, hi, points)


def _check_ranges(doc: Mapping[str, Any], variables: Sequence[Variable], source: str) -> None:
    """Validate the scenario at both ends of every bounded range (errors name the variable)."""
    for var in variables:
        if var.dist == "normal" or var.kind == "x0":
            continue
        for end, value in (("min", var.a), ("max", var.b)):
            try:
                scn = scenario_from_dict(
                    _apply(doc, {var.name: value}), source=f"{source}: sweep.variables"
                )
                if var.kind == "controller":
                    validate_config(scn.controller)
            except ConfigError as err:
                raise ConfigError(
                    f"sweep.variables.{var.name}.{end} = {value!r}: {_tail(str(err))}",
                    field=f"sweep.variables.{var.name}.{end}",
                ) from err


def _tail(message: str) -> str:
    return message.rsplit(": ", 2)[-1] if message.count(": ") >= 1 else message


def _default_block(n_runs: int) -> int:
    return max(1, min(n_runs, max(_MIN_BLOCK, min(_MAX_BLOCK, -(-n_runs // 32)))))


def spec_hash(doc: Mapping[str, Any]) -> str:
    """Hash a sweep document with the fxtc version (16 hex digits).

    Parameters
    ----------
    doc : Mapping
        The parsed document.

    Returns
    -------
    str
        The first 16 hex digits of the SHA-256 of the canonical JSON and the version.
    """
    import fxtc

    text = json.dumps({"doc": doc, "fxtc": fxtc.__version__}, sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def spec_from_dict(doc: Mapping[str, Any], source: str = "<sweep>") -> MonteCarloSpec:
    """Validate a sweep document.

    Parameters
    ----------
    doc : Mapping
        A scenario document with a ``[sweep]`` table (see the module docstring).
    source : str, optional
        Name used in messages (the file name).

    Returns
    -------
    MonteCarloSpec
        The validated sweep.

    Raises
    ------
    fxtc.errors.ConfigError
        For any unknown, missing or invalid key; the one-line message names the key.
    """
    try:
        return _spec_from_dict(doc, source)
    except ConfigError as err:
        msg = str(err)
        if not msg.startswith(source):
            raise ConfigError(f"{source}: {msg}", err.field, err.index, err.value) from err
        raise


def _spec_from_dict(doc: Mapping[str, Any], source: str) -> MonteCarloSpec:
    doc = dict(doc)
    if "sweep" not in doc:
        raise _err("sweep", "missing (a sweep file needs a [sweep] table)")
    sweep = _table(doc["sweep"], "sweep")
    _no_unknown(sweep, _SWEEP_KEYS, "sweep")
    base = scenario_from_dict(_scenario_doc(doc), source=source)
    order = len(base.controller["kb"])
    method = sweep.get("method", "random")
    if method not in METHODS:
        raise ConfigError(
            f"sweep.method = {method!r}: expected one of {', '.join(METHODS)}",
            field="sweep.method",
        )
    grid = method == "grid"
    if "n" not in sweep:
        raise _err("sweep.n", "missing (the number of runs)")
    n = _int(sweep["n"], "sweep.n", 1)
    seed = _int(sweep.get("seed", 0), "sweep.seed", 0)
    x0 = None
    if "x0" in sweep:
        x0 = _x0_domain(_table(sweep["x0"], "sweep.x0"), base.x0, grid, n)
    fault_t = _scenario_doc(doc).get("fault", {})
    ftype = fault_t.get("type", "none") if isinstance(fault_t, Mapping) else "none"
    fault_keys = {
        "none": (),
        "incipient": ("T0", "nu", "gain", "weight", "offset"),
        "abrupt": ("T0", "gain", "weight", "offset"),
        "loss_of_effectiveness": ("T0", "nu", "rho"),
        "bias": ("T0", "nu", "b"),
        "stuck": ("T0", "value"),
    }.get(str(ftype), ())
    raw_vars = _flatten(_table(sweep.get("variables", {}), "sweep.variables"))
    variables = []
    for name, entry in raw_vars.items():
        _check_name(name, order, fault_keys, x0 is not None)
        variables.append(_variable(name, entry, grid, n))
    if x0 is None and not variables:
        raise _err("sweep.variables", "nothing to sweep (give [sweep.x0] or [sweep.variables])")
    _check_ranges(doc, variables, source)
    if grid:
        counts = [x0.points] * len(x0.center) if x0 is not None else []
        counts += [v.points for v in variables]
        n_runs = math.prod(counts)
    else:
        n_runs = n
    if n_runs > MAX_RUNS:
        raise _err("sweep.n", f"{n_runs} runs: at most {MAX_RUNS} in one sweep")
    block_size = _int(sweep.get("block_size", _default_block(n_runs)), "sweep.block_size", 1)
    block_size = min(block_size, n_runs)
    timeout = None
    if "timeout" in sweep:
        timeout = _real(sweep["timeout"], "sweep.timeout")
        if not timeout > 0.0:
            raise ConfigError(f"sweep.timeout = {timeout!r}: must be > 0", field="sweep.timeout")
    coe = sweep.get("continue_on_error", False)
    if not isinstance(coe, bool):
        raise ConfigError(
            f"sweep.continue_on_error = {coe!r}: must be true or false",
            field="sweep.continue_on_error",
        )
    retries = _int(sweep.get("retries", 2), "sweep.retries", 0)
    stop = None
    if "stop_when" in sweep:
        st = _table(sweep["stop_when"], "sweep.stop_when")
        _no_unknown(st, _STOP_KEYS, "sweep.stop_when")
        for req in ("metric", "stderr"):
            if req not in st:
                raise _err(f"sweep.stop_when.{req}", "missing")
        if not isinstance(st["metric"], str):
            raise _err("sweep.stop_when.metric", "must be a column name")
        tol = _real(st["stderr"], "sweep.stop_when.stderr")
        if not tol > 0.0:
            raise _err("sweep.stop_when.stderr", f"{tol!r}: must be > 0")
        stop = StopWhen(
            st["metric"], tol, _int(st.get("min_runs", 30), "sweep.stop_when.min_runs", 2)
        )
    return MonteCarloSpec(
        doc=doc,
        source=source,
        method=method,
        n=n,
        seed=seed,
        x0=x0,
        variables=tuple(variables),
        n_runs=n_runs,
        block_size=block_size,
        timeout=timeout,
        continue_on_error=coe,
        retries=retries,
        stop_when=stop,
        _hash=spec_hash(doc),
    )


def load_spec(path: str | Path) -> MonteCarloSpec:
    """Read and validate a sweep file (TOML or JSON).

    Parameters
    ----------
    path : str or pathlib.Path
        The file.

    Returns
    -------
    MonteCarloSpec
        The validated sweep.

    Raises
    ------
    fxtc.errors.ConfigError
        If the file cannot be read or an entry is invalid (one line naming the file and key).
    """
    return spec_from_dict(read_document(path), source=str(path))
