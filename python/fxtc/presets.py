"""Gains of the two examples (spec section 13; the paper gives none).

Both examples use ``alpha = 0.6``, ``beta = 2``, ``b = 1`` and 11-node diagonal RBF networks
(centres ``mu_j = c_j [1, ..., 1]`` with ``c_j`` evenly spaced, input dimension ``d_1 = 3``,
``d_i = i + 2``). The ``*_config`` functions return plain dicts in the schema of
:mod:`fxtc.config`; :func:`example_a` and :func:`electromechanical` build a
:class:`fxtc.Controller` from them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from fxtc.config import MODES
from fxtc.errors import ConfigError
from fxtc.plants import Electromechanical

if TYPE_CHECKING:
    from fxtc._fxtc import Controller

__all__ = [
    "PRESETS",
    "diagonal_centers",
    "electromechanical",
    "electromechanical_config",
    "example_a",
    "example_a_config",
    "rbf_input_dim",
]


def rbf_input_dim(i: int) -> int:
    """Input dimension of the RBF network of step ``i`` (1-based): 3 for ``i = 1``, else ``i + 2``.

    Parameters
    ----------
    i : int
        1-based step index.

    Returns
    -------
    int
        ``d_i``.
    """
    if i < 1:
        raise ValueError(f"step index i = {i}: must be >= 1")
    return 3 if i == 1 else i + 2


def diagonal_centers(dim: int, low: float, high: float, count: int = 11) -> list[list[float]]:
    """Centres ``c_j [1, ..., 1]`` with ``c_j`` evenly spaced in ``[low, high]``.

    Parameters
    ----------
    dim : int
        Input dimension ``d_i``.
    low : float
        First centre coordinate.
    high : float
        Last centre coordinate.
    count : int, optional
        Number of nodes ``l_i`` (default 11).

    Returns
    -------
    list of list of float
        ``count`` rows of ``dim`` numbers.
    """
    if count < 1:
        raise ValueError(f"count = {count}: must be >= 1")
    if count == 1:
        return [[float(low)] * dim]
    return [[low + (high - low) * j / (count - 1)] * dim for j in range(count)]


def _check_mode(mode: str) -> str:
    if mode not in MODES:
        raise ConfigError(
            f'mode = {mode!r}: unknown mode, expected "paper" or "compensated"',
            field="mode",
            value=mode,
        )
    return mode


def example_a_config(mode: str = "paper") -> dict[str, Any]:
    """Return the controller configuration of Example A (74) (spec section 13).

    Parameters
    ----------
    mode : {"paper", "compensated"}, optional
        Control-law mode.

    Returns
    -------
    dict
        Configuration (order 2) in the schema of :mod:`fxtc.config`.

    Raises
    ------
    fxtc.errors.ConfigError
        If ``mode`` is unknown.
    """
    return {
        "order": 2,
        "mode": _check_mode(mode),
        "alpha": 0.6,
        "beta": 2.0,
        "b": 1.0,
        "kb": [0.6, 1.0],
        "c1": [2.0, 40.0],
        "c2": [3.0, 5.0],
        "c3": [0.03, 0.2],
        "a": [1.0, 1.0],
        "gamma": [150.0, 20.0],
        "r": [0.01, 0.01],
        "tau": [0.01],
        "theta0": [0.0, 0.0],
        "rbf": [
            {"centers": diagonal_centers(rbf_input_dim(i), -5.0, 5.0), "width": 2.0} for i in (1, 2)
        ],
    }


def electromechanical_config(mode: str = "paper") -> dict[str, Any]:
    """Return the controller configuration of the electromechanical system (77).

    The controller works in the unit-gain coordinates ``[x1, x2, x3/Dm]`` of
    :class:`fxtc.plants.Electromechanical`; the third barrier is the 20 A current bound in
    those units, ``kb_3 = 20/Dm``, with ``Dm`` computed from the plant constants.

    Parameters
    ----------
    mode : {"paper", "compensated"}, optional
        Control-law mode.

    Returns
    -------
    dict
        Configuration (order 3) in the schema of :mod:`fxtc.config`.

    Raises
    ------
    fxtc.errors.ConfigError
        If ``mode`` is unknown.
    """
    plant = Electromechanical()
    return {
        "order": 3,
        "mode": _check_mode(mode),
        "alpha": 0.6,
        "beta": 2.0,
        "b": 1.0,
        "kb": [1.2, 5.0, 20.0 / plant.Dm],
        "c1": [10.0, 45.0, 100.0],
        "c2": [1.0, 1.0, 5.0],
        "c3": [0.5, 0.3, 100.0],
        "a": [0.3, 0.5, 0.1],
        "gamma": [100.0, 30.0, 1.0],
        "r": [0.01, 0.01, 0.01],
        "tau": [0.01, 0.002],
        "theta0": [0.0, 0.0, 0.0],
        "rbf": [
            {"centers": diagonal_centers(rbf_input_dim(1), -5.0, 5.0), "width": 2.0},
            {"centers": diagonal_centers(rbf_input_dim(2), -5.0, 5.0), "width": 2.0},
            {"centers": diagonal_centers(rbf_input_dim(3), -50.0, 50.0), "width": 50.0},
        ],
    }


#: Preset name -> configuration function.
PRESETS = {"example_a": example_a_config, "electromechanical": electromechanical_config}


def example_a(mode: str = "paper") -> Controller:
    """Build the compiled controller of Example A.

    Parameters
    ----------
    mode : {"paper", "compensated"}, optional
        Control-law mode.

    Returns
    -------
    fxtc.Controller
        ``Controller.from_config(example_a_config(mode))``.
    """
    from fxtc._fxtc import Controller

    return Controller.from_config(example_a_config(mode))


def electromechanical(mode: str = "paper") -> Controller:
    """Build the compiled controller of the electromechanical system.

    Parameters
    ----------
    mode : {"paper", "compensated"}, optional
        Control-law mode.

    Returns
    -------
    fxtc.Controller
        ``Controller.from_config(electromechanical_config(mode))``.
    """
    from fxtc._fxtc import Controller

    return Controller.from_config(electromechanical_config(mode))
