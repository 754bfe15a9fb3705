"""Exception hierarchy of fxtc.

Every error raised by fxtc derives from :class:`FxtcError`, and each also derives from the
builtin that fits it, so callers can write ``except ValueError`` without knowing fxtc:

=====================  ===========================  ==========================================
class                  builtin base                 raised when
=====================  ===========================  ==========================================
``ConfigError``        ``ValueError``               a configuration is invalid (construction)
``InputError``         ``ValueError``               a step input is non-finite, ``dt <= 0``,
                                                    or an array has the wrong shape
``BarrierViolation``   ``ArithmeticError``          ``|z_i| >= kb_i`` (the law is undefined)
``NumericalError``     ``ArithmeticError``          the law overflowed to a non-finite value
=====================  ===========================  ==========================================

:class:`FxtcWarning` (a ``UserWarning``) marks accepted but questionable input, such as
``alpha < 0.6`` (outside the range of the paper's Remark 4); its subclass
:class:`RunFailureWarning` says that many runs of :func:`fxtc.simulate_many` failed with the
same error of a plant callback.

After any of these the controller is exactly as it was before the failing call.
"""

from __future__ import annotations

__all__ = [
    "BarrierViolation",
    "ConfigError",
    "FxtcError",
    "FxtcWarning",
    "InputError",
    "NumericalError",
    "RunFailureWarning",
]


class FxtcError(Exception):
    """Base class of every error raised by fxtc."""


class ConfigError(FxtcError, ValueError):
    """An invalid controller or scenario configuration.

    Parameters
    ----------
    message : str
        Human-readable description naming the field, the index and the value.
    field : str or None
        Name of the offending field in the configuration schema (e.g. ``"kb"``).
    index : int or None
        0-based position inside the field, when the field is a list.
    value : object
        The offending value, when there is one.
    """

    def __init__(
        self,
        message: str,
        field: str | None = None,
        index: int | None = None,
        value: object = None,
    ) -> None:
        super().__init__(message)
        self.field = field
        self.index = index
        self.value = value


class InputError(FxtcError, ValueError):
    """An invalid input to ``step()``: non-finite value, bad ``dt`` or wrong array shape.

    Parameters
    ----------
    message : str
        Human-readable description naming the argument and the value or shape.
    argument : str or None
        Name of the offending argument (``"x"``, ``"xd"``, ``"dt"``, ...).
    """

    def __init__(self, message: str, argument: str | None = None) -> None:
        super().__init__(message)
        self.argument = argument


class BarrierViolation(FxtcError, ArithmeticError):
    """The error surface ``z_i`` reached its barrier ``kb_i`` (``|z_i| >= kb_i`` or non-finite).

    Parameters
    ----------
    stage : int
        1-based backstepping stage ``i`` of the violated barrier, as in the paper.
    z : float
        The value of ``z_i`` that was rejected.
    kb : float
        The barrier ``kb_i``.

    Notes
    -----
    ``index`` is an alias of ``stage``. Attributes added after construction (``row`` and
    ``partial`` from ``Controller.step_batch``) survive pickling.
    """

    def __init__(self, stage: int, z: float, kb: float) -> None:
        super().__init__(
            f"barrier violated at stage {stage}: |z_{stage}| = {abs(z)!r} >= kb_{stage} = {kb!r}"
        )
        self.stage = stage
        self.z = z
        self.kb = kb

    @property
    def index(self) -> int:
        """int: The 1-based stage ``i`` (an alias of :attr:`stage`)."""
        return self.stage

    def __reduce__(
        self,
    ) -> tuple[type[BarrierViolation], tuple[int, float, float], dict[str, object]]:
        return (type(self), (self.stage, self.z, self.kb), dict(self.__dict__))


class NumericalError(FxtcError, ArithmeticError):
    """The control law produced a non-finite value (overflow close to a barrier)."""


class FxtcWarning(UserWarning):
    """Warning category of fxtc: an accepted value that is outside the recommended range."""


class RunFailureWarning(FxtcWarning):
    """Several runs of :func:`fxtc.simulate_many` failed with the same error of a callback.

    The plant, its fault or ``measure``/``actuate`` raised the same error in many runs (each
    run's row records it): likely a bug of the model rather than an outcome.
    """
