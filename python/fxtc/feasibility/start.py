"""Whether the barrier law accepts one start, and starts built to be accepted."""

from __future__ import annotations

import copy
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from fxtc import _checks
from fxtc._docs import shared_parameters
from fxtc.errors import BarrierViolation, ConfigError, FxtcError, FxtcWarning, InputError
from fxtc.references import Reference, default_reference

if TYPE_CHECKING:
    pass


__all__ = [
    "Admissibility",
    "admissibility",
    "admissible_start",
    "barriers_from_state_bounds",
    "varrho_bounds",
]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Admissibility:
    """Whether a state can start the law, stage by stage.

    Parameters
    ----------
    x : tuple of float
        The state examined (controller coordinates).
    z : tuple of float
        ``z_i(0)`` per stage; NaN after the first refused stage (undefined there).
    kb : tuple of float
        The barriers ``kb_i``.
    margin : tuple of float
        ``kb_i - |z_i(0)|`` (NaN where ``z_i`` is).
    varrho : tuple of float
        ``varrho_i(0)`` per stage; NaN from the first refused stage on.
    admissible : bool
        The first sample is accepted: every margin is > 0 and the law is finite.
    stage : int or None
        1-based index of the first refused stage (``None`` if admissible or if the law
        failed numerically).
    suggestion : tuple of float or None
        For a refused state: the same ``x_1 .. x_{i-1}`` with ``x_j`` moved onto the surface
        ``z_j(0) = 0`` for every refused ``j`` (an admissible start when it is not ``None``).
    reason : str or None
        Why the state is refused, in words.
    """

    x: tuple[float, ...]
    z: tuple[float, ...]
    kb: tuple[float, ...]
    margin: tuple[float, ...]
    varrho: tuple[float, ...]
    admissible: bool
    stage: int | None = None
    suggestion: tuple[float, ...] | None = None
    reason: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-serialisable dict (NaN as ``None``).

        Returns
        -------
        dict
            The fields by name.
        """

        def clean(values: Sequence[float] | None) -> list[float | None] | None:
            if values is None:
                return None
            return [None if math.isnan(v) else v for v in values]

        return {
            "x": list(self.x),
            "z": clean(self.z),
            "kb": list(self.kb),
            "margin": clean(self.margin),
            "varrho": clean(self.varrho),
            "admissible": self.admissible,
            "stage": self.stage,
            "suggestion": clean(self.suggestion),
            "reason": self.reason,
        }

    def __str__(self) -> str:
        head = "admissible" if self.admissible else f"not admissible: {self.reason}"
        rows = [f"x = {list(self.x)}: {head}", "stage        z_i       kb_i     margin"]
        for i, (z, kb, m) in enumerate(zip(self.z, self.kb, self.margin, strict=True)):
            rows.append(f"{i + 1:5d} {z:10.4g} {kb:10.4g} {m:10.4g}")
        if self.suggestion is not None:
            rows.append(f"an admissible start nearby: {list(self.suggestion)}")
        return "\n".join(rows)


def _kb(controller: Any) -> list[float]:
    return [float(v) for v in controller.to_config()["kb"]]


@shared_parameters
def admissibility(
    controller: Any,
    x: Sequence[float],
    xd: float,
    xd_dot: float,
    xd_ddot: float = 0.0,
    *,
    dt: float = 1e-3,
) -> Admissibility:
    """Report whether the state ``x`` can start the law, and the margin of every stage.

    The first sample of a freshly reset copy of the controller is computed at ``x`` (the
    filters start at ``s_i(0) = varrho_{i-1}(0)``). When stage ``i`` is refused, ``z_i`` is
    the refused value and the stages before it are obtained by moving ``x_i`` onto the
    surface ``z_i = 0`` and trying again (stages ``j < i`` depend on ``x_1 .. x_j`` only).

    Parameters
    ----------
    controller : fxtc.Controller
        The controller (not changed; a copy is used).
    x : sequence of float
        State in controller coordinates, ``n`` numbers.
    xd : float
        Reference ``xd(0)``.
    xd_dot : float
        Reference velocity ``xd_dot(0)``.
    xd_ddot : float, optional
        Reference acceleration (checked, not used by the law; default 0).
    {dt/probe}

    Returns
    -------
    Admissibility
        Per stage ``z_i(0)``, ``kb_i``, the margin and ``varrho_i(0)``; whether the state can
        start; for a refused state, the first refused stage, the reason and a nearby
        admissible start.

    Raises
    ------
    fxtc.errors.InputError
        If ``x`` has the wrong length or an input is not finite.
    TypeError
        If an argument is not a number.

    Examples
    --------
    >>> import fxtc
    >>> rep = fxtc.admissibility(fxtc.presets.example_a(), [0.2, 0.9], 0.0, 0.5)
    >>> rep.admissible, rep.stage, round(rep.margin[1], 3)
    (False, 2, -0.6)
    >>> [round(v, 3) for v in rep.suggestion]
    [0.2, -0.7]
    """
    ctrl = copy.copy(controller)
    kb = _kb(ctrl)
    n = len(kb)
    xs = [float(v) for v in x]
    probe = list(xs)
    first: int | None = None
    z_first = math.nan
    reason: str | None = None
    ok = False
    for _ in range(n + 1):
        ctrl.reset()
        try:
            ctrl.step(probe, xd, xd_dot, xd_ddot, dt)
        except BarrierViolation as err:
            i = int(err.index)
            if first is None:
                first, z_first = i, float(err.z)
                reason = f"|z_{i}(0)| = {abs(z_first):.6g} >= kb_{i} = {kb[i - 1]:.6g} at stage {i}"
                if i >= 2:
                    reason += (
                        f" (z_{i}(0) = x_{i} - varrho_{i - 1}(0); "
                        f"varrho_{i - 1}(0) = {xs[i - 1] - z_first:.6g})"
                    )
            if not math.isfinite(float(err.z)) or i == 1:
                break
            probe[i - 1] -= float(err.z)
            continue
        except InputError:
            raise
        except FxtcError as err:
            reason = reason or f"{type(err).__name__}: {err}"
            break
        ok = True
        break
    zs = [math.nan] * n
    vr = [math.nan] * n
    last = n if first is None else first - 1  # stages known from a successful probe
    if ok:
        z_now = ctrl.z.tolist()
        v_now = ctrl.varrho.tolist()
        zs[:last] = z_now[:last]
        vr[:last] = v_now[:last]
    if first is not None:
        zs[first - 1] = z_first
    margin = [k - abs(z) for k, z in zip(kb, zs, strict=True)]
    admissible = ok and first is None
    if admissible and not all(m > 0.0 for m in margin):  # pragma: no cover - law refuses first
        admissible = False
    suggestion = tuple(probe) if (ok and first is not None) else None
    return Admissibility(
        x=tuple(xs),
        z=tuple(zs),
        kb=tuple(kb),
        margin=tuple(margin),
        varrho=tuple(vr),
        admissible=admissible,
        stage=first,
        suggestion=suggestion,
        reason=None if admissible else (reason or "the law refused the first sample"),
    )


@shared_parameters
def admissible_start(
    controller: Any,
    z1_0: float,
    reference: Reference | None = None,
    offsets: Sequence[float] | float = 0.0,
    dt: float = 1e-3,
    *,
    check: bool = True,
) -> list[float]:
    """Build an admissible start with ``z_1(0) = z1_0`` and ``z_i(0) = offset_i kb_i``.

    ``x_1(0) = xd(0) + z1_0`` and ``x_i(0) = varrho_{i-1}(0) + offset_i kb_i`` for ``i >= 2``
    (the filters start at ``s_i(0) = varrho_{i-1}(0)``). ``varrho_{i-1}(0)`` is obtained by
    probing a copy of the controller: one step is tried; if the probe is refused at stage
    ``i`` the value follows from the reported ``z_i`` of the
    :class:`~fxtc.errors.BarrierViolation`. The start is then checked with
    :func:`admissibility`.

    Parameters
    ----------
    controller : fxtc.Controller
        The controller (not changed).
    z1_0 : float
        Initial tracking error, ``|z1_0| < kb_1``.
    {reference/default, offsets, dt/probe}
    check : bool, optional
        Check the start with :func:`admissibility` (default). ``False`` returns it as built,
        for a caller that runs it and classifies a refusal itself; if an inner stage refuses
        the probe, the coordinates from that stage on are then 0.

    Returns
    -------
    list of float
        ``n`` numbers, the start in controller coordinates (for a plant with a ``measure``,
        map them back to physical units).

    Raises
    ------
    fxtc.errors.ConfigError
        If ``|z1_0| >= kb_1`` (``field = "z1_0"``), an offset is out of ``(-1, 1)`` or of the
        wrong count (``field = "offsets"``), or, with ``check``, the start built is refused
        (the message says at which stage and why).
    TypeError
        If ``z1_0`` is not a number.
    """
    z1 = _checks.finite(z1_0, "z1_0")
    kb = _kb(controller)
    if not abs(z1) < kb[0]:
        raise ConfigError(
            f"z1_0 = {z1!r}: |z1_0| must be < kb_1 = {kb[0]!r}", field="z1_0", value=z1
        )
    n = len(kb)
    given = [float(offsets)] * (n - 1) if isinstance(offsets, int | float) else offsets
    for i, o in enumerate(given):
        if not abs(float(o)) < 1.0:
            raise ConfigError(
                f"offsets[{i}] = {o!r}: must be in (-1, 1) (z_{i + 2}(0) = offset kb_{i + 2})",
                field="offsets",
                index=i,
                value=o,
            )
    offs = [float(o) for o in given]
    if len(offs) != n - 1:
        raise ConfigError(f"offsets: expected {n - 1} numbers, got {len(offs)}", "offsets")
    ref = default_reference(reference)
    r0 = ref(0.0)
    probe = copy.copy(controller)
    x = [float(r0[0]) + z1] + [0.0] * (n - 1)
    for i in range(1, n):
        value = _probe_varrho(probe, x, i, r0, dt)
        if value is None:
            break
        x[i] = value + offs[i - 1] * kb[i]
    if check:
        rep = admissibility(controller, x, *r0, dt=dt)
        if not rep.admissible:
            raise ConfigError(f"the start {x} built is not admissible: {rep.reason}", field="z1_0")
    return x


def _probe_varrho(
    controller: Any, x: list[float], i: int, ref: tuple[float, float, float], dt: float
) -> float | None:
    """``varrho_{i}(0)`` (0-based ``i - 1``) given ``x[:i]``; ``None`` if an earlier stage fails."""
    for trial in (0.0, 1e6):
        probe = [*x[:i], trial] + [0.0] * (len(x) - i - 1)
        controller.reset()
        try:
            controller.step(probe, *ref, dt)
        except BarrierViolation as err:
            if err.stage == i + 1:
                return trial - float(err.z)
            if err.stage <= i:
                return None
            continue  # a later stage refused: retry with a probe that fails at stage i + 1
        except FxtcError:
            return None
        return float(controller.varrho[i - 1])
    return None


def varrho_bounds(varrho: npt.ArrayLike) -> list[float]:
    """Return ``sup_t |varrho_i(t)|`` per stage from a recorded run.

    Parameters
    ----------
    varrho : array_like
        ``(K, n)`` virtual controls, e.g. :attr:`fxtc.SimulationResult.varrho`.

    Returns
    -------
    list of float
        ``n - 1`` bounds ``sup |varrho_1| .. sup |varrho_{n-1}|`` (the ones
        :func:`barriers_from_state_bounds` takes).
    """
    arr = np.asarray(varrho, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[0] == 0:
        raise ValueError(f"varrho must be (K, n) with K >= 1, got shape {arr.shape}")
    return [float(v) for v in np.max(np.abs(arr[:, :-1]), axis=0)]


def barriers_from_state_bounds(
    state_bounds: Sequence[float],
    reference_bound: float,
    varrho_bounds: Sequence[float] | None = None,
    *,
    strict: bool = False,
) -> list[float | None]:
    """Derive the barriers ``kb_i`` from state bounds ``kc_i`` where that can be done.

    ``x_1 = z_1 + xd``, so ``|z_1| < kb_1 = kc_1 - sup|xd|`` gives ``|x_1| < kc_1``. For
    ``i >= 2``, ``x_i = z_i + s_i`` and the filter output ``s_i`` stays within
    ``sup|varrho_{i-1}|``, so ``kb_i = kc_i - sup|varrho_{i-1}|`` gives ``|x_i| < kc_i``. But
    ``sup|varrho_{i-1}|`` depends on the gains, the barriers themselves and the start: it is
    not known before the run. With ``varrho_bounds`` (e.g. :func:`varrho_bounds` of a run)
    the ``kb_i`` follow, as a check of that run only (other barriers give another
    ``varrho``).

    Parameters
    ----------
    state_bounds : sequence of float
        ``kc_1 .. kc_n > 0`` in controller coordinates.
    reference_bound : float
        ``sup_t |xd(t)| >= 0``.
    varrho_bounds : sequence of float, optional
        ``sup |varrho_1| .. sup |varrho_{n-1}|`` (``n - 1`` numbers >= 0).
    strict : bool, optional
        Raise instead of warning when ``kb_2 .. kb_n`` cannot be derived.

    Returns
    -------
    list of float or None
        ``kb_1 .. kb_n``; ``None`` for a stage ``i >= 2`` without a ``varrho`` bound.

    Raises
    ------
    fxtc.errors.ConfigError
        If ``kc_1 <= sup|xd|`` (the reference itself leaves the constraint), or
        ``kc_i <= sup|varrho_{i-1}|``: the full-state guarantee cannot hold. Also with
        ``strict=True`` when ``varrho_bounds`` is missing, and for malformed arguments.

    Warns
    -----
    fxtc.errors.FxtcWarning
        Without ``varrho_bounds`` (for ``n >= 2``): ``kb_1`` alone guarantees ``|x_1| < kc_1``;
        no ``kb_i`` guarantees ``|x_i| < kc_i`` for ``i >= 2``.

    Examples
    --------
    >>> from fxtc.feasibility import barriers_from_state_bounds
    >>> barriers_from_state_bounds([1.5, 5.0], 1.0, [3.0])
    [0.5, 2.0]
    """
    kc = [_checks.finite(v, f"state_bounds[{i}]") for i, v in enumerate(state_bounds)]
    n = len(kc)
    if n == 0:
        raise ConfigError("state_bounds: at least one bound needed", field="state_bounds")
    for i, v in enumerate(kc):
        if v <= 0.0:
            raise ConfigError(
                f"state_bounds[{i}] = {v!r}: must be > 0", field="state_bounds", index=i
            )
    xd_sup = _checks.finite(reference_bound, "reference_bound")
    if xd_sup < 0.0:
        raise ConfigError(f"reference_bound = {xd_sup!r}: must be >= 0", field="reference_bound")
    kb: list[float | None] = [kc[0] - xd_sup]
    if kc[0] <= xd_sup:
        raise ConfigError(
            f"kc_1 = {kc[0]!r} <= sup|xd| = {xd_sup!r}: the reference leaves the state "
            "constraint, the full-state guarantee cannot hold",
            field="state_bounds",
            index=0,
        )
    if n == 1:
        return kb
    if varrho_bounds is None:
        msg = (
            f"kb_2 .. kb_{n} cannot be derived from the state bounds alone: |x_i| < kc_i for "
            "i >= 2 needs kb_i = kc_i - sup|varrho_(i-1)|, unknown before a run; the full-state "
            "guarantee holds for x_1 only (give varrho_bounds)"
        )
        if strict:
            raise ConfigError(msg, field="varrho_bounds")
        warnings.warn(msg, FxtcWarning, stacklevel=2)
        return kb + [None] * (n - 1)
    vb = [_checks.finite(v, f"varrho_bounds[{i}]") for i, v in enumerate(varrho_bounds)]
    if len(vb) != n - 1:
        raise ConfigError(
            f"varrho_bounds: expected {n - 1} numbers, got {len(vb)}", field="varrho_bounds"
        )
    for i, (c, b) in enumerate(zip(kc[1:], vb, strict=True)):
        if b < 0.0:
            raise ConfigError(
                f"varrho_bounds[{i}] = {b!r}: must be >= 0", field="varrho_bounds", index=i
            )
        if c <= b:
            raise ConfigError(
                f"kc_{i + 2} = {c!r} <= sup|varrho_{i + 1}| = {b!r}: the full-state guarantee "
                f"cannot hold for x_{i + 2}",
                field="state_bounds",
                index=i + 1,
            )
        kb.append(c - b)
    return kb
