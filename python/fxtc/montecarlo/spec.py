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
* ``plant.<name>`` - a parameter of a user plant (``plant.class``, with ``allow_code``): a
  keyword of its class that it stores under that name and declares in ``per_run``, so
  each block runs with one value per run (``docs/own_plant.md``).

Distributions: ``uniform`` and ``loguniform`` (``min < max``; ``min > 0`` for the latter) and
``normal`` (``mean``, ``std > 0``; not on a grid). On a grid a variable may give its own
``points``. Every error names the key, for example ``sweep.x0.radius = -1: must be > 0``.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fxtc import _checks
from fxtc._arguments import declared
from fxtc._fxtc import __version__
from fxtc.case import USER, Case
from fxtc.config import read_document, validate_config
from fxtc.ensemble import METRIC_COLUMNS
from fxtc.errors import ConfigError
from fxtc.montecarlo.variables import (
    DISTRIBUTIONS,
    StopWhen,
    Variable,
    X0Domain,
    check_name,
    flatten,
    key_error,
    no_unknown,
    parse_name,
    read_int,
    read_real,
    read_table,
    read_variable,
    read_x0_domain,
)
from fxtc.scenario import scenario_from_dict
from fxtc.simulation import sample_count

__all__ = [
    "DISTRIBUTIONS",
    "MAX_RETRIES",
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
#: Largest number of runs of one sweep (checked before anything is allocated).
MAX_RUNS = 10_000_000
#: Largest ``retries`` of a block on a cluster.
MAX_RETRIES = 100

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
_STOP_KEYS = ("metric", "stderr", "min_runs")
#: Default block size bounds (runs).
_MIN_BLOCK = 256
_MAX_BLOCK = 4096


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
    allow_code : bool
        Whether the file may name code to import (a ``python`` reference; see
        :func:`fxtc.scenario.scenario_from_dict`). The consent travels with the spec to
        the threads and dask workers that rebuild the scenario; without it nothing named
        by the file is imported anywhere.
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
    allow_code: bool = False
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

    def scenario(self) -> Case:
        """Build the base scenario (no variable applied).

        Returns
        -------
        fxtc.case.Case
            Plant, controller configuration, reference, ``x0``, ``dt``, ``t_end``.
        """
        return scenario_from_dict(
            _scenario_doc(self.doc), source=self.source, allow_code=self.allow_code
        )

    def scenario_for(self, values: Mapping[str, float]) -> Case:
        """Build the scenario of one run.

        Parameters
        ----------
        values : Mapping
            Column name -> value of the run (a subset of :attr:`columns`).

        Returns
        -------
        fxtc.case.Case
            The base scenario with the values applied.
        """
        return scenario_from_dict(
            _apply(self.doc, values, self.allow_code),
            source=self.source,
            allow_code=self.allow_code,
        )


def _scenario_doc(doc: Mapping[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in doc.items() if k != "sweep"}


def _apply(
    doc: Mapping[str, Any], values: Mapping[str, float], allow_code: bool = False
) -> dict[str, Any]:
    """Return a scenario document with the run's values substituted."""
    out = copy.deepcopy(_scenario_doc(doc))
    base: dict[str, Any] | None = None
    for name, value in values.items():
        v = float(value)
        kind, field_, idx = parse_name(name)
        if kind in ("fault", "plant"):
            out.setdefault(kind, {})[field_] = v
        elif kind == "x0" and idx is not None:
            plant = out.setdefault("plant", {})
            if "x0" not in plant:
                if base is None:
                    base = _base_scenario(doc, allow_code)
                plant["x0"] = list(base["x0"])
            plant["x0"] = list(plant["x0"])
            plant["x0"][idx] = v
        elif kind == "controller":
            ctrl = out.setdefault("controller", {})
            if idx is None:
                ctrl[field_] = v
            else:
                if field_ not in ctrl:
                    if base is None:
                        base = _base_scenario(doc, allow_code)
                    ctrl[field_] = list(base["controller"][field_])
                ctrl[field_] = list(ctrl[field_])
                ctrl[field_][idx] = v
        else:
            raise ConfigError(f"sweep.variables.{name}: unknown field to sweep", field=name)
    return out


def _base_scenario(doc: Mapping[str, Any], allow_code: bool) -> dict[str, Any]:
    scn = scenario_from_dict(_scenario_doc(doc), allow_code=allow_code)
    return {"x0": list(scn.x0), "controller": scn.controller_config()}


def _check_ranges(
    doc: Mapping[str, Any], variables: Sequence[Variable], source: str, allow_code: bool
) -> None:
    """Validate the scenario at both ends of every bounded range (errors name the variable)."""
    for var in variables:
        if var.dist == "normal" or var.kind == "x0":
            continue
        for end, value in (("min", var.a), ("max", var.b)):
            try:
                scn = scenario_from_dict(
                    _apply(doc, {var.name: value}, allow_code),
                    source=f"{source}: sweep.variables",
                    allow_code=allow_code,
                )
                if var.kind == "controller":
                    validate_config(scn.controller_config())
            except ConfigError as err:
                raise ConfigError(
                    f"sweep.variables.{var.name}.{end} = {value!r}: {_tail(str(err))}",
                    field=f"sweep.variables.{var.name}.{end}",
                ) from err


def _tail(message: str) -> str:
    return message.rsplit(": ", 2)[-1] if message.count(": ") >= 1 else message


def _stop_metrics(x0: Sequence[float], variables: Sequence[Variable]) -> tuple[str, ...]:
    """Return the numeric columns of the table that ``stop_when.metric`` may name."""
    numeric = [c for c in METRIC_COLUMNS if c not in ("violation", "finite")]
    states = [f"x0_{i + 1}" for i in range(len(x0))]
    return (*numeric, *states, *(v.name for v in variables if v.name not in states))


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
    text = json.dumps({"doc": doc, "fxtc": __version__}, sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def spec_from_dict(
    doc: Mapping[str, Any], source: str = "<sweep>", *, allow_code: bool = False
) -> MonteCarloSpec:
    """Validate a sweep document.

    Parameters
    ----------
    doc : Mapping
        A scenario document with a ``[sweep]`` table (see the module docstring).
    source : str, optional
        Name used in messages (the file name).
    allow_code : bool, optional
        Let the document name code to import (a ``python`` reference; default ``False``:
        refused with a ``ConfigError`` naming the field, before anything is imported).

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
        return _spec_from_dict(doc, source, allow_code)
    except ConfigError as err:
        msg = str(err)
        if not msg.startswith(source):
            raise ConfigError(f"{source}: {msg}", err.field, err.index, err.value) from err
        raise


def _spec_from_dict(doc: Mapping[str, Any], source: str, allow_code: bool) -> MonteCarloSpec:
    doc = dict(doc)
    if "sweep" not in doc:
        raise key_error("sweep", "missing (a sweep file needs a [sweep] table)")
    sweep = read_table(doc["sweep"], "sweep")
    no_unknown(sweep, _SWEEP_KEYS, "sweep")
    base = scenario_from_dict(_scenario_doc(doc), source=source, allow_code=allow_code)
    order = len(base.controller_config()["kb"])
    method = sweep.get("method", "random")
    if method not in METHODS:
        raise ConfigError(
            f"sweep.method = {method!r}: expected one of {', '.join(METHODS)}",
            field="sweep.method",
        )
    grid = method == "grid"
    if "n" not in sweep:
        raise key_error("sweep.n", "missing (the number of runs)")
    n = read_int(sweep["n"], "sweep.n", 1)
    seed = read_int(sweep.get("seed", 0), "sweep.seed", 0)
    x0 = None
    if "x0" in sweep:
        x0 = read_x0_domain(read_table(sweep["x0"], "sweep.x0"), base.x0, grid, n)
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
    raw_vars = flatten(read_table(sweep.get("variables", {}), "sweep.variables"))
    plant_keys = declared(base.make_user_plant()) if base.example == USER else None
    variables = []
    for name, entry in raw_vars.items():
        check_name(name, order, fault_keys, x0 is not None, plant_keys)
        variables.append(read_variable(name, entry, grid, n))
    if x0 is None and not variables:
        raise key_error(
            "sweep.variables", "nothing to sweep (give [sweep.x0] or [sweep.variables])"
        )
    _check_ranges(doc, variables, source, allow_code)
    if grid:
        counts = [x0.points] * len(x0.center) if x0 is not None else []
        counts += [v.points for v in variables]
        n_runs = math.prod(counts)
    else:
        n_runs = n
    if n_runs > MAX_RUNS:
        raise key_error("sweep.n", f"{n_runs} runs: at most {MAX_RUNS} in one sweep")
    block_size = read_int(sweep.get("block_size", _default_block(n_runs)), "sweep.block_size", 1)
    block_size = min(block_size, n_runs)
    timeout = None
    if "timeout" in sweep:
        timeout = read_real(sweep["timeout"], "sweep.timeout")
        if not timeout > 0.0:
            raise ConfigError(f"sweep.timeout = {timeout!r}: must be > 0", field="sweep.timeout")
    coe = sweep.get("continue_on_error", False)
    if not isinstance(coe, bool):
        raise ConfigError(
            f"sweep.continue_on_error = {coe!r}: must be true or false",
            field="sweep.continue_on_error",
        )
    retries = read_int(sweep.get("retries", 2), "sweep.retries", 0)
    if retries > MAX_RETRIES:
        raise key_error("sweep.retries", f"{retries}: must be <= {MAX_RETRIES}")
    try:
        sample_count(base.t_end, base.dt, base.substeps)
    except ConfigError as err:
        raise key_error("simulation.t_end", str(err)) from None
    stop = None
    if "stop_when" in sweep:
        st = read_table(sweep["stop_when"], "sweep.stop_when")
        no_unknown(st, _STOP_KEYS, "sweep.stop_when")
        for req in ("metric", "stderr"):
            if req not in st:
                raise key_error(f"sweep.stop_when.{req}", "missing")
        metrics = _stop_metrics(base.x0, variables)
        if not isinstance(st["metric"], str) or st["metric"] not in metrics:
            raise ConfigError(
                f"sweep.stop_when.metric = {_checks.show(st['metric'])}: not a numeric column "
                f"of the table (e.g. {', '.join(m for m in metrics if m.startswith('t_c_'))}, "
                "max_abs_z1)",
                field="sweep.stop_when.metric",
            )
        tol = read_real(st["stderr"], "sweep.stop_when.stderr")
        if not tol > 0.0:
            raise key_error("sweep.stop_when.stderr", f"{tol!r}: must be > 0")
        stop = StopWhen(
            st["metric"], tol, read_int(st.get("min_runs", 30), "sweep.stop_when.min_runs", 2)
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
        allow_code=allow_code,
        _hash=spec_hash(doc),
    )


def load_spec(path: str | Path, *, allow_code: bool = False) -> MonteCarloSpec:
    """Read and validate a sweep file (TOML or JSON).

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    allow_code : bool, optional
        Let the file name code to import (``fxtc montecarlo --allow-code``; see
        :func:`spec_from_dict`).

    Returns
    -------
    MonteCarloSpec
        The validated sweep, as :func:`spec_from_dict` returns it for the file's document.

    Raises
    ------
    fxtc.errors.ConfigError
        If the file cannot be read or an entry is invalid (one line naming the file and key).
    """
    return spec_from_dict(read_document(path), source=str(path), allow_code=allow_code)
