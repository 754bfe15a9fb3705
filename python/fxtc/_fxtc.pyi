"""Compiled core of fxtc: the neuroadaptive fixed-time controller (Rust, via PyO3).

The module holds :class:`Controller` (re-exported as :class:`fxtc.Controller`), the
capacities :data:`MAX_ORDER` and :data:`MAX_NODES`, and :func:`_noop`, an empty call used by
benchmarks as the floor of a Python-to-Rust call.

Errors are the classes of :mod:`fxtc.errors`: :class:`~fxtc.errors.ConfigError`,
:class:`~fxtc.errors.InputError`, :class:`~fxtc.errors.BarrierViolation` and
:class:`~fxtc.errors.NumericalError`; a Python object of the wrong type gives a
:class:`TypeError`. After any error the controller is exactly as it was before the call.
"""

from collections.abc import Callable, Mapping
from typing import Any, Final, Self, final

import numpy as np
import numpy.typing as npt

__all__ = ["MAX_NODES", "MAX_ORDER", "Controller", "__version__", "_noop"]

__version__: Final[str]
"""Version of the compiled extension (the crate version)."""

MAX_ORDER: Final[int]
"""Largest system order ``n`` a :class:`Controller` accepts (8)."""

MAX_NODES: Final[int]
"""Largest number of RBF nodes per network (64)."""

def _noop(x: object, xd: object, xd_dot: object, xd_ddot: object, dt: object) -> float:
    """Do nothing with the arguments of :meth:`Controller.step` and return ``0.0``.

    Parameters
    ----------
    x : object
        Ignored.
    xd : object
        Ignored.
    xd_dot : object
        Ignored.
    xd_ddot : object
        Ignored.
    dt : object
        Ignored.

    Returns
    -------
    float
        ``0.0`` (a new float object, as :meth:`Controller.step` returns one).
    """

@final
class Controller:
    """Neuroadaptive fixed-time barrier backstepping controller (spec sections 8, 9, 15).

    Build it with :meth:`from_config` (or ``Controller(cfg)``) from a configuration dict in
    the schema of spec 15.1, then call :meth:`step` once per sample.

    Parameters
    ----------
    cfg : Mapping
        Configuration; see :meth:`from_config`.

    Raises
    ------
    fxtc.errors.ConfigError
        If the configuration is invalid.
    TypeError
        If `cfg` is not a mapping.

    Notes
    -----
    Before the first step ``z`` and ``varrho`` are zeros, ``theta_hat`` equals ``theta0``
    and ``filter_state`` is zeros. Every error of :meth:`step` leaves the controller exactly
    as it was; a first call that fails leaves it uninitialised.

    A controller may be used from any thread. Concurrent calls on *one* controller are
    serialised by the GIL for :meth:`step`; a call made while :meth:`step_batch` runs on the
    same controller in another thread (it releases the GIL), or any overlapping call on a
    free-threaded Python build, raises ``RuntimeError`` and changes nothing. Independent
    controllers run in parallel without interference. Copies (:func:`copy.copy`,
    :func:`copy.deepcopy`) and pickles keep the configuration, the state and the last
    output, so a restored controller continues the same trajectory bit for bit.
    """

    def __new__(cls, cfg: Mapping[str, Any]) -> Self:
        """Build a controller; the same as :meth:`from_config`.

        Parameters
        ----------
        cfg : Mapping
            Configuration in the schema of spec 15.1.

        Returns
        -------
        Controller
            A new controller in its initial state.
        """

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> Controller:
        """Build a controller from a configuration dict (spec 15.1).

        Parameters
        ----------
        cfg : Mapping
            Keys ``order`` (int, 1 to :data:`MAX_ORDER`), ``mode`` (``"paper"``, the default,
            or ``"compensated"``), ``alpha`` in (0, 1), ``beta > 1``, ``b > 0``, the lists
            ``kb, c1, c2, c3, a, gamma`` (``n`` numbers > 0), ``r`` and ``theta0`` (``n``
            numbers >= 0), ``tau`` (``n - 1`` numbers > 0) and ``rbf``: ``n`` mappings
            ``{"centers": l_i rows of d_i numbers, "width": > 0}`` with ``d_1 = 3``,
            ``d_i = i + 2`` and ``l_i <= MAX_NODES``. Lists may be lists, tuples or NumPy
            arrays. Unknown keys are refused.

        Returns
        -------
        Controller
            A new controller in its initial state.

        Raises
        ------
        fxtc.errors.ConfigError
            A missing or unknown key, a value of the wrong type, length or range; its
            ``field``, ``index`` and ``value`` locate the problem (``field`` is e.g. ``"kb"``
            or ``"rbf[1].width"``).
        TypeError
            If `cfg` is not a mapping.

        Warns
        -----
        fxtc.errors.FxtcWarning
            If ``alpha < 0.6`` (outside the range of the paper's Remark 4).
        """

    def step(
        self,
        x: npt.ArrayLike,
        xd: float,
        xd_dot: float,
        xd_ddot: float,
        dt: float,
    ) -> float:
        """Compute the control of one sample and advance the state (spec 15.2).

        Parameters
        ----------
        x : array_like
            Measured state ``[x_1, ..., x_n]``, shape ``(n,)``: a float64 array (contiguous
            or not, read in place), another real-valued array, a list or a tuple.
        xd : float
            Reference ``xd(t_k)``.
        xd_dot : float
            Reference velocity ``xd_dot(t_k)``.
        xd_ddot : float
            Reference acceleration (checked, not used by the law).
        dt : float
            Time to the next sample, finite and ``> 0`` [s].

        Returns
        -------
        float
            The control ``u = varrho_n``, to be held over ``[t_k, t_k + dt)``.

        Raises
        ------
        fxtc.errors.InputError
            `x` of the wrong shape (``"x: expected shape (2,), got (3,)"``), a non-finite
            input, or an invalid `dt`; ``argument`` names the input.
        fxtc.errors.BarrierViolation
            ``|z_i| >= kb_i`` or ``z_i`` not finite (``index`` is 1-based).
        fxtc.errors.NumericalError
            The law overflowed to a non-finite value.
        TypeError
            An argument is not a number (or `x` not a sequence or array of numbers).
        RuntimeError
            The controller is in use by :meth:`step_batch` in another thread.
        """

    def step_batch(
        self,
        x: npt.ArrayLike,
        xd: npt.ArrayLike,
        xd_dot: npt.ArrayLike,
        xd_ddot: npt.ArrayLike,
        dt: npt.ArrayLike,
    ) -> dict[str, npt.NDArray[np.float64]]:
        """Replay a recorded sequence of ``K`` samples in one call.

        Equivalent to calling :meth:`step` on each row in turn, without the per-call cost;
        the GIL is released while the rows are computed.

        Parameters
        ----------
        x : array_like
            States, shape ``(K, n)``.
        xd : array_like
            References, shape ``(K,)``, or a scalar used for every row.
        xd_dot : array_like
            Reference velocities, shape ``(K,)`` or a scalar.
        xd_ddot : array_like
            Reference accelerations, shape ``(K,)`` or a scalar.
        dt : array_like
            Sampling periods, shape ``(K,)`` or a scalar.

        Returns
        -------
        dict of str to numpy.ndarray
            ``u`` ``(K,)``; ``z``, ``varrho`` ``(K, n)`` of each step; ``theta_hat``
            ``(K, n)`` and ``s`` ``(K, n - 1)`` after each step.

        Raises
        ------
        fxtc.errors.InputError
            An argument of the wrong shape (nothing is computed).
        fxtc.errors.FxtcError
            The error of the first failing row ``k`` (an ``InputError``,
            ``BarrierViolation`` or ``NumericalError``). The controller is then in the
            state after row ``k - 1``; the exception has the attributes ``row`` (``k``) and
            ``partial`` (the result dict of rows ``0 .. k - 1``).
        TypeError
            An argument is not numeric.
        """

    @property
    def z(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` error surfaces ``z_i`` of the last successful step."""

    @property
    def varrho(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` virtual controls ``varrho_i`` of the last successful step."""

    @property
    def theta_hat(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` adaptive estimates ``Theta_hat_i`` after the last step."""

    @property
    def filter_state(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n-1,)`` filter states ``s_2 .. s_n`` after the last step."""

    @property
    def order(self) -> int:
        """int: The system order ``n``."""

    @property
    def mode(self) -> str:
        """str: ``"paper"`` or ``"compensated"``."""

    @property
    def initialized(self) -> bool:
        """bool: Whether a first step has initialised the filters ``s_i``."""

    @property
    def nodes(self) -> tuple[int, ...]:
        """The number of RBF nodes of each step, ``(l_1, ..., l_n)``."""

    def reset(self) -> None:
        """Return to the state right after construction (and forget the last output)."""

    def to_config(self) -> dict[str, Any]:
        """Return the configuration as a dict in the schema of spec 15.1.

        Returns
        -------
        dict
            Keys in canonical order, numbers as ``float`` (``order`` an ``int``), lists as
            ``list``, centres as lists of rows. ``Controller.from_config(c.to_config())``
            builds an identical controller.
        """

    def terms(self) -> dict[str, Any]:
        """Return every term of the law at the last successful step.

        Returns
        -------
        dict
            ``(n,)`` arrays ``z, varrho, xi, d, p, w, s, s_dot, ydot, barrier_margin,
            theta_hat, theta_hat_dot, fixed_time_alpha, fixed_time_beta, coupling, nn,
            robust, compensation`` (step ``i`` at index ``i - 1``; ``theta_hat`` is the
            estimate *used* in that step) and the float ``u``. All zeros before any step.
        """

    def get_state(self) -> npt.NDArray[np.float64]:
        """Return the state as a plain vector.

        Returns
        -------
        numpy.ndarray
            ``(2n,)``: ``[initialised (0 or 1), theta_hat_1 .. theta_hat_n, s_2 .. s_n]``.
        """

    def set_state(self, state: npt.ArrayLike) -> None:
        """Replace the state by a vector written by :meth:`get_state`.

        The last output is forgotten (``z`` and ``varrho`` read zeros until the next step).

        Parameters
        ----------
        state : array_like
            ``(2n,)`` finite numbers, the first one 0 or 1.

        Raises
        ------
        fxtc.errors.InputError
            Wrong length, a non-finite entry or a bad flag; nothing changes.
        TypeError
            If `state` is not a sequence or array of numbers.
        """

    def fixed_time_bound(
        self,
        nbar: npt.ArrayLike,
        theta: float = 0.5,
        varsigma: float | None = None,
        vbar: float = 1.0,
    ) -> dict[str, Any]:
        """Compute the fixed-time bound ``T_max`` of spec section 7 (a guarantee, not a prediction).

        Parameters
        ----------
        nbar : array_like
            ``n - 1`` trajectory bounds ``Nbar_j >= sup |d varrho_{j-1}/dt|`` (``j = 2..n``),
            e.g. from a simulation; empty for ``n = 1``.
        theta : float, optional
            ``theta`` in (0, 1) of Lemma 2 (default 0.5).
        varsigma : float, optional
            Young constant ``varsigma > 0``; default ``max_j Nbar_j^2 tau_j``.
        vbar : float, optional
            Bound ``Vbar > 0`` of each estimate and filter component (default 1).

        Returns
        -------
        dict
            ``t_max``, ``t_max_paper`` (the paper's printed (73)), ``lambda1``, ``lambda2``,
            ``mu`` (``(n-1,)`` array), ``p``, ``k`` (int), and the constants used: ``theta``,
            ``varsigma``, ``vbar``, ``nbar``.

        Raises
        ------
        fxtc.errors.InputError
            A constant out of range (``argument`` names it) or `nbar` of the wrong length.
        fxtc.errors.ConfigError
            ``r_i = 0`` (no leakage, field ``"r"``) or a filter too slow for the bound
            (``mu_j <= 0``, field ``"tau"``).
        """

    def __copy__(self) -> Controller:
        """Return an independent copy (configuration, state and last output).

        Returns
        -------
        Controller
            The copy.
        """

    def __deepcopy__(self, memo: object, /) -> Controller:
        """Return an independent copy (a controller holds no Python object).

        Parameters
        ----------
        memo : object
            The memo dict of :func:`copy.deepcopy` (unused).

        Returns
        -------
        Controller
            The copy.
        """

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        """Support pickling: configuration, state vector and last output.

        Returns
        -------
        tuple
            ``(Controller._restore, (config, state, last))``.
        """

# ------------------------------------------------------------------ many runs (internal)

__all__ += ["_ControllerBank", "_Recorder", "_libm_exp"]

@final
class _ControllerBank:
    """A bank of `M` controllers of one order (internal; used by :func:`fxtc.simulate_many`).

    Parameters
    ----------
    cfg : dict
        Configuration in the schema of ``docs/law.md`` §15.1.
    m : int
        Number of runs ``M >= 1``.
    overrides : dict of str to numpy.ndarray, optional
        Per-run values of numeric fields: float64 arrays of shape ``(M,)`` for ``alpha``,
        ``beta``, ``b`` and ``(M, len)`` for the list fields.
    threads : int, optional
        Worker threads (default: one per core).
    """

    def __new__(
        cls,
        cfg: Mapping[str, Any],
        m: int,
        overrides: Mapping[str, npt.NDArray[np.float64]] | None = None,
        threads: int | None = None,
    ) -> Self:
        """Build ``M`` controllers of ``cfg`` with per-run overrides (every value checked).

        Parameters
        ----------
        cfg : Mapping
            Configuration dict.
        m : int
            Number of runs.
        overrides : Mapping, optional
            Per-run values, flattened row by row.
        threads : int, optional
            Worker threads.

        Returns
        -------
        _ControllerBank
            The bank, every run at its initial state.
        """

    @property
    def size(self) -> int:
        """int: Number of runs ``M``."""

    @property
    def order(self) -> int:
        """int: The order ``n``."""

    def step(
        self,
        k: int,
        t: float,
        x: npt.NDArray[np.float64],
        xd: float | npt.NDArray[np.float64],
        xd_dot: float | npt.NDArray[np.float64],
        xd_ddot: float | npt.NDArray[np.float64],
        dt: float,
        end: float | npt.NDArray[np.float64],
        u: npt.NDArray[np.float64],
        z: npt.NDArray[np.float64] | None = None,
    ) -> int:
        """Step every running run by one sample (stopped runs are skipped).

        Parameters
        ----------
        k : int
            Sample index.
        t : float
            Sample time ``t_k`` [s].
        x : numpy.ndarray
            ``(M, n)`` float64 measured states (C-contiguous).
        xd : float or numpy.ndarray
            Reference, a float or ``(M,)`` float64.
        xd_dot : float or numpy.ndarray
            Reference velocity.
        xd_ddot : float or numpy.ndarray
            Reference acceleration.
        dt : float
            Time to the next sample [s].
        end : float or numpy.ndarray
            End of the settling window of the metrics (fault onset; ``inf`` for none).
        u : numpy.ndarray
            ``(M,)`` float64, receives the controls of the running runs.
        z : numpy.ndarray, optional
            ``(M, n)`` float64, receives the error surfaces.

        Returns
        -------
        int
            How many runs stopped at this sample.
        """

    def running(self, out: npt.NDArray[np.bool_]) -> None:
        """Write into ``out`` whether each run is still going.

        Parameters
        ----------
        out : numpy.ndarray
            ``(M,)`` bool array.
        """

    def halt(self, k: int, mask: npt.NDArray[np.bool_]) -> None:
        """Stop runs from outside (a plant failure) at sample ``k``.

        Parameters
        ----------
        k : int
            Sample index recorded as the run's stop.
        mask : numpy.ndarray
            ``(M,)`` bool, the runs to stop (stopped runs keep their first status).
        """

    def status(self) -> dict[str, Any]:
        """Return the status of every run.

        Returns
        -------
        dict
            ``code`` (0 running, 1 step error, 2 halted), ``k`` (sample of the stop or -1),
            ``stage`` (barrier index or -1) as ``(M,)`` int64 arrays, and ``error`` (a list of
            the step errors as exceptions, ``None`` where there is none).
        """

    def metrics(self) -> dict[str, npt.NDArray[Any]]:
        """Return the online metrics of every run.

        Returns
        -------
        dict
            ``(M,)`` arrays ``samples``, ``max_abs_z1``, ``max_abs_z1_window`` (on
            ``1 <= t < end``), ``window_samples``, ``max_abs_z1_after`` (on ``t >= end``),
            ``after_samples``; ``settle`` ``(M, 3)`` (sample index of ``t_c`` per band, or -1)
            and ``barrier_min`` ``(M, n)``.
        """

@final
class _Recorder:
    """One controller recording a closed-loop run into preallocated rows (internal).

    :func:`fxtc.simulate` steps it once per sample.

    Parameters
    ----------
    cfg : dict
        Configuration (``Controller.to_config()``).
    state : numpy.ndarray
        Start state (``Controller.get_state()``).
    capacity : int
        Number of rows ``K``.
    nx : int
        Physical state dimension.
    """

    def __new__(
        cls, cfg: Mapping[str, Any], state: npt.NDArray[np.float64], capacity: int, nx: int
    ) -> Self:
        """Build the controller of ``cfg`` in ``state`` and reserve ``capacity`` rows.

        Parameters
        ----------
        cfg : Mapping
            Configuration dict.
        state : numpy.ndarray
            State vector.
        capacity : int
            Rows.
        nx : int
            Physical state dimension.

        Returns
        -------
        _Recorder
            An empty recorder.
        """

    def step(
        self,
        x: Any,
        x_ctrl: Any,
        refs: Any,
        dt: float,
        actuate: Callable[[float], float] | None = None,
    ) -> float:
        """Step and record the next row (nothing is recorded on an error).

        Parameters
        ----------
        x : sequence of float
            Physical state.
        x_ctrl : sequence of float
            State in controller coordinates.
        refs : tuple of float
            ``(xd, xd_dot, xd_ddot)``.
        dt : float
            Sampling period [s].
        actuate : callable, optional
            ``actuate(u) -> v``; the identity if ``None``.

        Returns
        -------
        float
            The physical input ``v``.
        """

    @property
    def rows(self) -> int:
        """int: Number of rows recorded."""

    def last_step(self) -> tuple[Any, Any, tuple[float, float, float]] | None:
        """Return the inputs of the last recorded step.

        Returns
        -------
        tuple or None
            ``(state_before, x_ctrl, (xd, xd_dot, xd_ddot))``, ``None`` before any step.
        """

    def take(self) -> dict[str, npt.NDArray[np.float64]]:
        """Hand over the recorded rows (the recorder is empty afterwards).

        Returns
        -------
        dict
            Arrays ``x, x_ctrl, xd, u, v, z, varrho, theta_hat, s`` with one row per sample.
        """

def _libm_exp(x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Return ``exp`` of every entry through the platform's C library.

    This is the function behind :func:`math.exp`, so vectorised plants and faults give the
    bits of the scalar ones (NumPy's own ``exp`` may differ in the last bit).

    Parameters
    ----------
    x : numpy.ndarray
        ``(M,)`` float64 values.

    Returns
    -------
    numpy.ndarray
        ``(M,)`` values ``exp(x)``.
    """
