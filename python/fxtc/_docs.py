"""The docstring sections shared by the members of every plant and fault model.

A plant or fault method keeps its own one-line summary (what it computes) and gets the
``Parameters``/``Returns`` sections of its role from :func:`documented`, so the dozens of
``apply``, ``apply_many``, ``rhs_many``, ``select``... of :mod:`fxtc.faults`,
:mod:`fxtc.plants` and the claim studies say the same thing in the same words.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

__all__ = ["documented", "documented_as"]

_SECTIONS = {
    "apply": """
        Parameters
        ----------
        t : float
            Time [s] (an RK4 stage time).
        x : sequence of float
            Plant state at that stage.
        u : float
            Commanded (held) input.

        Returns
        -------
        float
            The applied input.

        Raises
        ------
        TypeError
            If a parameter holds per-run values (use ``select(i)`` or ``apply_many``).
        """,
    "apply_many": """
        Parameters
        ----------
        t : float
            Time [s].
        X : numpy.ndarray
            ``(M, n)`` plant states.
        U : numpy.ndarray
            ``(M,)`` commanded inputs.

        Returns
        -------
        numpy.ndarray
            ``(M,)`` applied inputs.
        """,
    "many": """
        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        float or numpy.ndarray
            ``kappa``; an ``(M,)`` array when a parameter is per-run.
        """,
    "profile": """
        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        float
            ``kappa(t - T0)`` in ``[0, 1]``.

        Raises
        ------
        TypeError
            If a parameter holds per-run values (use ``select(i)`` or ``many``).
        """,
    "reference": """
        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        tuple of float
            ``(xd, xd_dot, xd_ddot)``.
        """,
    "select": """
        Parameters
        ----------
        i : int
            Run index.

        Returns
        -------
        object
            An object of the same type with the scalar parameters of run ``i``.
        """,
    "rhs": """
        Parameters
        ----------
        t : float
            Time [s].
        x : sequence of float
            Physical state.
        u : float
            Physical input (held by the zero-order hold).

        Returns
        -------
        sequence of float
            ``dx/dt``.
        """,
    "rhs_many": """
        Parameters
        ----------
        t : float
            Time [s].
        X : numpy.ndarray
            ``(M, n)`` physical states.
        U : numpy.ndarray
            ``(M,)`` physical inputs.

        Returns
        -------
        numpy.ndarray
            ``(M, n)`` derivatives.
        """,
    "measure": """
        Parameters
        ----------
        x : sequence of float
            Physical state.

        Returns
        -------
        tuple of float
            Controller coordinates.
        """,
    "measure_many": """
        Parameters
        ----------
        X : numpy.ndarray
            ``(M, n)`` physical states.

        Returns
        -------
        numpy.ndarray
            ``(M, n)`` controller coordinates.
        """,
    "actuate": """
        Parameters
        ----------
        u : float
            Controller output.

        Returns
        -------
        float
            Physical input.
        """,
    "actuate_many": """
        Parameters
        ----------
        U : numpy.ndarray
            ``(M,)`` controller outputs.

        Returns
        -------
        numpy.ndarray
            ``(M,)`` physical inputs.
        """,
}

_F = TypeVar("_F", bound=Callable[..., Any])


def documented(fn: _F) -> _F:
    """Append the sections of the method's role (its name) to its one-line docstring.

    Parameters
    ----------
    fn : callable
        A method named ``apply``, ``apply_many``, ``many``, ``select``, ``rhs``,
        ``rhs_many``, ``measure``, ``measure_many``, ``actuate`` or ``actuate_many``.

    Returns
    -------
    callable
        ``fn`` itself, its ``__doc__`` completed.
    """
    return documented_as(fn.__name__)(fn)


def documented_as(role: str) -> Callable[[_F], _F]:
    """Like :func:`documented`, with the sections of a role other than the method's name.

    Parameters
    ----------
    role : str
        ``"profile"`` (a fault profile's ``__call__``), ``"reference"`` (a reference's
        ``__call__``) or a method name of :func:`documented`.

    Returns
    -------
    callable
        The decorator.
    """

    def decorate(fn: _F) -> _F:
        fn.__doc__ = (fn.__doc__ or "").rstrip() + "\n" + _SECTIONS[role].rstrip() + "\n"
        return fn

    return decorate
