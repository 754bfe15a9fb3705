"""The plant protocol, and how the simulator reads a plant's members."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Protocol, runtime_checkable

from fxtc._docs import documented
from fxtc.faults import Fault

__all__ = ["Plant", "check_fault", "plant_actuate", "plant_measure", "plant_rhs"]


@runtime_checkable
class Plant(Protocol):
    """Protocol of a plant object: ``rhs(t, x, u) -> dx/dt``."""

    @documented
    def rhs(self, t: float, x: Sequence[float], u: float) -> Sequence[float]:
        """Return the state derivative."""
        ...


def check_fault(fault: object) -> Fault | None:
    """Return ``fault`` if it is ``None`` or has ``apply(t, x, u)``.

    Parameters
    ----------
    fault : object
        The ``fault=`` argument of a plant.

    Returns
    -------
    Fault or None
        The fault.

    Raises
    ------
    TypeError
        If it has no ``apply`` method.
    """
    if fault is None:
        return None
    if not callable(getattr(fault, "apply", None)):
        raise TypeError(f"fault must have an apply(t, x, u) method, got {fault!r}")
    return fault  # type: ignore[return-value]


def plant_rhs(plant: Any) -> Callable[[float, Sequence[float], float], Sequence[float]]:
    """Return the right-hand-side callable of a plant.

    Parameters
    ----------
    plant : object
        An object with ``rhs(t, x, u)`` or a callable ``f(t, x, u)``.

    Returns
    -------
    callable
        ``f(t, x, u) -> dx/dt``.

    Raises
    ------
    TypeError
        If ``plant`` is neither.
    """
    rhs = getattr(plant, "rhs", None)
    if callable(rhs):
        return rhs  # type: ignore[no-any-return]
    if callable(plant):
        return plant  # type: ignore[no-any-return]
    raise TypeError(f"plant must be callable or have an rhs(t, x, u) method, got {plant!r}")


def plant_measure(plant: Any) -> Callable[[Sequence[float]], Sequence[float]] | None:
    """Return the plant's ``measure`` method, or ``None`` for the identity.

    Parameters
    ----------
    plant : object
        Any plant; one without a callable ``measure`` attribute measures its state as is.

    Returns
    -------
    callable or None
        ``measure(x) -> controller coordinates``.
    """
    measure: Callable[[Sequence[float]], Sequence[float]] | None = _method(plant, "measure")
    return measure


def plant_actuate(plant: Any) -> Callable[[float], float] | None:
    """Return the plant's ``actuate`` method, or ``None`` for the identity.

    Parameters
    ----------
    plant : object
        Any plant; one without a callable ``actuate`` attribute takes the controller output
        as its input.

    Returns
    -------
    callable or None
        ``actuate(u) -> physical input``.
    """
    actuate: Callable[[float], float] | None = _method(plant, "actuate")
    return actuate


def _method(plant: Any, name: str) -> Any:
    f = getattr(plant, name, None)
    return f if callable(f) else None
