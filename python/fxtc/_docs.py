"""The docstring text shared by many public callables, in the spirit of scipy's ``doccer``.

A method keeps its own one-line summary (what it computes) and gets the ``Parameters``,
``Returns`` and ``Raises`` sections of its role from :func:`documented` (the role is the
method's name) or :func:`documented_as`, so the many ``apply``, ``apply_many``,
``rhs_many``, ``select``... of :mod:`fxtc.faults`, :mod:`fxtc.plants`,
:mod:`fxtc.references` and the claim studies say the same thing in the same words.

A function of the closed-loop calling convention ``(plant, controller, x0, t_end, dt,
reference, ...)`` (and the other entries of :data:`SHARED_PARAMETERS`) writes a marker line
such as ``{plant, controller, x0}`` in its ``Parameters`` section and is decorated with
:func:`shared_parameters`, which puts the entries there, each defined once.
"""

from __future__ import annotations

import inspect
import re
from collections.abc import Callable
from typing import Any, TypeVar

__all__ = ["SHARED_PARAMETERS", "documented", "documented_as", "shared_parameters"]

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


#: The shared parameter entries, written as in a ``Parameters`` section; each entry's first
#: line is ``key : type``. The key is the parameter name, or ``name/variant`` where a family
#: of functions takes the parameter in another form (``x0/many``: one start or one per run);
#: ``horizon`` stands for ``t_end, dt`` documented together.
_SHARED_TEXT = """
plant : object
    Callable ``f(t, x, u) -> dx/dt`` or object with ``rhs(t, x, u)``; optional ``measure``,
    ``actuate``, ``state_bounds``, ``fault`` (see :mod:`fxtc.plants`).
plant/ensemble : object
    A plant with ``rhs_many(t, X, U) -> (M, n)`` (and ``measure_many``/``actuate_many`` when
    it has ``measure``/``actuate``), such as :class:`fxtc.plants.ExampleA` or
    :class:`fxtc.plants.Electromechanical` with any fault of :mod:`fxtc.faults` (whose
    parameters may be arrays of shape ``(M,)``). A plant with only ``rhs(t, x, u)`` works
    row by row, slowly, with one warning.
plant/many : object
    A vectorised plant: ``rhs_many(t, X, U)``, optionally ``measure_many``/``actuate_many``
    and ``state_bounds``, e.g. :class:`fxtc.plants.ExampleA` with a fault whose parameters
    may be ``(M,)`` arrays (one per run).
controller : fxtc.StepController
    A :class:`fxtc.Controller`, or any controller of the :class:`fxtc.StepController`
    protocol (``step``, ``z``, ``varrho``, ``theta_hat``, ``filter_state``,
    ``to_config()``: the reference and the baselines). It is used as it is (not reset)
    and is left in the state after the last recorded sample.
controller/ensemble : fxtc.Controller, baseline or dict
    The configuration (a controller's ``to_config()``); every run starts from the initial
    state. A baseline of :mod:`fxtc.baselines` or
    :class:`fxtc.claims.integral.IntegralBaseline` (or its ``to_config()``) runs compiled
    too; its overridable fields are ``k``, ``tau``, ``kb``, ``c`` and ``ki``.
controller_factory : callable
    Returns a fresh controller, e.g. ``functools.partial(fxtc.presets.example_a,
    "compensated")``.
plant_factory : callable
    Returns a fresh plant, e.g. :class:`fxtc.plants.ExampleA` (no fault: the default of the
    paper's plants).
x0 : sequence of float
    Initial physical state.
x0/ensemble : array_like
    ``(M, n_x)`` initial physical states.
x0/many : array_like
    ``(n_x,)`` (the same start for every run) or ``(M, n_x)`` initial physical states.
t_end : float
    Final time ``> 0`` [s], an integer multiple of ``dt``.
dt : float
    Sampling period ``> 0`` [s].
horizon : float
    Horizon and sampling period [s].
dt/probe : float, optional
    Sampling period of the probe (it does not change ``varrho(0)``).
reference : callable
    ``reference(t) -> (xd, xd_dot, xd_ddot)``, e.g. :class:`fxtc.Sine`.
reference/ensemble : callable
    ``reference(t) -> (xd, xd_dot, xd_ddot)``, floats or ``(M,)`` arrays.
reference/default : callable, optional
    ``reference(t) -> (xd, xd_dot, xd_ddot)``; default ``Sine(0.5, 1.0)`` (Example A).
offsets : float or sequence of float, optional
    ``offset_i`` for ``i = 2..n`` (one number for all), each ``|offset_i| < 1`` (default 0:
    the start lies on the surfaces ``z_i(0) = 0``).
name/check : str
    Field or argument name, for messages.
index/check : int, optional
    0-based position of the value in its field.
error/check : type, optional
    Class of the value error: :class:`~fxtc.errors.ConfigError` (default) or
    :class:`~fxtc.errors.InputError`.
grid/admissible : tuple of int, optional
    ``(nx, ny)`` cells of the box (default 41 x 41).
horizon/admissible : float, optional
    Length of each run [s] (default 2; 0 skips the runs and the exceedance figure).
dt/admissible : float, optional
    Sampling period of the runs [s] (default 1e-3).
keep_z1 : bool, optional
    Also return the ``(M, K)`` trajectory of ``z_1`` in ``info["z1"]`` (NaN from the sample
    a run stopped at) and the times in ``info["t"]``.
threshold : float, optional
    Band of the settling time (default 0.05).
jobs : int, optional
    Worker processes (default 1: this process).
profile : callable
    Time profile ``kappa(t)``.
"""


def _parse(text: str) -> dict[str, tuple[str, list[str]]]:
    """Split :data:`_SHARED_TEXT` into ``key -> (name : type line, description lines)``."""
    table: dict[str, tuple[str, list[str]]] = {}
    for line in text.strip("\n").splitlines():
        if line.startswith(" "):
            table[next(reversed(table))][1].append(line)
        else:
            key, kind = line.split(" : ", 1)
            name = "t_end, dt" if key == "horizon" else key.split("/", 1)[0]
            table[key] = (f"{name} : {kind}", [])
    return table


#: Shared parameter entries: key -> (``name : type`` line, indented description lines).
SHARED_PARAMETERS = _parse(_SHARED_TEXT)

#: A marker line: shared keys in braces, comma-separated.
_MARKER = re.compile(r"^(?P<indent>[ ]*)\{(?P<keys>[^{}]+)\}[ ]*$", re.M)


def shared_parameters(fn: _F) -> _F:
    """Replace the marker lines of a docstring by the shared parameter entries they name.

    A marker is a line ``{key, key, ...}`` inside the ``Parameters`` section, indented as
    the entries around it; each key of :data:`SHARED_PARAMETERS` becomes its
    ``name : type`` line and its description, in the marker's order. The function's own
    parameters keep their own text around the markers.

    Parameters
    ----------
    fn : callable
        A function or class whose docstring has at least one marker line.

    Returns
    -------
    callable
        ``fn`` itself, its ``__doc__`` completed.

    Raises
    ------
    ValueError
        If the docstring has no marker, a key is unknown, or an entry names a parameter
        ``fn`` does not take (the message names the function and the key).
    """
    where = getattr(fn, "__qualname__", repr(fn))
    taken = set(inspect.signature(fn).parameters)

    def entries(match: re.Match[str]) -> str:
        indent = match.group("indent")
        lines = []
        for key in (k.strip() for k in match.group("keys").split(",")):
            if key not in SHARED_PARAMETERS:
                raise ValueError(f"{where}: unknown shared parameter {key!r} in the docstring")
            head, body = SHARED_PARAMETERS[key]
            missing = [n for n in head.split(" : ")[0].split(", ") if n not in taken]
            if missing:
                raise ValueError(
                    f"{where}: shared parameter {key!r} names {missing[0]!r}, "
                    "which it does not take"
                )
            lines += [indent + head, *(indent + line for line in body)]
        return "\n".join(lines)

    completed, count = _MARKER.subn(entries, fn.__doc__ or "")
    if count == 0:
        raise ValueError(f"{where}: @shared_parameters but no {{key, ...}} marker line")
    fn.__doc__ = completed
    return fn
