"""The inputs of :func:`fxtc.simulate_many`, checked before anything is allocated or run.

Every reader names the argument in its message: ``x0``, ``overrides.c1``, ``T0``,
``threads``, ``record_every``, ``memory_limit``, ``client``. Complex numbers are a
:class:`TypeError` (never truncated to their real part). :func:`memory_estimate` is the
bound that :func:`fxtc.simulation.check_memory` compares with the limit; it is computed
from the shapes alone, before ``x0`` is copied.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc import _checks
from fxtc.errors import ConfigError

__all__ = [
    "BASELINE_KINDS",
    "BASELINE_LIST_FIELDS",
    "LIST_FIELDS",
    "SCALAR_FIELDS",
    "check_client",
    "config_of",
    "effort_sample",
    "memory_estimate",
    "per_run",
    "read_overrides",
    "read_x0",
    "x0_view",
]

FloatArray = npt.NDArray[np.float64]

#: Names of the numeric configuration fields that may be overridden per run.
SCALAR_FIELDS = ("alpha", "beta", "b")
LIST_FIELDS = ("kb", "c1", "c2", "c3", "a", "gamma", "r", "tau", "theta0")
#: The same for a baseline configuration (``{"kind": "dsc" | "blf" | "integral", ...}``).
BASELINE_LIST_FIELDS = ("k", "tau", "kb", "c", "ki")
BASELINE_KINDS = ("dsc", "blf", "integral")

#: Largest ``record_every`` (the samples are counted in 64-bit integers).
MAX_RECORD_EVERY = 2**63 - 1

#: Bytes of one run besides its trajectories, measured as the peak resident set size
#: (``tests/test_ensemble_limits.py``): a fixed part and a part per entry of ``x`` and ``z``
#: (controller bank, metrics, NumPy work arrays, the table).
_RUN_FIXED = {"compiled": 600.0, "numpy": 760.0}
_RUN_PER_STATE = {"compiled": 70.0, "numpy": 30.0}
#: Bytes of each worker thread of the NumPy loop beyond the first (stack, allocator arena).
_THREAD_BYTES = 8.0 * 2**20


def config_of(controller: Any) -> dict[str, Any]:
    """Return the configuration dict of a controller or of a configuration mapping."""
    if isinstance(controller, Mapping):
        return dict(controller)
    to_config = getattr(controller, "to_config", None)
    if not callable(to_config):
        raise TypeError("controller must be a fxtc.Controller or a configuration dict")
    cfg = to_config()
    if not isinstance(cfg, dict):
        raise TypeError("controller.to_config() must return a dict")
    return cfg


def _complex(arr: np.ndarray[Any, Any]) -> bool:
    if arr.dtype.kind == "c":
        return True
    if arr.dtype.kind == "O":
        return any(isinstance(v, complex | np.complexfloating) for v in arr.reshape(-1).tolist())
    return False


def x0_view(x0: object) -> np.ndarray[Any, Any]:
    """Return ``x0`` as an array without copying an array (shape and type checked only).

    A broadcast array of 10**9 rows is a view of a few bytes here; its size is checked
    against the memory limit (:func:`memory_estimate`) before :func:`read_x0` copies it.
    """
    if isinstance(x0, np.ndarray):
        arr = x0
    else:
        try:
            arr = np.asarray(x0)
        except (TypeError, ValueError) as err:
            raise ConfigError(
                f"x0: must be an array of numbers of shape (M, n) ({err})", field="x0"
            ) from err
    if _complex(arr):
        raise TypeError(f"x0: expected real numbers, got complex values (dtype {arr.dtype})")
    if arr.ndim != 2:
        raise ConfigError(f"x0: expected shape (M, n), got {arr.shape}", field="x0")
    if arr.shape[0] == 0:
        raise ConfigError("x0: M = 0 runs; at least one is needed", field="x0")
    if arr.dtype.kind not in "biufO":
        raise ConfigError(
            f"x0: must be an array of numbers of shape (M, n), got dtype {arr.dtype}", field="x0"
        )
    return arr


def read_x0(x0: object) -> FloatArray:
    """Return ``x0`` as a contiguous ``(M, n)`` float array of finite numbers (a copy)."""
    view = x0_view(x0)
    try:
        arr = np.array(view, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"x0: must be an array of numbers of shape (M, n) ({err})") from err
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        i, j = (int(v) for v in bad[0])
        v = float(arr[i, j])
        raise ConfigError(f"x0[{i}, {j}] = {_checks.show(v)}: must be finite", field="x0", value=v)
    return arr


def read_overrides(
    overrides: object, cfg: Mapping[str, Any], m: int
) -> tuple[dict[str, FloatArray], dict[str, FloatArray]]:
    """Per-run overrides: flat arrays for the bank and named columns for the table."""
    flat: dict[str, FloatArray] = {}
    columns: dict[str, FloatArray] = {}
    if overrides is None:
        return flat, columns
    if not isinstance(overrides, Mapping):
        raise TypeError(
            "overrides: expected a mapping of field name to per-run values, got "
            f"{type(overrides).__name__}"
        )
    scalars, lists = _fields(cfg)
    for name, values in overrides.items():
        if name in scalars:
            width = 1
        elif name in lists:
            width = _width(cfg, name)
        else:
            raise ConfigError(
                f"overrides.{_name(name)}: not a numeric configuration field "
                f"(one of {', '.join(scalars + lists)})",
                field=str(name),
            )
        raw = values if isinstance(values, np.ndarray) else np.asarray(values, dtype=object)
        if _complex(raw):
            raise TypeError(f"overrides.{name}: expected real numbers, got complex values")
        try:
            arr = np.array(values, dtype=np.float64)
        except (TypeError, ValueError) as err:
            raise ConfigError(f"overrides.{name}: must be numbers ({err})", field=name) from err
        expected = (m,) if width == 1 and name in scalars else (m, width)
        if arr.shape == (m,) and name in lists and width == 1:
            arr = arr.reshape(m, 1)
        if arr.shape != expected:
            raise ConfigError(
                f"overrides.{name}: expected shape {expected}, got {arr.shape}", field=name
            )
        flat[name] = np.ascontiguousarray(arr.reshape(-1))
        if arr.ndim == 1:
            columns[name] = arr
        else:
            for j in range(width):
                columns[f"{name}_{j + 1}"] = arr[:, j]
    return flat, columns


def _name(name: object) -> str:
    return name if isinstance(name, str) and len(name) <= 40 else _checks.show(name)


def _fields(cfg: Mapping[str, Any]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Return the scalar and list fields of `cfg` (the law or a baseline) to override."""
    if cfg.get("kind") in BASELINE_KINDS:
        return (), BASELINE_LIST_FIELDS
    return SCALAR_FIELDS, LIST_FIELDS


def _width(cfg: Mapping[str, Any], name: str) -> int:
    """Return the values per run of the list field `name` (a baseline's may be absent)."""
    value = cfg.get(name)
    if value is None and cfg.get("kind") in BASELINE_KINDS:
        k = cfg.get("k")
        n = len(k) if isinstance(k, Sequence) else 0
        return n - 1 if name == "tau" else n
    return len(value) if isinstance(value, Sequence) else 0


def widths(cfg: Mapping[str, Any], names: Sequence[str]) -> dict[str, int]:
    """Return the values per run of each overridden field."""
    return {k: (1 if k in SCALAR_FIELDS else _width(cfg, k)) for k in names}


def effort_sample(effort_from: object, dt: float) -> int:
    """Return the first sample ``k`` with ``k dt >= effort_from`` (to a relative 1e-9).

    Parameters
    ----------
    effort_from : float
        Start of the window of ``tv_u`` and ``rms_u`` [s], ``>= 0``.
    dt : float
        The sampling period [s].

    Returns
    -------
    int
        The first sample of the window.
    """
    value = _checks.finite(effort_from, "effort_from")
    if not value >= 0.0:
        raise _checks.fail("effort_from", value, "must be >= 0")
    return max(0, math.ceil(value / dt - 1e-9))


def per_run(value: object, m: int, name: str) -> FloatArray:
    """Return a number or an ``(m,)`` array of numbers as ``(m,)`` floats (NaN refused)."""
    raw = value if isinstance(value, np.ndarray) else np.asarray(value, dtype=object)
    if _complex(raw):
        raise TypeError(f"{name}: expected real numbers, got complex values")
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(
            f"{name} = {_checks.show(value)}: expected a number or an array of shape ({m},)",
            field=name,
        ) from None
    if arr.ndim == 0:
        arr = np.full(m, float(arr))
    elif arr.shape != (m,):
        raise ConfigError(f"{name}: expected a number or shape ({m},), got {arr.shape}", field=name)
    if np.isnan(arr).any():
        raise ConfigError(f"{name}: must not be NaN", field=name)
    return arr


def check_client(client: object) -> None:
    """Refuse a ``client`` that is not a dask ``distributed.Client`` (nothing is sent)."""
    if client is None:
        return
    if not callable(getattr(client, "map", None)):
        raise TypeError(
            f"client: expected a distributed.Client, got {type(client).__name__} "
            "(None runs on local threads)"
        )


def record_every_of(value: object) -> int:
    """Return ``record_every`` checked (an integer in ``0 .. 2**63 - 1``)."""
    return _checks.integer(value, "record_every", minimum=0, maximum=MAX_RECORD_EVERY)


def memory_estimate(
    m: int,
    nx: int,
    n: int,
    steps: int,
    record_every: int,
    compiled: bool,
    x0_bytes: int,
    threads: int = 1,
) -> float:
    """Return the bytes a local :func:`fxtc.simulate_many` call needs at its peak.

    Parameters
    ----------
    m : int
        Runs.
    nx : int
        State dimension.
    n : int
        Controller order.
    steps : int
        Sampling periods ``t_end / dt``.
    record_every : int
        Recording stride (0: metrics only).
    compiled : bool
        The compiled loop (else the NumPy loop).
    x0_bytes : int
        Bytes of the float copy of ``x0`` the call makes (0 if it is already one).
    threads : int, optional
        Worker threads of the NumPy loop (the compiled loop has no block threads).

    Returns
    -------
    float
        The estimate: the per-run part (measured), the trajectories (``8 (n_x + 1 + n)``
        bytes per run and recorded sample, allocated once), the threads and the copy of
        ``x0``.
    """
    kind = "compiled" if compiled else "numpy"
    per_run_bytes = _RUN_FIXED[kind] + _RUN_PER_STATE[kind] * (nx + n)
    records = 0.0
    if record_every:
        k = steps // record_every + 1
        records = float(m) * float(k) * (nx + 1 + max(n, 1)) * 8.0
    extra = 0.0 if compiled else _THREAD_BYTES * (threads - 1)
    return float(m) * per_run_bytes + records + extra + float(x0_bytes)
