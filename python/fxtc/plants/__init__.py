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

For :func:`fxtc.simulate_many` a plant also has the vectorised forms ``rhs_many(t, X, U)``
(``X`` of shape ``(M, n)``, ``U`` of shape ``(M,)``, result ``(M, n)``), ``measure_many(X)``
and ``actuate_many(U)``, computing for every row exactly what the scalar forms compute
(the same operations in the same order), and ``select(i)``, the plant of run ``i`` when its
fault has per-run parameters.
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
