"""One block of a sweep: its rows of the design, run through :func:`fxtc.simulate_many`.

:func:`run_block` rebuilds the plant and the controller from the sweep (on a cluster, inside
the worker) and calls :func:`fxtc.simulate_many` once. With a ``timeout`` the reference is
wrapped in a check of the clock, so a block that runs too long stops within one sample.
"""

from __future__ import annotations

import copy
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd  # type: ignore[import-untyped, unused-ignore]

from fxtc import faults as F
from fxtc.case import USER
from fxtc.ensemble import METRIC_COLUMNS, _simulate_block
from fxtc.errors import ConfigError, FxtcError
from fxtc.montecarlo.spec import MonteCarloSpec
from fxtc.montecarlo.variables import parse_name

__all__ = [
    "METRIC_COLUMNS",
    "BlockFailure",
    "BlockTimeout",
    "block_rows",
    "block_schema",
    "normalize_table",
    "run_block",
]


class BlockTimeout(FxtcError, TimeoutError):
    """A block ran longer than the sweep's ``timeout``."""


@dataclass(frozen=True)
class BlockFailure:
    """The outcome of a block that did not finish.

    Parameters
    ----------
    block : int
        Block index.
    message : str
        Why (one line).
    """

    block: int
    message: str


def normalize_table(table: pd.DataFrame) -> pd.DataFrame:
    """Give a block's table the dtypes it has in memory, whether fresh or read from Parquet.

    Parameters
    ----------
    table : pandas.DataFrame
        A block's runs.

    Returns
    -------
    pandas.DataFrame
        The same table with ``violation`` as objects (``None`` or the error's text).
    """
    if "violation" in table.columns:
        v = table["violation"].astype(object)
        table["violation"] = v.where(v.notna(), None)
    return table


#: Kind of each column of a block that is not a float: ``run``, ``seed`` and the
#: engine's non-numeric metrics (``violation`` is text or missing).
_KINDS = {
    "run": "integer",
    "seed": "integer",
    "violation": "text",
    "violation_stage": "integer",
    "violation_k": "integer",
    "finite": "boolean",
}


def block_schema(spec: MonteCarloSpec) -> dict[str, str]:
    """Return the columns of a block of the sweep and the kind of each one.

    Parameters
    ----------
    spec : MonteCarloSpec
        The sweep.

    Returns
    -------
    dict
        Column name -> ``"integer"``, ``"float"``, ``"boolean"`` or ``"text"``, in the
        order of :func:`run_block`'s table: ``run``, ``seed``, the design columns the
        engine does not report, ``x0_1..x0_n``, the override columns, then
        :data:`METRIC_COLUMNS`.
    """
    base = spec.scenario()
    cfg = base.controller_config()
    engine = [f"x0_{j + 1}" for j in range(len(base.x0))]
    engine += [c for _, c in _override_columns(spec, cfg)]
    names = ["run", "seed"]
    names += [c for c in spec.columns if c not in engine and c not in METRIC_COLUMNS]
    names += engine + list(METRIC_COLUMNS)
    return {n: _KINDS.get(n, "float") for n in names}


def block_rows(spec: MonteCarloSpec, design: Any, block: int) -> pd.DataFrame:
    """Return the design rows of one block.

    Parameters
    ----------
    spec : MonteCarloSpec
        The sweep.
    design : pandas.DataFrame or fxtc.montecarlo.design.Design
        Output of :func:`fxtc.montecarlo.sample_design`, or the lazy design that builds
        the block's rows only.
    block : int
        Block index.

    Returns
    -------
    pandas.DataFrame
        The rows of runs ``block_range(block)``, index reset.
    """
    if not isinstance(design, pd.DataFrame):
        rows: pd.DataFrame = design.rows(block)
        return rows
    start, stop = spec.block_range(block)
    return design.iloc[start:stop].reset_index(drop=True)


def _override_columns(spec: MonteCarloSpec, base: Mapping[str, Any]) -> list[tuple[str, str]]:
    """(field, column) of every overridden controller entry, in config order."""
    fields: list[str] = []
    for var in spec.variables:
        if var.kind != "controller":
            continue
        head = parse_name(var.name)[1]
        if head not in fields:
            fields.append(head)
    out: list[tuple[str, str]] = []
    for f in fields:
        value = base[f]
        if isinstance(value, list | tuple):
            out += [(f, f"{f}_{j + 1}") for j in range(len(value))]
        else:
            out.append((f, f))
    return out


def _overrides(
    spec: MonteCarloSpec, rows: pd.DataFrame, base: Mapping[str, Any]
) -> dict[str, np.ndarray]:
    m = len(rows)
    out: dict[str, np.ndarray] = {}
    for f, _ in _override_columns(spec, base):
        if f in out:
            continue
        value = base[f]
        if isinstance(value, list | tuple):
            arr = np.tile(np.asarray(value, dtype=np.float64), (m, 1))
            for j in range(arr.shape[1]):
                col = f"{f}_{j + 1}"
                if col in rows.columns:
                    arr[:, j] = rows[col].to_numpy(dtype=np.float64)
        else:
            arr = np.full(m, float(value))
            if f in rows.columns:
                arr = rows[f].to_numpy(dtype=np.float64).copy()
        out[f] = arr
    return out


class _Cancelled(Exception):
    """The block was cancelled (Ctrl-C or an early stop while it ran)."""


class _Guard:
    """A reference that stops the block once its time is up or it is cancelled.

    The engine calls the reference once per sample; an error there stops every run of the
    block at once, which is how a block that runs too long, or is no longer wanted, is cut
    short. Every ``every`` calls it also reports ``amount`` runs of progress.
    """

    __slots__ = ("amount", "calls", "cancel", "deadline", "every", "reference", "tick")

    def __init__(
        self,
        reference: Callable[[float], Any],
        deadline: float | None,
        cancel: threading.Event | None,
        tick: Callable[[float], None] | None = None,
        every: int = 1,
        amount: float = 0.0,
    ) -> None:
        self.reference = reference
        self.deadline = deadline
        self.cancel = cancel
        self.tick = tick
        self.every = max(1, every)
        self.amount = amount
        self.calls = 0

    def __call__(self, t: float) -> Any:
        if self.cancel is not None and self.cancel.is_set():
            raise _Cancelled("cancelled")
        if self.deadline is not None and time.monotonic() > self.deadline:
            raise BlockTimeout("timeout")
        if self.tick is not None:
            self.calls += 1
            if self.calls % self.every == 0:
                self.tick(self.amount)
        return self.reference(t)


def _array_fault(fault: Any, params: Mapping[str, np.ndarray]) -> Any:
    """Rebuild a fault of :mod:`fxtc.faults` with per-run parameters (arrays of shape (M,))."""

    def profile(p: Any) -> Any:
        t0 = params.get("T0", p.T0)
        if isinstance(p, F.Incipient):
            return F.Incipient(t0, params.get("nu", p.nu))
        return F.Abrupt(t0)

    if isinstance(fault, F.AdditiveFault):
        chi = fault.chi
        if isinstance(chi, F.PaperChi):
            chi = F.PaperChi(
                params.get("gain", chi.gain),
                params.get("weight", chi.weight),
                params.get("offset", chi.offset),
            )
        return F.AdditiveFault(profile(fault.profile), chi)
    if isinstance(fault, F.LossOfEffectiveness):
        return F.LossOfEffectiveness(profile(fault.profile), params.get("rho", fault.rho))
    if isinstance(fault, F.Bias):
        return F.Bias(profile(fault.profile), params.get("b", fault.b))
    if isinstance(fault, F.Stuck):
        return F.Stuck(params.get("T0", fault.T0), params.get("value", fault.value))
    raise TypeError(f"cannot sweep the parameters of {fault!r}")


def _user_plant(
    spec: MonteCarloSpec, base: Any, rows: pd.DataFrame, fault_params: Mapping[str, np.ndarray]
) -> Any:
    """Build a user plant whose swept ``plant.<name>`` attributes hold the block's values.

    Each is a per-run attribute the plant declares (checked by the sweep file's reader), so
    :func:`fxtc.simulate_many` gives every block of its runs their rows.
    """
    plant = base.make_user_plant()
    swept = {v.name[6:]: rows[v.name].to_numpy(dtype=np.float64) for v in spec.variables
             if v.kind == "plant"}  # fmt: skip
    if swept:
        plant = copy.copy(plant)
        for name, values in swept.items():
            object.__setattr__(plant, name, values)
    fault = base.make_fault()
    if fault is not None and fault_params:
        fault = _array_fault(fault, fault_params)
    return plant if fault is None else F.with_fault(plant, fault)


def run_block(
    spec: MonteCarloSpec,
    rows: pd.DataFrame,
    *,
    block: int = 0,
    threads: int | None = None,
    cancel: threading.Event | None = None,
    on_progress: Callable[[float], None] | None = None,
) -> pd.DataFrame:
    """Run the runs of one block through :func:`fxtc.simulate_many` (without its warning).

    Parameters
    ----------
    spec : MonteCarloSpec
        The sweep (plant, controller, fault, reference and horizon are rebuilt from it).
    rows : pandas.DataFrame
        The block's rows of the design (``run``, ``seed`` and the design columns).
    block : int, optional
        Block index (for messages).
    threads : int or None, optional
        Threads of the engine (default: its own default).
    cancel : threading.Event, optional
        Setting it stops the block at its next sample (only with a ``timeout``, see the
        module docstring).
    on_progress : callable, optional
        ``on_progress(runs)`` about a hundred times per block, with the fraction of the
        block's runs advanced since the last call (only with a ``timeout``).

    Returns
    -------
    pandas.DataFrame
        One row per run, in the order of ``rows`` (the columns of
        :attr:`fxtc.montecarlo.SweepResult.table`). A run whose draw of a ``normal``
        variable is out of range for its field (a negative gain, say) is refused, not
        run: its row keeps the drawn values, has no metrics (NaN), ``finite = False`` and
        ``violation = "refused: <variable> = <value>: <reason>"``; the other runs of the
        block run as usual.

    Raises
    ------
    BlockTimeout
        If the block exceeds ``spec.timeout``.
    KeyboardInterrupt
        On Ctrl-C or when ``cancel`` is set (the block's partial runs are dropped).
    """
    rows = rows.reset_index(drop=True)
    try:
        return _run_rows(spec, rows, block, threads, cancel, on_progress)
    except (ConfigError, ValueError, TypeError):
        refused = _refusals(spec, rows)
        if not refused:
            raise
    keep = ~rows.index.isin(list(refused))
    parts = [_refused_rows(spec, rows.loc[list(refused)], refused)]
    if keep.any():
        good = rows[keep].reset_index(drop=True)
        parts.insert(0, _run_rows(spec, good, block, threads, cancel, on_progress))
    table = pd.concat([p.astype(parts[0].dtypes.to_dict()) for p in parts], ignore_index=True)
    table = table.sort_values("run", kind="stable").reset_index(drop=True)
    return normalize_table(table)


def _refusals(spec: MonteCarloSpec, rows: pd.DataFrame) -> dict[int, str]:
    """Row -> reason of the runs whose drawn values of a normal variable are out of range."""
    normal = [v.name for v in spec.variables if v.dist == "normal"]
    out: dict[int, str] = {}
    for i in range(len(rows)) if normal else ():
        values = {name: float(rows[name].iloc[i]) for name in normal}
        try:
            spec.scenario_for(values).make_controller()
        except (ConfigError, ValueError, TypeError) as err:
            shown = ", ".join(f"{k} = {v!r}" for k, v in values.items())
            reason = str(err).rsplit(": ", 1)[-1]
            out[i] = f"refused: {shown}: {reason}"[:300]
    return out


def _refused_rows(
    spec: MonteCarloSpec, rows: pd.DataFrame, refused: Mapping[int, str]
) -> pd.DataFrame:
    """Return the table rows of refused runs: the design's values, no metric, the reason."""
    base = spec.scenario()
    cfg = base.controller_config()
    rows = rows.reset_index(drop=True)
    m = len(rows)
    data: dict[str, Any] = {}
    x0 = _x0(base, rows)
    overrides = _overrides(spec, rows, cfg)
    for name, kind in block_schema(spec).items():
        if name in rows.columns:
            data[name] = rows[name].to_numpy()
        elif name.startswith("x0_") and name[3:].isdigit():
            data[name] = x0[:, int(name[3:]) - 1]
        elif kind == "float":
            data[name] = np.full(m, np.nan)
        elif kind == "integer":
            data[name] = pd.array([None] * m, dtype="Int64")
        elif kind == "boolean":
            data[name] = np.zeros(m, dtype=bool)
        else:
            data[name] = [None] * m
    for f, arr in overrides.items():
        if arr.ndim == 1:
            data[f] = arr
        else:
            for j in range(arr.shape[1]):
                data[f"{f}_{j + 1}"] = arr[:, j]
    data["violation"] = list(refused.values())
    return pd.DataFrame(data)


def _x0(base: Any, rows: pd.DataFrame) -> np.ndarray:
    x0 = np.tile(np.asarray(base.x0, dtype=np.float64), (len(rows), 1))
    for j in range(x0.shape[1]):
        col = f"x0_{j + 1}"
        if col in rows.columns:
            x0[:, j] = rows[col].to_numpy(dtype=np.float64)
    return x0


def _run_rows(
    spec: MonteCarloSpec,
    rows: pd.DataFrame,
    block: int,
    threads: int | None,
    cancel: threading.Event | None,
    on_progress: Callable[[float], None] | None,
) -> pd.DataFrame:
    base = spec.scenario()
    m = len(rows)
    x0 = _x0(base, rows)
    cfg = base.controller_config()
    overrides = _overrides(spec, rows, cfg)
    fault_params = {
        v.name[6:]: rows[v.name].to_numpy(dtype=np.float64)
        for v in spec.variables
        if v.kind == "fault"
    }
    T0: Any = base.T0
    if base.example == USER:
        plant = _user_plant(spec, base, rows, fault_params)
        T0 = fault_params.get("T0", T0)
    else:
        plant = base.make_plant()
    if fault_params and base.example != USER:
        plant = copy.copy(plant)
        plant.fault = _array_fault(plant.fault, fault_params)
        T0 = fault_params.get("T0", T0)
    reference: Callable[[float], Any] = base.make_reference()
    if spec.timeout is not None:
        deadline = time.monotonic() + spec.timeout
        samples = round(base.t_end / base.dt) + 1
        every = max(1, samples // 100)
        reference = _Guard(reference, deadline, cancel, on_progress, every, m * every / samples)
    # The sweep warns once of runs failing alike over all its blocks, not once per block.
    result = _simulate_block(
        plant=plant,
        controller=cfg,
        x0=x0,
        t_end=base.t_end,
        dt=base.dt,
        reference=reference,
        T0=T0,
        overrides=overrides or None,
        threads=threads,
        progress=False,
        substeps=base.substeps,
    )
    if not result.complete:
        raise KeyboardInterrupt
    metrics = result.metrics
    if isinstance(reference, _Guard):
        text = metrics["violation"].astype(str)
        if text.str.contains("_Cancelled", regex=False).any():
            raise KeyboardInterrupt
        if text.str.contains("BlockTimeout", regex=False).any():
            raise BlockTimeout(f"block {block} ran longer than the timeout of {spec.timeout:g} s")
    metrics = metrics.copy()
    metrics["run"] = rows["run"].to_numpy(dtype=np.int64)
    extra = [c for c in spec.columns if c not in metrics.columns]
    head = pd.DataFrame({"run": rows["run"].to_numpy(dtype=np.int64)})
    head["seed"] = rows["seed"].to_numpy(dtype=np.int64)
    for c in extra:
        head[c] = rows[c].to_numpy(dtype=np.float64)
    table = pd.concat([head, metrics.drop(columns=["run"]).reset_index(drop=True)], axis=1)
    return normalize_table(table)
