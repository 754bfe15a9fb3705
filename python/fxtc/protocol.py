"""The controller interface, and the base of the pure-Python controllers.

:class:`StepController` is the :class:`typing.Protocol` that :func:`fxtc.simulate`, the
analysis and the study rely on. The compiled :class:`fxtc.Controller`,
:class:`fxtc.reference.ReferenceController` and the baselines of :mod:`fxtc.baselines`
satisfy it, and raise the same exception types for the same faults:

* an argument of the wrong type (a string, ``None``, ``["a", 0]``): :class:`TypeError`;
* ``x`` of the wrong shape, a non-finite input, ``dt`` not finite and ``> 0``:
  :class:`fxtc.errors.InputError`;
* ``|z_i| >= kb_i``: :class:`fxtc.errors.BarrierViolation`;
* a non-finite result: :class:`fxtc.errors.NumericalError`.

After any of these the controller is exactly as it was before the call.

:class:`PythonController` implements the interface once for the controllers written in
Python: the state (``z``, ``varrho``, ``theta_hat``, ``filter_state``), ``reset``, the
checks of the step inputs and the exact zero-order-hold update of the command filters
(``tau_i s_i_dot + s_i = varrho_{i-1}``, ``s_i(0) = varrho_{i-1}(0)``, see
``docs/law.md`` §3 and §8). A subclass provides :meth:`PythonController._law`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Protocol, overload, runtime_checkable

import numpy as np
import numpy.typing as npt

from fxtc import _checks
from fxtc.errors import BarrierViolation, InputError, NumericalError

__all__ = ["PythonController", "StepController"]

FloatArray = npt.NDArray[np.float64]


@runtime_checkable
class StepController(Protocol):
    """A :class:`typing.Protocol`: the step interface of :class:`fxtc.Controller`.

    ``isinstance(obj, StepController)`` checks that the members exist:

    =================  =================================================================
    member             meaning
    =================  =================================================================
    ``order``          the system order ``n`` (``int``)
    ``mode``           the law's variant: ``"paper"``, ``"compensated"``, ``"dsc"``, ...
    ``initialized``    whether a first step has initialised the command filters
    ``z``              ``(n,)`` error surfaces of the last successful step
    ``varrho``         ``(n,)`` virtual controls of the last successful step
    ``theta_hat``      ``(n,)`` adaptive estimates (zeros for a law without them)
    ``filter_state``   ``(n-1,)`` command-filter states ``s_2 .. s_n``
    ``step(...)``      ``step(x, xd, xd_dot, xd_ddot, dt) -> u``, see
                       :meth:`PythonController.step`
    ``reset()``        back to the state right after construction
    ``to_config()``    the configuration as a plain dict
    =================  =================================================================
    """

    @property
    def order(self) -> int: ...  # noqa: D102
    @property
    def mode(self) -> str: ...  # noqa: D102
    @property
    def initialized(self) -> bool: ...  # noqa: D102
    @property
    def z(self) -> FloatArray: ...  # noqa: D102
    @property
    def varrho(self) -> FloatArray: ...  # noqa: D102
    @property
    def theta_hat(self) -> FloatArray: ...  # noqa: D102
    @property
    def filter_state(self) -> FloatArray: ...  # noqa: D102
    def step(  # noqa: D102
        self, x: npt.ArrayLike, xd: float, xd_dot: float, xd_ddot: float, dt: float
    ) -> float: ...
    def reset(self) -> None: ...  # noqa: D102
    def to_config(self) -> dict[str, Any]: ...  # noqa: D102


class StateArray:
    """A read-only attribute: a fresh float64 array of the list ``obj.<attr>``.

    Parameters
    ----------
    attr : str
        Name of the list attribute of the controller.
    doc : str
        What the array holds (its docstring after ``numpy.ndarray:``).
    """

    def __init__(self, attr: str, doc: str) -> None:
        self._attr = attr
        self._name = attr
        self.__doc__ = f"numpy.ndarray: {doc}"

    def __set_name__(self, owner: type, name: str) -> None:
        self._name = name

    @overload
    def __get__(self, obj: None, owner: type | None = None) -> StateArray: ...
    @overload
    def __get__(self, obj: object, owner: type | None = None) -> FloatArray: ...
    def __get__(self, obj: object, owner: type | None = None) -> StateArray | FloatArray:
        if obj is None:
            return self
        return np.array(getattr(obj, self._attr), dtype=np.float64)

    def __set__(self, obj: object, value: object) -> None:
        raise AttributeError(f"{self._name} is read-only")


class PythonController:
    """Base of the controllers written in Python: state, input checks, filters.

    Parameters
    ----------
    order : int
        The system order ``n >= 1``.
    tau : sequence of float
        ``n - 1`` filter time constants ``tau_i > 0`` [s] (already checked).
    theta0 : sequence of float, optional
        ``n`` initial adaptive estimates (default zeros: a law without estimates).
    """

    def __init__(
        self, order: int, tau: Sequence[float], theta0: Sequence[float] | None = None
    ) -> None:
        self._n = order
        self._tau = list(tau)
        self._theta0 = [0.0] * order if theta0 is None else list(theta0)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Return to the state right after construction (filters uninitialised)."""
        n = self._n
        self._initialised = False
        self._s: list[float] = [0.0] * (n - 1)
        self._theta_hat: list[float] = list(self._theta0)
        self._z: list[float] = [0.0] * n
        self._varrho: list[float] = [0.0] * n

    @property
    def order(self) -> int:
        """int: The system order ``n``."""
        return self._n

    @property
    def mode(self) -> str:
        """str: The law's variant."""
        raise NotImplementedError

    @property
    def initialized(self) -> bool:
        """bool: Whether a first step has initialised the filters ``s_i``."""
        return self._initialised

    z = StateArray("_z", "``(n,)`` error surfaces ``z_i`` of the last successful step.")
    varrho = StateArray(
        "_varrho", "``(n,)`` virtual controls ``varrho_i`` of the last successful step."
    )
    theta_hat = StateArray(
        "_theta_hat", "``(n,)`` adaptive estimates ``Theta_hat_i`` after the last step."
    )
    filter_state = StateArray("_s", "``(n-1,)`` filter states ``s_2 .. s_n`` after the last step.")

    def to_config(self) -> dict[str, Any]:
        """Return the configuration as a plain dict (provided by the subclass)."""
        raise NotImplementedError

    # ------------------------------------------------------------------ inputs
    def _state_input(self, x: object) -> list[float]:
        """Check ``x`` as the compiled controller does and return its floats."""
        n = self._n
        if isinstance(x, np.ndarray):
            if x.ndim != 1:
                raise InputError(f"x: expected shape ({n},), got {x.shape}", argument="x")
            if x.dtype.kind not in "iuf":
                raise TypeError(f"x: expected a real-valued array, got dtype {x.dtype}")
            entries: list[Any] = x.tolist()
        elif isinstance(x, str | bytes | bytearray) or not isinstance(x, Sequence):
            raise TypeError(
                f"x: expected a sequence or 1-D array of real numbers, got {type(x).__name__}"
            )
        else:
            entries = list(x)
        if len(entries) != n:
            raise InputError(f"x: expected shape ({n},), got ({len(entries)},)", argument="x")
        return [_checks.real(v, "x", index=i, error=InputError) for i, v in enumerate(entries)]

    @staticmethod
    def _scalar_input(value: object, name: str) -> float:
        if isinstance(value, np.ndarray) and value.ndim != 0:
            raise InputError(
                f"{name}: expected a scalar, got an array of shape {value.shape}", argument=name
            )
        return _checks.real(value, name, error=InputError)

    def _inputs(
        self, x: object, xd: object, xd_dot: object, xd_ddot: object, dt: object
    ) -> tuple[list[float], float, float, float]:
        """Check every step input; return ``(x, xd, xd_dot, dt)``."""
        xs = self._state_input(x)
        refs = [self._scalar_input(v, k) for v, k in ((xd, "xd"), (xd_dot, "xd_dot"))]
        dd = self._scalar_input(xd_ddot, "xd_ddot")
        h = self._scalar_input(dt, "dt")
        for i, v in enumerate(xs):
            if not math.isfinite(v):
                raise _checks.fail("x", v, "inputs must be finite", index=i, error=InputError)
        for v, k in ((refs[0], "xd"), (refs[1], "xd_dot"), (dd, "xd_ddot")):
            if not math.isfinite(v):
                raise _checks.fail(k, v, "inputs must be finite", error=InputError)
        if not (math.isfinite(h) and h > 0.0):
            raise _checks.fail("dt", h, "must be finite and > 0", error=InputError)
        return xs, refs[0], refs[1], h

    # ------------------------------------------------------------------ law
    def _surface(
        self, i: int, xs: list[float], s: list[float], varrho: list[float], r: float, r_dot: float
    ) -> tuple[float, float]:
        """``(z_i, ydot_i)`` of stage ``i`` (0-based); a first step sets ``s_i = varrho_{i-1}``."""
        if i == 0:
            return xs[0] - r, r_dot
        if not self._initialised:
            s[i - 1] = varrho[i - 1]  # s_i(0) = varrho_{i-1}(0)
        return xs[i] - s[i - 1], (varrho[i - 1] - s[i - 1]) / self._tau[i - 1]

    def _filtered(self, s: list[float], varrho: list[float], h: float) -> list[float]:
        """Return the filter states ``s_2 .. s_n`` after ``h`` seconds (exact filters)."""
        return [
            varrho[j] + (s[j] - varrho[j]) * math.exp(-h / self._tau[j]) for j in range(self._n - 1)
        ]

    def _barrier(self, i: int, zi: float, kb: float) -> float:
        """Return ``D_i = kb_i^2 - z_i^2``; raise BarrierViolation if ``|z_i| >= kb_i``."""
        if not abs(zi) < kb:
            raise BarrierViolation(i + 1, zi, kb)
        return kb * kb - zi * zi

    def _law(
        self, i: int, zi: float, zin: list[float], ydot: float, z: list[float], d_prev: float
    ) -> tuple[float, float, float]:
        """Stage ``i`` (0-based): return ``(varrho_i, theta_dot_i, D_i)``.

        ``zin`` is the network input ``Z_i``, ``ydot`` the known ``ydot_i``, ``z`` the
        surfaces of the earlier stages, ``d_prev`` the ``D_{i-1}`` of the previous stage
        (1 for the first). Raises :class:`~fxtc.errors.BarrierViolation` if the law is
        undefined.
        """
        raise NotImplementedError

    def step(self, x: npt.ArrayLike, xd: float, xd_dot: float, xd_ddot: float, dt: float) -> float:
        """Compute the control of one sample and advance the state.

        Parameters
        ----------
        x : array_like
            ``(n,)`` measured state in controller coordinates: a sequence or 1-D array.
        xd : float
            The reference at this sample.
        xd_dot : float
            Its first derivative.
        xd_ddot : float
            Its second derivative (checked like the others, then unused).
        dt : float
            Sampling period until the next call [s], finite and ``> 0``.

        Returns
        -------
        float
            ``u = varrho_n``, held constant until the next sample.

        Raises
        ------
        TypeError
            An argument that is not a number, or ``x`` not a sequence or array of numbers.
        fxtc.errors.InputError
            ``x`` of the wrong shape, a non-finite input or an invalid ``dt``.
        fxtc.errors.BarrierViolation
            ``|z_i| >= kb_i`` for a law with barriers (``index`` is 1-based).
        fxtc.errors.NumericalError
            A virtual control, estimate or filter state came out non-finite.
        """
        xs, r, r_dot, h = self._inputs(x, xd, xd_dot, xd_ddot, dt)
        n = self._n
        s = list(self._s)
        z = [0.0] * n
        varrho = [0.0] * n
        theta_dot = [0.0] * n
        d_prev = 1.0
        for i in range(n):
            zi, ydot = self._surface(i, xs, s, varrho, r, r_dot)
            zin = [xs[0], r, r_dot] if i == 0 else [*xs[: i + 1], s[i - 1], ydot]
            v, thd, d_prev = self._law(i, zi, zin, ydot, z, d_prev)
            if not math.isfinite(v):
                raise NumericalError(
                    f"numerical overflow: varrho_{i + 1} is not finite (too close to a barrier)"
                )
            z[i] = zi
            varrho[i] = v
            theta_dot[i] = thd
        theta_new = [th + h * thd for th, thd in zip(self._theta_hat, theta_dot, strict=True)]
        for i, th in enumerate(theta_new):
            if not math.isfinite(th):
                raise NumericalError(
                    f"numerical overflow: theta_hat_{i + 1} is not finite (too close to a barrier)"
                )
        s_new = self._filtered(s, varrho, h)
        for j, sj in enumerate(s_new):
            if not math.isfinite(sj):
                raise NumericalError(f"numerical overflow: s_{j + 2} is not finite")
        self._z = z
        self._varrho = varrho
        self._theta_hat = theta_new
        self._s = s_new
        self._initialised = True
        return varrho[n - 1]

    def __repr__(self) -> str:
        return f"{type(self).__name__}(order={self._n}, mode={self.mode!r})"
