"""Plant models of the paper's examples.

A *plant* is anything with a right-hand side ``dx/dt = f(t, x, u)``: either a callable
``f(t, x, u)`` or an object with a method ``rhs(t, x, u)``. ``x`` is the physical state (a
sequence of floats), ``u`` the physical input, and the return value a sequence of floats.
Optional members used by :func:`fxtc.simulate` and the plots:

* ``measure(x)``: physical state -> controller coordinates (identity if absent);
* ``actuate(u)``: controller output -> physical input (identity if absent);
* ``state_bounds``: the state constraints ``|x_i| < kc_i`` (physical units);
* ``state_names``, ``state_units``, ``input_name``, ``input_unit``: labels;
* ``x0``: a default initial state.

The right-hand sides use plain Python floats and :mod:`math` (no per-call NumPy arrays),
because the simulator calls them four times per sample.

The many-run protocol, what :func:`fxtc.simulate_many` calls (each optional; the scalar
forms are called row by row without them, which is slow):

* ``rhs_many(t, X, U)``: ``X`` of shape ``(M, n)``, ``U`` of shape ``(M,)``, result
  ``(M, n)``, row ``i`` exactly ``rhs(t, X[i], U[i])`` (the same operations in the same
  order, so that run ``i`` equals :func:`fxtc.simulate` to the last bit);
* ``measure_many(X)`` ``(M, n) -> (M, n)`` and ``actuate_many(U)`` ``(M,) -> (M,)``, row by
  row what ``measure`` and ``actuate`` give;
* ``per_run``: a tuple of attribute names, ``per_run = ("gain", "mass")``, each holding a
  number or one value per run (an array whose first dimension is ``M``). The engine gives
  every block of runs (threads, dask tasks) a shallow copy holding its rows, so the
  ``*_many`` methods see arrays aligned with ``X``. An undeclared per-run array of a user
  plant is refused before the first run;
* ``select(i)``: the plant of run ``i`` with scalar parameters. Without it,
  :func:`fxtc.faults.select` copies a plant with ``per_run`` and puts row ``i`` of each
  declared attribute in it.

``docs/own_plant.md`` walks through a plant of one's own.
"""

from __future__ import annotations

from fxtc.plants.electromechanical import Electromechanical
from fxtc.plants.example_a import ExampleA
from fxtc.plants.protocol import Plant, plant_actuate, plant_measure, plant_rhs

__all__ = [
    "Electromechanical",
    "ExampleA",
    "Plant",
    "plant_actuate",
    "plant_measure",
    "plant_rhs",
]
