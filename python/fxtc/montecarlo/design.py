"""The design of a sweep: which values each run gets.

Each run has a global index ``i`` (its row in the table) and a seed
:func:`run_seed` ``(i, root)`` derived from ``SeedSequence([i, root])``. The seed is stored in
the table; it never depends on a thread, a block or a worker, so any split of the work gives
the same table.

* ``random``: run ``i`` draws its unit coordinates from ``numpy.random.default_rng(seed_i)``,
  so its values depend only on ``(i, root)`` (a longer sweep extends a shorter one).
* ``lhs`` and ``sobol``: one joint design of all runs from the root seed
  (:class:`scipy.stats.qmc.LatinHypercube`, scrambled :class:`scipy.stats.qmc.Sobol` through
  ``random_base2``; an ``n`` that is not a power of 2 keeps the first ``n`` points of the next
  power of 2, with a warning, since the balance properties need a power of 2).
* ``grid``: the Cartesian product of evenly spaced points (geometrically spaced for
  ``loguniform``), the last variable varying fastest.

Unit coordinates ``u`` in ``[0, 1)`` map to values by the inverse distribution function:
``uniform`` ``min + u (max - min)``, ``loguniform`` its logarithmic analogue, ``normal``
``mean + std Phi^-1(u)``; a box ``center + (2u - 1) half_width``; a ball (``n + 1``
coordinates) a Gaussian direction ``Phi^-1(u_1..n)`` normalised, times ``radius u_{n+1}^(1/n)``,
which is uniform in the ball.
"""

from __future__ import annotations

import inspect
import warnings
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd  # type: ignore[import-untyped, unused-ignore]

from fxtc.errors import FxtcWarning
from fxtc.montecarlo.spec import MonteCarloSpec, Variable

__all__ = ["Design", "run_seed", "run_seeds", "sample_design", "unit_design"]

FloatArray = npt.NDArray[np.float64]
_TINY = 1e-12
_MASK63 = (1 << 63) - 1


def run_seed(run_index: int, root_seed: int) -> int:
    """Seed of one run, from its global index and the root seed.

    Parameters
    ----------
    run_index : int
        Global run index ``>= 0``.
    root_seed : int
        Root seed of the sweep ``>= 0``.

    Returns
    -------
    int
        A 63-bit integer from ``SeedSequence([run_index, root_seed])``;
        ``numpy.random.default_rng(seed)`` is the run's generator.
    """
    state = np.random.SeedSequence([int(run_index), int(root_seed)]).generate_state(2, np.uint32)
    return (int(state[0]) | (int(state[1]) << 32)) & _MASK63


def run_seeds(start: int, stop: int, root_seed: int) -> npt.NDArray[np.int64]:
    """Seeds of the runs ``start .. stop - 1`` (see :func:`run_seed`).

    Parameters
    ----------
    start : int
        First run index.
    stop : int
        One past the last run index.
    root_seed : int
        Root seed.

    Returns
    -------
    numpy.ndarray
        ``(stop - start,)`` int64 seeds.
    """
    return np.array([run_seed(i, root_seed) for i in range(start, stop)], dtype=np.int64)


def _qmc_seed_kw(cls: Any) -> str:
    params = inspect.signature(cls).parameters
    return "rng" if "rng" in params else "seed"


def unit_design(spec: MonteCarloSpec) -> FloatArray:
    """Unit-cube coordinates of every run (not for a grid).

    Parameters
    ----------
    spec : MonteCarloSpec
        A ``random``, ``lhs`` or ``sobol`` sweep.

    Returns
    -------
    numpy.ndarray
        ``(n_runs, d)`` coordinates in ``[0, 1)``: the ``x0`` domain first, then one per
        variable.

    Warns
    -----
    fxtc.errors.FxtcWarning
        For a Sobol' design whose ``n`` is not a power of 2.
    """
    from scipy.stats import qmc  # type: ignore[import-untyped, unused-ignore]

    d = _dims(spec)
    n = spec.n_runs
    if spec.method == "random":
        out = np.empty((n, d))
        for i in range(n):
            out[i] = np.random.default_rng(run_seed(i, spec.seed)).random(d)
        return out
    if spec.method == "lhs":
        lhs = qmc.LatinHypercube(d=d, **{_qmc_seed_kw(qmc.LatinHypercube): spec.seed})
        return np.asarray(lhs.random(n), dtype=np.float64)
    if spec.method == "sobol":
        m = max(0, (n - 1).bit_length())
        if n != 1 << m:
            _sobol_warning(n)
        sob = qmc.Sobol(d=d, scramble=True, **{_qmc_seed_kw(qmc.Sobol): spec.seed})
        return np.asarray(sob.random_base2(m)[:n], dtype=np.float64)
    raise ValueError(f"unit_design: method {spec.method!r} has no unit design")


def _ppf(u: FloatArray) -> FloatArray:
    from scipy.special import ndtri  # type: ignore[import-untyped, unused-ignore]

    return np.asarray(ndtri(np.clip(u, _TINY, 1.0 - _TINY)), dtype=np.float64)


def _map_variable(var: Variable, u: FloatArray) -> FloatArray:
    if var.dist == "uniform":
        return var.a + u * (var.b - var.a)
    if var.dist == "loguniform":
        la, lb = np.log(var.a), np.log(var.b)
        return np.asarray(np.exp(la + u * (lb - la)), dtype=np.float64)
    return var.a + var.b * _ppf(u)


def _axis(var: Variable) -> FloatArray:
    if var.points == 1:
        mid = np.sqrt(var.a * var.b) if var.dist == "loguniform" else 0.5 * (var.a + var.b)
        return np.array([mid])
    if var.dist == "loguniform":
        return np.geomspace(var.a, var.b, var.points)
    return np.linspace(var.a, var.b, var.points)


def _grid(spec: MonteCarloSpec) -> FloatArray:
    mesh = np.meshgrid(*_axes(spec), indexing="ij")
    return np.column_stack([m.reshape(-1) for m in mesh]).astype(np.float64)


def _values(spec: MonteCarloSpec, u: FloatArray) -> FloatArray:
    cols: list[FloatArray] = []
    pos = 0
    if spec.x0 is not None:
        dom = spec.x0
        nx = len(dom.center)
        center = np.asarray(dom.center)
        if dom.domain == "box":
            half = np.asarray(dom.half_width)
            x = center + (2.0 * u[:, :nx] - 1.0) * half
        else:
            g = _ppf(u[:, :nx])
            norm = np.linalg.norm(g, axis=1, keepdims=True)
            g = np.where(norm > 0.0, g / np.where(norm > 0.0, norm, 1.0), np.eye(1, nx))
            r = dom.radius * u[:, nx : nx + 1] ** (1.0 / nx)
            x = center + r * g
        cols += [x[:, i] for i in range(nx)]
        pos = dom.dims
    for j, var in enumerate(spec.variables):
        cols.append(_map_variable(var, u[:, pos + j]))
    return np.column_stack(cols) if cols else np.empty((u.shape[0], 0))


def sample_design(spec: MonteCarloSpec) -> pd.DataFrame:
    """Return the values of every run.

    Parameters
    ----------
    spec : MonteCarloSpec
        The sweep.

    Returns
    -------
    pandas.DataFrame
        One row per run, in run order: ``run`` (int64), ``seed`` (int64, see
        :func:`run_seed`) and the columns :attr:`MonteCarloSpec.columns` (float64).

    Warns
    -----
    fxtc.errors.FxtcWarning
        For a Sobol' design whose ``n`` is not a power of 2.
    """
    values = _grid(spec) if spec.method == "grid" else _values(spec, unit_design(spec))
    return _table(spec, 0, spec.n_runs, values)


class Design:
    """The design of a sweep, built block by block (:meth:`rows`) rather than all at once.

    ``random`` rows come from their runs' own generators, ``grid`` rows from their index in
    the Cartesian product and ``sobol`` rows from a scrambled Sobol' sequence fast-forwarded
    to the block, so a block costs the same whatever ``n``. A Latin hypercube is one joint
    permutation of all runs: it is drawn once, on the first call. Every row equals the row
    of :func:`sample_design`, bit for bit.

    Parameters
    ----------
    spec : MonteCarloSpec
        The sweep.
    warn : bool, optional
        Warn now about a Sobol' ``n`` that is not a power of 2 (default ``True``).

    Warns
    -----
    fxtc.errors.FxtcWarning
        For a Sobol' design whose ``n`` is not a power of 2 (with ``warn``).
    """

    def __init__(self, spec: MonteCarloSpec, *, warn: bool = True) -> None:
        self.spec = spec
        self._unit: FloatArray | None = None
        n = spec.n_runs
        if warn and spec.method == "sobol" and n & (n - 1):
            _sobol_warning(n)

    @property
    def joint(self) -> bool:
        """bool: Whether a block's rows need the whole design (a Latin hypercube)."""
        return self.spec.method == "lhs"

    def rows(self, block: int) -> pd.DataFrame:
        """Return the design rows of one block.

        Parameters
        ----------
        block : int
            Block index.

        Returns
        -------
        pandas.DataFrame
            The rows of runs ``spec.block_range(block)`` (index from 0), as
            :func:`sample_design` gives them.
        """
        start, stop = self.spec.block_range(block)
        return self.range(start, stop)

    def range(self, start: int, stop: int) -> pd.DataFrame:
        """Return the design rows of the runs ``start .. stop - 1``.

        Parameters
        ----------
        start : int
            First run.
        stop : int
            One past the last run.

        Returns
        -------
        pandas.DataFrame
            The rows, as :func:`sample_design` gives them.
        """
        spec = self.spec
        if spec.method == "grid":
            values = _grid_rows(spec, start, stop)
        else:
            values = _values(spec, self._unit_rows(start, stop))
        return _table(spec, start, stop, values)

    def _unit_rows(self, start: int, stop: int) -> FloatArray:
        from scipy.stats import qmc

        spec = self.spec
        d = _dims(spec)
        if spec.method == "random":
            out = np.empty((stop - start, d))
            for k, i in enumerate(range(start, stop)):
                out[k] = np.random.default_rng(run_seed(i, spec.seed)).random(d)
            return out
        if spec.method == "sobol":
            sob = qmc.Sobol(d=d, scramble=True, **{_qmc_seed_kw(qmc.Sobol): spec.seed})
            if start:
                sob.fast_forward(start)
            with warnings.catch_warnings():  # the balance warning is given once, up front
                warnings.filterwarnings(
                    "ignore", message=".*balance properties", category=UserWarning
                )
                return np.asarray(sob.random(stop - start), dtype=np.float64)
        if self._unit is None:
            self._unit = unit_design(spec)
        return self._unit[start:stop]


def _dims(spec: MonteCarloSpec) -> int:
    return (spec.x0.dims if spec.x0 is not None else 0) + len(spec.variables)


def _sobol_warning(n: int) -> None:
    m = max(0, (n - 1).bit_length())
    warnings.warn(
        f"sweep.n = {n} is not a power of 2: the Sobol' design keeps the first {n} of "
        f"{1 << m} points and loses its balance properties",
        FxtcWarning,
        stacklevel=3,
    )


def _axes(spec: MonteCarloSpec) -> list[FloatArray]:
    axes: list[FloatArray] = []
    if spec.x0 is not None:
        for c, h in zip(spec.x0.center, spec.x0.half_width, strict=True):
            if spec.x0.points == 1:
                axes.append(np.array([c]))
            else:
                axes.append(np.linspace(c - h, c + h, spec.x0.points))
    axes += [_axis(v) for v in spec.variables]
    return axes


def _grid_rows(spec: MonteCarloSpec, start: int, stop: int) -> FloatArray:
    axes = _axes(spec)
    index = np.unravel_index(np.arange(start, stop), tuple(len(a) for a in axes))
    cols = [a[i] for a, i in zip(axes, index, strict=True)]
    return np.column_stack(cols).astype(np.float64) if cols else np.empty((stop - start, 0))


def _table(spec: MonteCarloSpec, start: int, stop: int, values: FloatArray) -> pd.DataFrame:
    table = pd.DataFrame(
        {
            "run": np.arange(start, stop, dtype=np.int64),
            "seed": run_seeds(start, stop, spec.seed),
        }
    )
    for j, name in enumerate(spec.columns):
        table[name] = values[:, j]
    return table
