"""The docstring sections shared by the members of every plant, fault model and reference.

A method keeps its own one-line summary (what it computes) and gets the ``Parameters``,
``Returns`` and ``Raises`` sections of its role from :func:`documented` (the role is the
method's name) or :func:`documented_as`, so the many ``apply``, ``apply_many``,
``rhs_many``, ``select``... of :mod:`fxtc.faults`, :mod:`fxtc.plants`,
:mod:`fxtc.references` and the claim studies say the same thing in the same words.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

__all__ = ["documented", "documented_as"]

#: Parameter entries: name -> (type, description).
_PARAMETERS = {
    "t": ("float", "Time [s]."),
    "x": ("sequence of float", "Physical plant state."),
    "u": ("float", "Input (the held command, or the controller output to convert)."),
    "X": ("numpy.ndarray", "``(M, n)`` physical plant states."),
    "U": ("numpy.ndarray", "``(M,)`` inputs, one per run."),
    "i": ("int", "Run index."),
}

#: Role -> (parameters, return type, return description, raises).
_ROLES: dict[str, tuple[str, str, str, str | None]] = {
    "apply": ("txu", "float", "The applied input.", "per-run"),
    "apply_many": ("tXU", "numpy.ndarray", "``(M,)`` applied inputs.", None),
    "many": (
        "t",
        "float or numpy.ndarray",
        "``kappa``; ``(M,)`` when a parameter is per-run.",
        None,
    ),
    "profile": ("t", "float", "``kappa(t - T0)`` in ``[0, 1]``.", "per-run"),
    "reference": ("t", "tuple of float", "``(xd, xd_dot, xd_ddot)``.", None),
    "checked_reference": ("t", "tuple of float", "``(xd, xd_dot, xd_ddot)``.", "checked"),
    "select": ("i", "object", "The same type, with the scalar parameters of run ``i``.", None),
    "rhs": ("txu", "sequence of float", "``dx/dt``.", None),
    "rhs_many": ("tXU", "numpy.ndarray", "``(M, n)`` derivatives.", None),
    "measure": ("x", "tuple of float", "Controller coordinates.", None),
    "measure_many": ("X", "numpy.ndarray", "``(M, n)`` controller coordinates.", None),
    "actuate": ("u", "float", "Physical input.", None),
    "actuate_many": ("U", "numpy.ndarray", "``(M,)`` physical inputs.", None),
}

_RAISES = {
    "per-run": "TypeError\n    If a parameter holds per-run values (use ``select(i)``).",
    "checked": "TypeError\n    If the function did not return three real numbers.\n"
    "ValueError\n    If one of them is not finite.",
}

_F = TypeVar("_F", bound=Callable[..., Any])


def _sections(role: str) -> str:
    params, rtype, rdesc, raises = _ROLES[role]
    lines = ["Parameters", "----------"]
    for name in params:
        kind, desc = _PARAMETERS[name]
        lines += [f"{name} : {kind}", f"    {desc}"]
    lines += ["", "Returns", "-------", rtype, f"    {rdesc}"]
    if raises is not None:
        lines += ["", "Raises", "------", *_RAISES[raises].splitlines()]
    return "\n".join(f"        {line}" if line else "" for line in lines)


def documented_as(role: str) -> Callable[[_F], _F]:
    """Append the sections of ``role`` to a method's one-line docstring.

    Parameters
    ----------
    role : str
        A method name (``"apply"``, ``"apply_many"``, ``"many"``, ``"select"``, ``"rhs"``,
        ``"rhs_many"``, ``"measure"``, ``"measure_many"``, ``"actuate"``,
        ``"actuate_many"``), ``"profile"`` (a fault profile's ``__call__``), ``"reference"``
        or ``"checked_reference"`` (a reference's ``__call__``).

    Returns
    -------
    callable
        The decorator; it returns the method itself, its ``__doc__`` completed.
    """
    sections = _sections(role)

    def decorate(fn: _F) -> _F:
        fn.__doc__ = (fn.__doc__ or "").rstrip() + "\n\n" + sections + "\n"
        return fn

    return decorate


def documented(fn: _F) -> _F:
    """Append the sections of the method's role, its name, to its one-line docstring.

    Parameters
    ----------
    fn : callable
        A method named as one of the roles of :func:`documented_as`.

    Returns
    -------
    callable
        ``fn`` itself, its ``__doc__`` completed.
    """
    return documented_as(fn.__name__)(fn)
