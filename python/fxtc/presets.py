"""Gains of the two examples (``docs/law.md`` §13; the paper gives none).

They are defined once, in the Rust core, and read through the binding.

Both examples use ``alpha = 0.6``, ``beta = 2``, ``b = 1`` and 11-node diagonal RBF networks
(centres ``mu_j = c_j [1, ..., 1]`` with ``c_j`` evenly spaced, input dimension ``d_1 = 3``,
``d_i = i + 2``).

The names say what they return, in Python as in Rust:

* :func:`example_a_config` and :func:`electromechanical_config` return the configuration
  **dict** (as ``fxtc_core::presets::example_a`` returns a ``Config`` in Rust);
* :func:`example_a` and :func:`electromechanical` return a ready **Controller** built from it.

:data:`ELECTROMECHANICAL` holds the constants of the electromechanical plant, from the same
source.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Final, TypeVar

from fxtc import _fxtc
from fxtc._fxtc import Controller

__all__ = [
    "ELECTROMECHANICAL",
    "PRESETS",
    "diagonal_centers",
    "electromechanical",
    "electromechanical_config",
    "example_a",
    "example_a_config",
    "rbf_input_dim",
]

#: Constants of the electromechanical plant (SI units), from the core: ``J``, ``m``, ``M0``,
#: ``L0``, ``R0``, ``B0``, ``L``, ``R``, ``Kt``, ``KB``, ``G``, the derived ``Dm``, ``Bm``,
#: ``Nm`` and the current bound ``I_max`` [A].
ELECTROMECHANICAL: Final[dict[str, float]] = dict(_fxtc.ELECTROMECHANICAL)

_F = TypeVar("_F", bound=Callable[..., Any])


def rbf_input_dim(i: int) -> int:
    """Input dimension of the RBF network of stage ``i`` (1-based): 3 for ``i = 1``, else ``i + 2``.

    Parameters
    ----------
    i : int
        1-based stage index.

    Returns
    -------
    int
        ``d_i``.
    """
    if i < 1:
        raise ValueError(f"stage index i = {i}: must be >= 1")
    return 3 if i == 1 else i + 2


def diagonal_centers(dim: int, low: float, high: float, count: int = 11) -> list[list[float]]:
    """Centres ``c_j [1, ..., 1]`` with ``c_j`` evenly spaced in ``[low, high]``.

    The grid of the compact configuration form ``{"nodes": count, "low": low, "high": high,
    "width": ...}`` and of the core's ``Rbf::diagonal(dim, low, high, count, width)``, equal
    to it bit for bit.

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
    # The arithmetic of the core's Rbf::diagonal, so that the grids are equal bit for bit.
    step = (high - low) / (count - 1)
    return [[float(low + step * j)] * dim for j in range(count)]


def _config_sections(order: int) -> Callable[[_F], _F]:
    """Complete the one-paragraph docstring of a preset's configuration function.

    Parameters
    ----------
    order : int
        The order of the configuration it returns.

    Returns
    -------
    callable
        The decorator; it returns the function itself, its ``__doc__`` completed with the
        ``mode`` parameter, the returned dict and the error of an unknown mode.
    """
    sections = f"""

    Parameters
    ----------
    mode : {{"paper", "compensated"}}, optional
        Control-law mode.

    Returns
    -------
    dict
        Configuration (order {order}) in the schema of ``docs/law.md`` §15.1.

    Raises
    ------
    fxtc.errors.ConfigError
        If ``mode`` is unknown.
    """

    def decorate(fn: _F) -> _F:
        fn.__doc__ = (fn.__doc__ or "").rstrip() + sections
        return fn

    return decorate


@_config_sections(order=2)
def example_a_config(mode: str = "paper") -> dict[str, Any]:
    """Return the controller configuration dict of Example A (74) (``docs/law.md`` §13)."""
    return _fxtc.preset_config("example_a", mode)


@_config_sections(order=3)
def electromechanical_config(mode: str = "paper") -> dict[str, Any]:
    """Return the controller configuration dict of the electromechanical system (77).

    The controller works in the unit-gain coordinates ``[x1, x2, x3/Dm]`` of
    :class:`fxtc.plants.Electromechanical`; the third barrier is the 20 A current bound in
    those units, ``kb_3 = 20/Dm``, with ``Dm`` from :data:`ELECTROMECHANICAL`.
    """
    return _fxtc.preset_config("electromechanical", mode)


#: Preset name -> function returning its configuration dict.
PRESETS = {"example_a": example_a_config, "electromechanical": electromechanical_config}


def example_a(mode: str = "paper") -> Controller:
    """Return a new controller of Example A.

    Parameters
    ----------
    mode : {"paper", "compensated"}, optional
        Control-law mode of :func:`example_a_config`.

    Returns
    -------
    fxtc.Controller
        ``Controller.from_config(example_a_config(mode))``.
    """
    return Controller.from_config(example_a_config(mode))


def electromechanical(mode: str = "paper") -> Controller:
    """Return a new controller of the electromechanical system.

    Parameters
    ----------
    mode : {"paper", "compensated"}, optional
        Control-law mode.

    Returns
    -------
    fxtc.Controller
        ``Controller.from_config(electromechanical_config(mode))``.
    """
    return Controller.from_config(electromechanical_config(mode))
