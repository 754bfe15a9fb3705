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
from fxtc.ensemble import METRIC_COLUMNS, simulate_many
from fxtc.errors import FxtcError
from fxtc.montecarlo.spec import MonteCarloSpec

__all__ = [
    "METRIC_COLUMNS",
    "BlockFailure",
    "BlockTimeout",
    "block_rows",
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


def block_rows(spec: MonteCarloSpec, design: pd.DataFrame, block: int) -> pd.DataFrame:
    """Return the design rows of one block.

    Parameters
    ----------
    spec : MonteCarloSpec
        The sweep.
    design : pandas.DataFrame
        Output of :func:`fxtc.montecarlo.sample_design`.
    block : int
        Block index.

    Returns
    -------
    pandas.DataFrame
        The rows of runs ``block_range(block)``, index reset.
    """
    start, stop = spec.block_range(block)
    return design.iloc[start:stop].reset_index(drop=True)


def _override_columns(spec: MonteCarloSpec, base: Mapping[str, Any]) -> list[tuple[str, str]]:
    """(field, column) of every overridden controller entry, in config order."""
    fields: list[str] = []
    for var in spec.variables:
        if var.kind != "controller":
            continue
        head = var.name if var.name in ("alpha", "beta", "b") else var.name.rpartition("_")[0]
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


def run_block(
    spec: MonteCarloSpec,
    rows: pd.DataFrame,
    *,
    block: int = 0,
    threads: int | None = None,
    cancel: threading.Event | None = None,
    on_progress: Callable[[float], None] | None = None,
) -> pd.DataFrame:
    """Run the runs of one block through :func:`fxtc.simulate_many`.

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
        :attr:`fxtc.montecarlo.SweepResult.table`).

    Raises
    ------
    BlockTimeout
        If the block exceeds ``spec.timeout``.
    KeyboardInterrupt
        On Ctrl-C or when ``cancel`` is set (the block's partial runs are dropped).
    """
    base = spec.scenario()
    m = len(rows)
    x0 = np.tile(np.asarray(base.x0, dtype=np.float64), (m, 1))
    for j in range(x0.shape[1]):
        col = f"x0_{j + 1}"
        if col in rows.columns:
            x0[:, j] = rows[col].to_numpy(dtype=np.float64)
    cfg = base.controller_config()
    overrides = _overrides(spec, rows, cfg)
    fault_params = {
        v.name[6:]: rows[v.name].to_numpy(dtype=np.float64)
        for v in spec.variables
        if v.kind == "fault"
    }
    plant = base.make_plant()
    T0: Any = base.T0
    if fault_params:
        plant = copy.copy(plant)
        plant.fault = _array_fault(plant.fault, fault_params)
        T0 = fault_params.get("T0", T0)
    reference: Callable[[float], Any] = base.make_reference()
    if spec.timeout is not None:
        deadline = time.monotonic() + spec.timeout
        samples = round(base.t_end / base.dt) + 1
        every = max(1, samples // 100)
        reference = _Guard(reference, deadline, cancel, on_progress, every, m * every / samples)
    result = simulate_many(
        plant,
        cfg,
        x0,
        base.t_end,
        base.dt,
        reference,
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
