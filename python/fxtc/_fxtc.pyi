"""Compiled core of fxtc: the neuroadaptive fixed-time controller (Rust, via PyO3).

The module holds :class:`Controller` (re-exported as :class:`fxtc.Controller`),
:class:`StepRecord` (a preallocated record of one step), :func:`validate_config` (the one
validation of a configuration dict), the presets of the core (:func:`preset_config`,
:data:`ELECTROMECHANICAL`), the capacities :data:`MAX_ORDER` and :data:`MAX_NODES`, the
names of the stage terms :data:`TERM_NAMES`, and :func:`_noop`, an empty call used by
benchmarks as the floor of a Python-to-Rust call.

Errors are the classes of :mod:`fxtc.errors`: :class:`~fxtc.errors.ConfigError`,
:class:`~fxtc.errors.InputError`, :class:`~fxtc.errors.BarrierViolation` and
:class:`~fxtc.errors.NumericalError`; a Python object of the wrong type gives a
:class:`TypeError`. After any error the controller is exactly as it was before the call.

Type rules, the same for every argument and configuration value: a *real number* is a
``float`` (or a subclass such as ``numpy.float64``), an ``int`` other than ``bool`` that fits
in a float, or a NumPy real scalar (signed, unsigned or floating). ``bool``, ``complex``,
``str``, ``bytes``, ``Decimal``, ``Fraction``, 0-d arrays and NumPy ``bool_``, complex and
``datetime64`` values are refused. A *vector* is a sequence of real numbers or a 1-D array of
a real dtype; masked arrays are refused. Sizes are checked before anything is read or
allocated. An exception raised while converting a value propagates: ``KeyboardInterrupt``,
``SystemExit`` and ``MemoryError`` as they are, any other as the ``__cause__`` of the
``TypeError`` (or, in a configuration, of the ``ConfigError``).
"""

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Final, Self, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "ELECTROMECHANICAL",
    "MAX_NODES",
    "MAX_ORDER",
    "TERM_NAMES",
    "Controller",
    "StepRecord",
    "__version__",
    "_noop",
    "preset_config",
    "validate_config",
]

__version__: Final[str]
"""Version of the compiled extension (the crate version)."""

MAX_ORDER: Final[int]
"""Largest system order ``n`` a :class:`Controller` accepts (8)."""

MAX_NODES: Final[int]
"""Largest number of RBF nodes per network (64)."""

TERM_NAMES: Final[tuple[str, ...]]
"""Names of the per-stage terms of a step, in the order of the first
rows of :attr:`StepRecord.array` (the keys of :attr:`Controller.terms` but ``u``)."""

ELECTROMECHANICAL: Final[dict[str, float]]
"""Constants of the electromechanical plant (see ``docs/law.md`` §10.2), SI units: ``J``,
``m``, ``M0``, ``L0``, ``R0``, ``B0``, ``L``, ``R``, ``Kt``, ``KB``, ``G``, the derived
``Dm``, ``Bm``, ``Nm``, and the current bound ``I_max`` [A]."""

def validate_config(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """Validate a configuration dict and return it normalised.

    The one validation of a configuration: the same rules, in the same order and with the
    same messages, as :meth:`Controller.from_config` (see ``docs/law.md`` §15.1).

    Parameters
    ----------
    cfg : Mapping
        Configuration in the schema of ``docs/law.md`` §15.1.

    Returns
    -------
    dict
        ``Controller.from_config(cfg).to_config()``: keys in canonical order, numbers as
        ``float`` (``order`` an ``int``), lists as ``list``, ``mode`` filled in, every RBF
        network with its explicit ``centers`` (a compact entry is expanded).

    Raises
    ------
    fxtc.errors.ConfigError
        The first rule broken; ``field``, ``index`` and ``value`` locate it.
    TypeError
        If `cfg` is not a mapping.
    """

def preset_config(name: str, mode: str = "paper") -> dict[str, Any]:
    """Return the configuration dict of one of the core's presets.

    Parameters
    ----------
    name : {"example_a", "electromechanical"}
        The preset: Example A (74) or the electromechanical system (77), with the gains of
        ``docs/law.md`` §13.
    mode : {"paper", "compensated"}, optional
        Control-law mode.

    Returns
    -------
    dict
        The configuration, as :meth:`Controller.to_config` writes it.

    Raises
    ------
    fxtc.errors.ConfigError
        An unknown preset (field ``"preset"``) or mode (field ``"mode"``).
    """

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
    """Neuroadaptive fixed-time barrier backstepping controller (``docs/law.md`` §8, §9, §15).

    Build it with :meth:`from_config` (or ``Controller(cfg)``) from a configuration dict in
    the schema of ``docs/law.md`` §15.1, then call :meth:`step` once per sample.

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
            Configuration in the schema of ``docs/law.md`` §15.1.

        Returns
        -------
        Controller
            A new controller in its initial state.
        """

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> Controller:
        """Build a controller from a configuration dict (``docs/law.md`` §15.1).

        Parameters
        ----------
        cfg : Mapping
            Keys ``order`` (int, 1 to :data:`MAX_ORDER`), ``mode`` (``"paper"``, the default,
            or ``"compensated"``), ``filter_init`` (``"virtual"``, the default:
            ``s_i(0) = varrho_{i-1}(0)``, or ``"state"``: ``s_i(0) = x_i(0)``, see
            ``docs/law.md`` §3; written by :meth:`to_config` only when not the default),
            ``discretisation`` (``"explicit"``, the default, or ``"implicit"``, see
            ``docs/law.md`` §8.1; likewise written only when not the default),
            ``alpha`` in (0, 1), ``beta > 1``, ``b > 0``, the lists
            ``kb, c1, c2, c3, a, gamma`` (``n`` numbers > 0), ``r`` and ``theta0`` (``n``
            numbers >= 0), ``tau`` (``n - 1`` numbers > 0) and ``rbf``: ``n`` mappings
            ``{"centers": l_i rows of d_i numbers, "width": > 0}`` with ``d_1 = 3``,
            ``d_i = i + 2`` and ``l_i <= MAX_NODES``, or in the compact form
            ``{"nodes": l_i, "low": lo, "high": hi, "width": > 0}`` (``l_i`` centres
            ``c_j [1, ..., 1]``, ``c_j`` evenly spaced from ``lo`` to ``hi``), or one compact
            mapping for every stage. Lists may be lists, tuples or NumPy arrays. Unknown keys
            are refused.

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
        out: StepRecord | None = None,
    ) -> float:
        """Compute the control of one sample and advance the state (``docs/law.md`` §15.2).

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
            Time to the next sample, finite, ``> 0`` and at most ``1/(2 max_i r_i)`` [s]
            (a longer explicit Euler step would take an estimate below 0).
        out : StepRecord, optional
            A record made for this controller's order, filled in place with every term of
            the step and the state after it (no allocation).

        Returns
        -------
        float
            The control ``u = varrho_n``, to be held over ``[t_k, t_k + dt)``.

        Raises
        ------
        fxtc.errors.InputError
            `x` of the wrong shape (``"x: expected shape (2,), got (3,)"``), a non-finite
            input, an invalid `dt`, or a record of another order; ``argument`` names the
            input.
        fxtc.errors.BarrierViolation
            ``|z_i| >= kb_i`` or ``z_i`` not finite (``stage`` is 1-based).
        fxtc.errors.NumericalError
            The law overflowed to a non-finite value.
        TypeError
            An argument is not a number (or `x` not a sequence or array of numbers).
        RuntimeError
            The controller is in use by :meth:`step_batch` in another thread.
        """

    def update(
        self,
        state: npt.ArrayLike,
        x: npt.ArrayLike,
        xd: float,
        xd_dot: float,
        xd_ddot: float,
        dt: float,
    ) -> tuple[float, npt.NDArray[np.float64]]:
        """Compute one sample from a given state, without touching the controller.

        The pure form of :meth:`step`: ``c.update(c.get_state(), *args)`` returns the control
        ``c.step(*args)`` would return and the state it would leave, and `c` is unchanged.

        Parameters
        ----------
        state : array_like
            ``(2n,)`` state vector as written by :meth:`get_state`.
        x : array_like
            Measured state, shape ``(n,)``.
        xd : float
            Reference ``xd(t_k)``.
        xd_dot : float
            Reference velocity ``xd_dot(t_k)``.
        xd_ddot : float
            Reference acceleration.
        dt : float
            Time to the next sample, finite and ``> 0`` [s].

        Returns
        -------
        tuple of (float, numpy.ndarray)
            The control ``u`` and the ``(2n,)`` state vector after the sample.

        Raises
        ------
        fxtc.errors.InputError
            A bad `state` (``argument`` is ``"state"``) or a bad input, as for :meth:`step`.
        fxtc.errors.BarrierViolation
            As for :meth:`step`.
        fxtc.errors.NumericalError
            As for :meth:`step`.
        TypeError
            An argument is not numeric.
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
            ``u`` ``(K,)``; ``z``, ``varrho`` ``(K, n)`` of each sample; ``theta_hat``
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
            An argument is not a real number or real-valued array (the rules of
            :meth:`step`: no strings, bytes, complex, bool or datetime values, no masked
            arrays).
        MemoryError
            The batch does not fit in memory (nothing is computed).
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
        """Tuple of int: The number of RBF nodes of each stage, ``(l_1, ..., l_n)``."""

    @property
    def terms(self) -> dict[str, Any]:
        """dict: Every term of the law at the last successful step.

        ``(n,)`` arrays ``z, varrho, xi, d, p, w, s, s_dot, ydot, barrier_margin, theta_hat,
        theta_hat_dot, fixed_time_alpha, fixed_time_beta, coupling, nn, robust,
        compensation`` (stage ``i`` at index ``i - 1``; ``theta_hat`` is the estimate *used*
        in that step) and the float ``u``. All zeros before any step. Each read builds new
        arrays; :class:`StepRecord` is the allocation-free form.
        """

    def reset(self) -> None:
        """Return to the state right after construction (and forget the last output)."""

    def to_config(self) -> dict[str, Any]:
        """Return the configuration as a dict in the schema of ``docs/law.md`` §15.1.

        Returns
        -------
        dict
            Keys in canonical order, numbers as ``float`` (``order`` an ``int``), lists as
            ``list``, centres as lists of rows (the explicit form, also for a controller
            built from the compact ``{nodes, low, high, width}`` form).
            ``Controller.from_config(c.to_config())`` builds an identical controller.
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
            ``(2n,)`` finite numbers, the first one 0 or 1, the estimates ``>= 0``.

        Raises
        ------
        fxtc.errors.InputError
            Wrong length, a non-finite entry, a negative estimate or a bad flag; nothing
            changes.
        TypeError
            If `state` is not a sequence or array of numbers.
        """

    def fixed_time_bound(
        self,
        nbar: npt.ArrayLike,
        theta: float = 0.5,
        varsigma: float | None = None,
        vbar: float = 1.0,
        *,
        eps: float | npt.ArrayLike = 0.0,
        theta_ideal: float | npt.ArrayLike = 0.0,
    ) -> dict[str, Any]:
        """Compute the fixed-time bound (73) and the residual set (70)-(72) (``docs/law.md`` §7).

        ``T_max`` (73), ``Delta`` (70), ``V_inf`` (71) and the tracking bound (72).

        The core's ``FixedTimeBound`` computes every figure; ``Delta`` and what follows from
        it need assumed values of the unknown NN error bounds ``eps_i`` and ideal parameters
        ``Theta_i`` (both 0 by default, which gives the part of ``Delta`` that holds whatever
        they are).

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
        eps : float or array_like, optional
            Assumed NN error bounds ``eps_i >= 0``: one number for every stage or ``n``
            numbers (default 0).
        theta_ideal : float or array_like, optional
            Assumed ideal parameters ``Theta_i >= 0``, one or ``n`` numbers (default 0).

        ``theta``, ``varsigma``, ``vbar`` and a scalar ``eps`` or ``theta_ideal`` follow the
        real-number rules of :meth:`step`: ``bool``, ``Decimal``, ``str`` and 0-d arrays are
        a ``TypeError``.

        Returns
        -------
        dict
            ``t_max``, ``t_max_paper`` (the paper's printed (73)), ``lambda1``, ``lambda2``,
            ``mu`` (``(n-1,)`` array), ``p``, ``k`` (int), ``delta`` (``Delta`` of (70)),
            ``v_inf`` (``V_inf`` of (71)), ``z1_bound`` (the bound
            ``kb_1 sqrt(1 - exp(-2 V_inf))`` of (72) on ``|z_1|`` after ``T_max``; equal to
            ``kb_1`` when the bound says nothing), and the constants used: ``theta``,
            ``varsigma``, ``vbar``, ``nbar``, ``eps`` and ``theta_ideal`` (``(n,)`` arrays).

        Raises
        ------
        fxtc.errors.InputError
            A constant out of range (``argument`` names it), `nbar`, `eps` or `theta_ideal`
            of the wrong length, or a negative or non-finite `eps`/`theta_ideal` entry.
        fxtc.errors.ConfigError
            ``r_i = 0`` (no leakage, field ``"r"``) or a filter too slow for the bound
            (``mu_j <= 0``, field ``"tau"``).
        TypeError
            An argument that is not a real number (or a sequence of them).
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

@final
class StepRecord:
    """A preallocated record of one step, filled in place by ``step(..., out=record)``.

    Every attribute is a NumPy array owned by the record (a view of :attr:`array`, the same
    object on every read), overwritten by each step that records into it, so a loop that
    records every sample allocates nothing. Copy an array to keep its values.

    Parameters
    ----------
    controller : Controller
        The controller whose order the record is sized for.

    Notes
    -----
    Per-stage terms (``(n,)`` arrays, stage ``i`` at index ``i - 1``) have the names of
    :attr:`Controller.terms`, except that the estimate *used* in the step is
    :attr:`theta_hat_used`; :attr:`theta_hat` and :attr:`filter_state` are the state *after*
    the step, as :attr:`Controller.theta_hat` and :attr:`Controller.filter_state`. Before the
    first recorded step every value is zero. A step that fails leaves the record as it was.
    """

    def __new__(cls, controller: Controller) -> Self:
        """Make a record sized for `controller`.

        Parameters
        ----------
        controller : Controller
            The controller whose order the record is sized for.

        Returns
        -------
        StepRecord
            A record of zeros.
        """

    @property
    def u(self) -> float:
        """float: The control ``u`` of the recorded step."""

    @property
    def order(self) -> int:
        """int: The order ``n`` the record is sized for."""

    @property
    def filled(self) -> bool:
        """bool: Whether a step has been recorded."""

    @property
    def array(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(20, n)`` storage: the 18 terms, ``theta_hat``, ``filter_state``."""

    @property
    def terms(self) -> dict[str, Any]:
        """dict: The 18 term arrays keyed as :attr:`Controller.terms` (views) and ``u``."""

    @property
    def theta_hat(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` estimates ``Theta_hat_i`` after the step."""

    @property
    def filter_state(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n-1,)`` filter states ``s_2 .. s_n`` after the step."""

    @property
    def z(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` error surfaces ``z_i``."""

    @property
    def varrho(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` virtual controls ``varrho_i`` (``u = varrho_n``)."""

    @property
    def xi(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` ``xi_i = z_i / D_i``."""

    @property
    def d(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` barrier denominators ``D_i = kb_i^2 - z_i^2``."""

    @property
    def p(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` ``P_i = Phi_i(Z_i)^T Phi_i(Z_i)``."""

    @property
    def w(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` filter errors ``w_i = s_i - varrho_{i-1}`` (0 for stage 1)."""

    @property
    def s(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` filter outputs ``s_i`` used in the step (0 for stage 1)."""

    @property
    def s_dot(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` filter derivatives ``s_i_dot`` (0 for stage 1)."""

    @property
    def ydot(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` ``ydot_i``: ``xd_dot`` for stage 1, ``s_i_dot`` otherwise."""

    @property
    def barrier_margin(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` margins ``kb_i - |z_i|``."""

    @property
    def theta_hat_used(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` estimates ``Theta_hat_i`` used in the step."""

    @property
    def theta_hat_dot(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` estimate derivatives ``Theta_hat_i_dot``."""

    @property
    def fixed_time_alpha(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` ``-c_i1 sgn(z_i)|z_i|^alpha D_i^((1-alpha)/2)``."""

    @property
    def fixed_time_beta(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` ``-c_i2 sgn(z_i)|z_i|^(2beta-1) D_i^(1-beta)``."""

    @property
    def coupling(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` coupling terms ``-(D_i/D_{i-1}) z_{i-1}`` (0 for stage 1)."""

    @property
    def nn(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` NN terms ``-(b Theta_hat_i/(2 a_i^2)) xi_i P_i``."""

    @property
    def robust(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` robust terms ``-b c_i3 xi_i``."""

    @property
    def compensation(self) -> npt.NDArray[np.float64]:
        """numpy.ndarray: ``(n,)`` compensation ``ydot_i - [i<n] xi_i/2`` (0 in paper mode)."""

# ------------------------------------------------------------------ many runs (internal)

__all__ += ["_CompiledRuns", "_ControllerBank", "_Recorder", "_baseline_cpu_only", "_libm_exp"]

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
    """One controller recording a closed-loop run of :func:`fxtc.simulate` (internal).

    Every signal of every sample goes into rows reserved at construction. On a plant
    written in Python, the loop of :func:`fxtc.simulate` calls :meth:`step` once per
    sample; on a plant the binding compiles (:meth:`compiled`), :meth:`advance` runs the
    samples with the operations of that loop (same bits).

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
            An empty recorder, stepped from Python.
        """

    @staticmethod
    def compiled(
        cfg: Mapping[str, Any],
        state: npt.NDArray[np.float64],
        plant: tuple[Any, ...],
        fault: tuple[Any, ...],
        reference: tuple[float, float, float, float],
        x0: Sequence[float],
        steps: int,
        dt: float,
        substeps: int,
    ) -> _Recorder:
        """Build a recorder that advances on a compiled plant, with ``steps + 1`` rows.

        The plant, its fault and the reference are the tuples of
        ``fxtc.ensemble_compiled.compiled_spec``.

        Parameters
        ----------
        cfg : Mapping
            Configuration (``Controller.to_config()``).
        state : numpy.ndarray
            Start state (``Controller.get_state()``).
        plant : tuple
            Plant description (as for ``_CompiledRuns``).
        fault : tuple
            The fault tree (scalar parameters).
        reference : tuple
            ``(amplitude, omega, phase, offset)`` of a :class:`fxtc.Sine`.
        x0 : sequence of float
            Initial physical state (``n_x`` values).
        steps : int
            Number of periods ``N`` (``N + 1`` samples are recorded).
        dt : float
            Sampling period [s].
        substeps : int
            RK4 steps per period.

        Returns
        -------
        _Recorder
            The run at sample 0.

        Raises
        ------
        fxtc.errors.ConfigError
            If ``cfg`` is not a valid configuration.
        fxtc.errors.InputError
            If ``state`` is not a valid state of that controller, ``x0`` does not have the
            plant's ``n_x`` values, ``steps + 1`` rows cannot be indexed, or the plant or
            fault tuple is not one the binding knows.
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

        Raises
        ------
        fxtc.errors.InputError
            If the recorder is full or advances on a compiled plant.
        """

    def advance(self, k1: int, tick: Callable[[int], object] | None = None) -> bool:
        """Run the samples up to ``k1 - 1`` on the compiled plant, in blocks (GIL released).

        Between blocks, signals are checked (a ``KeyboardInterrupt`` leaves the samples of
        the blocks done recorded) and ``tick`` is called with the number of samples of the
        block.

        Parameters
        ----------
        k1 : int
            One past the last sample to run (at most ``N + 1``).
        tick : callable, optional
            ``tick(samples)``, e.g. a progress bar's ``update``.

        Returns
        -------
        bool
            Whether the run goes on (not stopped, not at its end).

        Raises
        ------
        fxtc.errors.InputError
            If the recorder has no compiled plant.
        """

    @property
    def rows(self) -> int:
        """int: Number of rows recorded."""

    def stopped(self) -> tuple[str, int, Any] | None:
        """Return why the run on the compiled plant stopped.

        Returns
        -------
        tuple or None
            ``None`` if it has not stopped (or has no compiled plant), else
            ``(kind, k, error)``: ``("step", k, exc)`` (the controller's step of sample
            ``k`` raised ``exc``), ``("plant", k, None)`` (the integration over period ``k``
            failed with a math domain error), ``("reference", k, None)`` (the reference
            failed at sample ``k`` with a math domain error) or ``("full", k, exc)``.
        """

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

@final
class _CompiledRuns:
    """Many closed loops of a compiled plant (internal; used by :func:`fxtc.simulate_many`).

    The plant, its fault and the reference are described by tuples built by
    ``fxtc.ensemble``; every run advances with the operations of :func:`fxtc.simulate`.

    Parameters
    ----------
    bank : _ControllerBank
        The controllers (taken over: the bank is empty afterwards).
    plant : tuple
        ``("example_a",)`` or ``("electromechanical", bm, nm, inv_dm, inv_l, kb_emf, r,
        l_dm, disturbances)``, optionally followed by ``dm, l_dm`` assumed by the controller's
        coordinates (measure ``x3 / dm``, actuate ``l_dm u``; the dynamics keep the others).
    fault : tuple
        The fault tree.
    reference : tuple
        ``(amplitude, omega, phase, offset)`` of a :class:`fxtc.Sine`.
    x0 : numpy.ndarray
        ``(M, n_x)`` initial states.
    steps : int
        Number of periods ``N``.
    dt : float
        Sampling period [s].
    substeps : int
        RK4 steps per period.
    end : numpy.ndarray
        ``(M,)`` settling-window ends.
    every : int
        Record every ``every``-th sample (0: none).
    effort_from : int, optional
        First sample of the window of the total variation and the sum of squares of ``v``
        (default 0: every sample).
    noise : numpy.ndarray, optional
        ``(M, N + 1, 3)`` offsets added to the physical state of every run and sample before
        it is measured (measurement noise; default none).
    """

    def __new__(
        cls,
        bank: _ControllerBank,
        plant: tuple[Any, ...],
        fault: tuple[Any, ...],
        reference: tuple[float, float, float, float],
        x0: npt.NDArray[np.float64],
        steps: int,
        dt: float,
        substeps: int,
        end: npt.NDArray[np.float64],
        every: int,
        effort_from: int = 0,
        noise: npt.NDArray[np.float64] | None = None,
    ) -> Self:
        """Take over the bank's controllers and set up the runs.

        Parameters
        ----------
        bank : _ControllerBank
            The controllers.
        plant : tuple
            Plant description.
        fault : tuple
            Fault tree.
        reference : tuple
            Sine parameters.
        x0 : numpy.ndarray
            Initial states.
        steps : int
            Periods.
        dt : float
            Sampling period.
        substeps : int
            RK4 steps per period.
        end : numpy.ndarray
            Settling-window ends.
        every : int
            Recording stride.
        effort_from : int, optional
            First sample of the effort window.
        noise : numpy.ndarray, optional
            Measurement offsets ``(M, N + 1, 3)``.

        Returns
        -------
        _CompiledRuns
            The runs at sample 0.
        """

    def advance(self, k1: int) -> None:
        """Advance every run from the next sample up to sample ``k1 - 1`` (GIL released).

        The first call starts at sample 0; each call goes on where the last one stopped.

        Parameters
        ----------
        k1 : int
            One past the last sample to run (at most ``N + 1``).
        """

    def finish(self, bank: _ControllerBank) -> dict[str, npt.NDArray[Any]]:
        """Hand back the controllers as a bank, and the per-run plant figures.

        Parameters
        ----------
        bank : _ControllerBank
            The bank this object was built from (it gets its runs back).

        Returns
        -------
        dict
            ``vmin``, ``vmax`` ``(M,)``, ``peak`` ``(M, n_x)``, ``failed_at`` ``(M,)`` (sample
            whose integration failed, or -1), ``tv``, ``sumsq`` and ``effort_samples``
            ``(M,)`` (``sum |v_k - v_(k-1)|``, ``sum v_k^2`` and the sample count over the
            samples ``k >= effort_from``), and ``x``, ``v``, ``z`` records ``(M, K, .)``
            (empty without recording).
        """

def _baseline_cpu_only(on: bool) -> bool:
    """Run the bank and the compiled loops in their baseline x86-64 copy, or in the best one.

    The hot loops of :class:`_ControllerBank` and :class:`_CompiledRuns` have a baseline
    copy and an AVX2 + FMA copy, which the CPU chooses; both give the same bits. With
    ``on``, every thread runs the baseline copy, so that tests can compare the two on one
    machine.

    Parameters
    ----------
    on : bool
        ``True``: the baseline copy; ``False``: the best copy the CPU has (the default).

    Returns
    -------
    bool
        The previous setting.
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
