"""python-control interop: the sampled-data loop as ``control.NonlinearIOSystem`` objects.

This module needs the optional dependency python-control (``pip install fxtc[control]``); it
is not imported by ``import fxtc``. It builds three kinds of systems:

* :func:`closed_loop` - the whole sampled-data loop of :func:`fxtc.simulate` as one
  discrete-time system: inputs ``xd, xd_dot, xd_ddot``, outputs the physical plant state
  ``x1 .. x_nx`` and the controller output ``u``, states the physical plant state followed by
  the controller's exported state (:meth:`fxtc.Controller.get_state`). Simulated by
  :func:`control.input_output_response` over ``T = k dt`` it reproduces :func:`fxtc.simulate`
  (same RK4 arithmetic under a zero-order hold, same controller calls);
* :func:`controller_system` - the controller alone, discrete-time, inputs ``y1 .. yn``
  (controller coordinates) and ``xd, xd_dot, xd_ddot``, output ``u``;
* :func:`plant_system` - the plant alone, input ``u`` (controller output, mapped to the
  physical input by the plant's ``actuate``), outputs the physical state ``x1 .. x_nx`` and the
  controller coordinates ``y1 .. yn`` (the plant's ``measure``). Continuous-time by default;
  with ``dt`` it is the plant sampled under a zero-order hold (RK4 over each sample).

**Timebase rule.** python-control connects systems of the same timebase only: a discrete
controller and a continuous plant give ``ValueError: Systems have incompatible timebases``.
Build the plant with the controller's ``dt`` (``plant_system(plant, dt)``) to connect them.

**Purity.** The update and output functions are pure: the controller is never stepped. The
state of the law travels in the system state, and each call computes the law from it (through
``Controller.update`` when the controller has it, otherwise on a private scratch copy with
``set_state``/``step``/``get_state``). python-control may call them any number of times with
any values. The last evaluation is remembered, so the output and the update of one sample
compute the law once.

**Errors.** A call whose state the law refuses (a barrier breach, a non-finite value, such as
a placeholder python-control passes while it sets a simulation up) does not raise: with the
default ``on_error="nan"`` the output ``u`` and the next state are NaN, and every later sample
of a response stays NaN. The first NaN row of a response is where :func:`fxtc.simulate` would
have stopped (its :attr:`~fxtc.SimulationResult.violation`). ``on_error="raise"`` lets the
:class:`fxtc.errors.FxtcError` propagate instead.
"""

from __future__ import annotations

import copy
import math
import numbers
from collections.abc import Callable, Sequence
from typing import Any, Literal

import control as ct  # type: ignore[import-untyped]
import numpy as np
import numpy.typing as npt

from fxtc import _checks
from fxtc.errors import FxtcError
from fxtc.plants import plant_actuate, plant_measure, plant_rhs
from fxtc.rk4 import stepper

__all__ = [
    "closed_loop",
    "controller_system",
    "initial_state",
    "plant_system",
]

FloatArray = npt.NDArray[np.float64]
OnError = Literal["nan", "raise"]
_INPUTS = ["xd", "xd_dot", "xd_ddot"]


def _substeps(value: object) -> int:
    return _checks.integer(value, "substeps", minimum=1)


def _on_error(value: object) -> OnError:
    return "nan" if _checks.choice(value, "on_error", ("nan", "raise")) == "nan" else "raise"


def _plant_order(plant: Any, nstates: int | None) -> int:
    if nstates is not None:
        return _checks.integer(nstates, "nstates", minimum=1)
    order = getattr(plant, "order", None)
    if isinstance(order, numbers.Integral) and not isinstance(order, bool) and int(order) >= 1:
        return int(order)
    for attr in ("x0", "state_bounds"):
        val = getattr(plant, attr, None)
        if val is not None:
            return len(val)
    raise TypeError(
        f"cannot tell the number of states of {plant!r}: give nstates= "
        "(or an `order`, `x0` or `state_bounds` attribute on the plant)"
    )


def _controller_order(controller: Any) -> int:
    order = getattr(controller, "order", None)
    if isinstance(order, numbers.Integral) and not isinstance(order, bool):
        return int(order)
    to_config = getattr(controller, "to_config", None)
    if callable(to_config):
        return len(to_config()["kb"])
    raise TypeError(f"controller {controller!r} has neither `order` nor to_config()")


def _state_names(controller: Any, count: int) -> list[str]:
    n = _controller_order(controller)
    if count == 2 * n:
        return (
            ["initialized"]
            + [f"theta_hat{i + 1}" for i in range(n)]
            + [f"s{i + 2}" for i in range(n - 1)]
        )
    return [f"controller_state{i}" for i in range(count)]


class _Law:
    """The control law as a pure function ``(state, x, xd, xd_dot, xd_ddot) -> (u, state')``.

    Uses ``controller.update`` when present, else a scratch copy of the controller. The last
    evaluation is cached (the output and the update function of one sample ask for the same).
    """

    def __init__(self, controller: Any, dt: float, on_error: OnError) -> None:
        for name in ("get_state", "set_state", "step"):
            if not callable(getattr(controller, name, None)):
                raise TypeError(
                    f"controller must have get_state(), set_state(state) and step(...); "
                    f"{type(controller).__name__} has no {name}()"
                )
        self.dt = dt
        self.on_error = on_error
        self.n = _controller_order(controller)
        self.size = len(controller.get_state())
        update = getattr(controller, "update", None)
        self._update: Callable[..., tuple[float, Any]] | None = update if callable(update) else None
        self._scratch = None if self._update is not None else copy.copy(controller)
        self._key: tuple[float, ...] | None = None
        self._value: tuple[float, FloatArray] = (math.nan, np.full(self.size, math.nan))

    def _fallback(self, state: FloatArray, x: Sequence[float], r: Sequence[float]) -> Any:
        scratch = self._scratch
        assert scratch is not None
        scratch.set_state(state)
        u = scratch.step(x, r[0], r[1], r[2], self.dt)
        return u, scratch.get_state()

    def __call__(
        self, state: FloatArray, x: Sequence[float], r: Sequence[float]
    ) -> tuple[float, FloatArray]:
        key = (*state.tolist(), *x, *r)
        if key == self._key:
            return self._value
        # A non-finite state or input is refused by the controller itself (InputError).
        try:
            if self._update is not None:
                u, nxt = self._update(state, x, r[0], r[1], r[2], self.dt)
            else:
                u, nxt = self._fallback(state, x, r)
            value = (float(u), np.array(nxt, dtype=np.float64))  # own copy: cached
        except FxtcError:
            if self.on_error == "raise":
                raise
            value = (math.nan, np.full(self.size, math.nan))
        self._key, self._value = key, value
        return value


def _rk4(plant: Any, n: int, dt: float, substeps: int) -> Callable[[float, Any, float], Any]:
    """``substeps`` classical RK4 steps over one sample, the arithmetic of :func:`fxtc.simulate`."""
    return stepper(plant_rhs(plant), n, dt / substeps, substeps)


def _advance(
    rk4: Callable[[float, Any, float], Any], t: float, x: list[float], v: float, on_error: OnError
) -> list[float]:
    if not math.isfinite(v):  # the law refused the sample: nothing to integrate
        return [math.nan] * len(x)
    try:
        return list(rk4(float(t), x, v))
    except (ArithmeticError, ValueError):
        if on_error == "raise":
            raise
        return [math.nan] * len(x)


def closed_loop(
    plant: Any,
    controller: Any,
    dt: float,
    *,
    substeps: int = 1,
    nstates: int | None = None,
    on_error: OnError = "nan",
    name: str = "fxtc_loop",
) -> ct.NonlinearIOSystem:
    """Build the sampled-data closed loop of :func:`fxtc.simulate` as one discrete-time system.

    At sample ``k`` (time ``t = T[k]``) the output is ``[x(t_k), u_k]`` with
    ``u_k = law(state_k, measure(x(t_k)), xd, xd_dot, xd_ddot)``; the update holds
    ``v_k = actuate(u_k)`` and advances the plant by ``substeps`` RK4 steps over ``dt``, and
    the controller state to the one after the step. Simulated over ``T = numpy.arange(K) * dt``
    it computes what :func:`fxtc.simulate` computes with the same arithmetic.

    Parameters
    ----------
    plant : object
        A plant as for :func:`fxtc.simulate` (``rhs(t, x, u)`` or a callable, optional
        ``measure``, ``actuate``, ``fault``).
    controller : fxtc.Controller
        The controller. It is never stepped: its configuration is used, and its current
        state is only read by :func:`initial_state`.
    dt : float
        Sampling period ``> 0`` [s], the timebase of the system.
    substeps : int, optional
        RK4 steps per sample (default 1).
    nstates : int, optional
        Number of physical plant states; default ``plant.order`` (or ``len(plant.x0)``,
        ``len(plant.state_bounds)``).
    on_error : {"nan", "raise"}, optional
        What a refused state does (a barrier breach, a non-finite value): ``"nan"``
        (default) gives NaN outputs and a NaN next state; ``"raise"`` propagates the
        :class:`fxtc.errors.FxtcError`.
    name : str, optional
        System name.

    Returns
    -------
    control.NonlinearIOSystem
        Discrete-time (``dt``) system. Inputs ``xd, xd_dot, xd_ddot``; outputs
        ``x1 .. x_nx, u``; states ``x1 .. x_nx`` then the controller state
        (``initialized, theta_hat1 .. theta_hatn, s2 .. sn`` for a :class:`fxtc.Controller`).

    Raises
    ------
    TypeError
        If the plant or the controller lacks the interface.
    fxtc.errors.ConfigError
        If ``dt``, ``substeps``, ``nstates`` or ``on_error`` are invalid.

    Examples
    --------
    >>> import control as ct, numpy as np, fxtc
    >>> from fxtc.control import closed_loop, initial_state
    >>> ctrl = fxtc.presets.example_a()
    >>> sys = closed_loop(fxtc.plants.ExampleA(), ctrl, 1e-3)
    >>> T = np.arange(101) * 1e-3
    >>> ref = fxtc.Sine(0.5, 1.0)
    >>> U = np.array([ref(t) for t in T]).T
    >>> resp = ct.input_output_response(sys, T, U, X0=initial_state([0.2, -0.3], ctrl))
    >>> resp.outputs.shape
    (3, 101)
    """
    dt = _checks.positive(dt, "dt")
    substeps = _substeps(substeps)
    mode = _on_error(on_error)
    nx = _plant_order(plant, nstates)
    law = _Law(controller, dt, mode)
    rk4 = _rk4(plant, nx, dt, substeps)
    measure = plant_measure(plant)
    actuate = plant_actuate(plant)

    def output(t: float, X: FloatArray, U: FloatArray, params: Any) -> FloatArray:
        x = X[:nx].tolist()
        xc = measure(x) if measure is not None else x
        u, _ = law(X[nx:], xc, U.tolist())
        return np.array([*x, u])

    def update(t: float, X: FloatArray, U: FloatArray, params: Any) -> FloatArray:
        x = X[:nx].tolist()
        xc = measure(x) if measure is not None else x
        u, nxt = law(X[nx:], xc, U.tolist())
        v = actuate(u) if actuate is not None and math.isfinite(u) else u
        return np.concatenate([_advance(rk4, t, x, v, mode), nxt])

    plant_states = [f"x{i + 1}" for i in range(nx)]
    return ct.nlsys(
        update,
        output,
        inputs=list(_INPUTS),
        outputs=[*plant_states, "u"],
        states=[*plant_states, *_state_names(controller, law.size)],
        dt=dt,
        name=name,
    )


def controller_system(
    controller: Any,
    dt: float,
    *,
    on_error: OnError = "nan",
    name: str = "fxtc_controller",
) -> ct.NonlinearIOSystem:
    """Build the controller alone as a discrete-time system.

    Parameters
    ----------
    controller : fxtc.Controller
        The controller (never stepped).
    dt : float
        Sampling period ``> 0`` [s] (passed to the law and the timebase).
    on_error : {"nan", "raise"}, optional
        What a refused state does (see :func:`closed_loop`).
    name : str, optional
        System name.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``y1 .. yn`` (the state in controller coordinates) and
        ``xd, xd_dot, xd_ddot``; output ``u`` (a direct feedthrough); states the controller
        state (:meth:`fxtc.Controller.get_state`, start from it with ``X0``).

    Raises
    ------
    TypeError
        If the controller lacks ``get_state``, ``set_state`` or ``step``.
    fxtc.errors.ConfigError
        If ``dt`` or ``on_error`` is invalid.
    """
    dt = _checks.positive(dt, "dt")
    law = _Law(controller, dt, _on_error(on_error))
    n = law.n

    def output(t: float, X: FloatArray, U: FloatArray, params: Any) -> FloatArray:
        vals = U.tolist()
        u, _ = law(X, vals[:n], vals[n:])
        return np.array([u])

    def update(t: float, X: FloatArray, U: FloatArray, params: Any) -> FloatArray:
        vals = U.tolist()
        return law(X, vals[:n], vals[n:])[1]

    return ct.nlsys(
        update,
        output,
        inputs=[*(f"y{i + 1}" for i in range(n)), *_INPUTS],
        outputs=["u"],
        states=_state_names(controller, law.size),
        dt=dt,
        name=name,
    )


def plant_system(
    plant: Any,
    dt: float | None = None,
    *,
    substeps: int = 1,
    nstates: int | None = None,
    order: int | None = None,
    on_error: OnError = "nan",
    name: str = "fxtc_plant",
) -> ct.NonlinearIOSystem:
    """Build the plant alone: continuous-time, or sampled under a zero-order hold.

    Parameters
    ----------
    plant : object
        A plant as for :func:`fxtc.simulate`.
    dt : float, optional
        ``None`` (default): a continuous-time system ``dx/dt = rhs(t, x, actuate(u))``.
        A period ``> 0``: the discrete-time system of one sample, ``substeps`` RK4 steps with
        the input held, as in :func:`fxtc.simulate` (the one to connect to
        :func:`controller_system`).
    substeps : int, optional
        RK4 steps per sample (discrete-time only; default 1).
    nstates : int, optional
        Number of physical states (see :func:`closed_loop`).
    order : int, optional
        Number of controller coordinates ``y``; default the length of ``measure(x)``
        (``nstates`` without a ``measure``).
    on_error : {"nan", "raise"}, optional
        Discrete-time only: a failing integration (overflow, domain error) gives a NaN next
        state (``"nan"``, default) or raises (``"raise"``).
    name : str, optional
        System name.

    Returns
    -------
    control.NonlinearIOSystem
        Input ``u`` (controller output); outputs ``x1 .. x_nx`` (physical state) and
        ``y1 .. yn`` (controller coordinates); states ``x1 .. x_nx``.

    Raises
    ------
    TypeError
        If the plant lacks the interface.
    fxtc.errors.ConfigError
        If ``dt``, ``substeps``, ``nstates`` or ``on_error`` are invalid.
    """
    nx = _plant_order(plant, nstates)
    mode = _on_error(on_error)
    rhs = plant_rhs(plant)
    measure = plant_measure(plant)
    actuate = plant_actuate(plant)
    if order is None:
        ny = len(measure([0.0] * nx)) if measure is not None else nx
    else:
        ny = int(order)

    def output(t: float, X: FloatArray, U: FloatArray, params: Any) -> FloatArray:
        x = X.tolist()
        y = measure(x) if measure is not None else x
        return np.array([*x, *y])

    def physical(u: float) -> float:
        return actuate(u) if actuate is not None and math.isfinite(u) else u

    states = [f"x{i + 1}" for i in range(nx)]
    outputs = [*states, *(f"y{i + 1}" for i in range(ny))]
    if dt is None:

        def deriv(t: float, X: FloatArray, U: FloatArray, params: Any) -> FloatArray:
            return np.asarray(rhs(float(t), X.tolist(), physical(float(U[0]))), dtype=np.float64)

        return ct.nlsys(
            deriv, output, inputs=["u"], outputs=outputs, states=states, dt=0, name=name
        )

    period = _checks.positive(dt, "dt")
    rk4 = _rk4(plant, nx, period, _substeps(substeps))

    def update(t: float, X: FloatArray, U: FloatArray, params: Any) -> FloatArray:
        return np.array(_advance(rk4, t, X.tolist(), physical(float(U[0])), mode))

    return ct.nlsys(
        update, output, inputs=["u"], outputs=outputs, states=states, dt=period, name=name
    )


def initial_state(x0: Sequence[float], controller: Any) -> FloatArray:
    """Return the initial state ``X0`` of :func:`closed_loop`: ``x0`` then the controller state.

    Parameters
    ----------
    x0 : sequence of float
        Initial physical plant state.
    controller : fxtc.Controller
        The controller; its current :meth:`~fxtc.Controller.get_state` is used (a fresh
        controller starts uninitialised, its filters set at the first sample).

    Returns
    -------
    numpy.ndarray
        ``(nx + len(controller.get_state()),)`` vector.
    """
    return np.concatenate(
        [np.asarray(x0, dtype=np.float64), np.asarray(controller.get_state(), dtype=np.float64)]
    )
