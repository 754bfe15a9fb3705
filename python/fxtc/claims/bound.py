"""The fixed-time bound of `docs/law.md` §7 in full: ``T_max``, ``Delta``, ``V_inf`` and (72).

``Controller.fixed_time_bound`` returns ``T_max`` and its ingredients (``lambda1``,
``lambda2``, ``mu``, ``p``, ``k``). The residual set needs ``Delta`` of (70), ``V_inf`` of
(71) and the tracking bound (72) as well; :func:`fixed_time_residual` evaluates them in
Python with the formulas of `docs/law.md` §7 (those of ``FixedTimeBound::delta``,
``v_inf`` and ``z1_bound`` in the core)::

    Delta_0 = sum_i [a_i^2/2 + eps_i^2/(4 b c_i3) + (b r_i/gamma_i) Theta_i^2] + (n-1) varsigma/2
    Delta   = Delta_0 + (2n-1) lambda_1 (1-p) p^(p/(1-p))
    V_inf   = min{ (Delta/((1-theta) lambda_1))^(2/(1+alpha)),
                   (K^(beta-1) Delta/((1-theta) lambda_2))^(1/beta) }
    (72)    |z_1| <= kb_1 sqrt(1 - exp(-2 V_inf))       for t >= T_max

``eps_i`` (NN error bounds) and ``Theta_i`` (ideal parameters) are unknown; the result gives
``Delta`` for the assumed values and the part that holds whatever they are
(``delta_floor``: ``eps = Theta = 0``). The last term of ``Delta`` converts the ``2n - 1``
estimate and filter components from ``-lambda_1 V`` to ``-lambda_1 V^p``: every rate
``r_i``, ``mu_j`` is at least ``lambda_1``, so only ``lambda_1`` is converted.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["fixed_time_residual"]


def _config(controller: Any) -> dict[str, Any]:
    if isinstance(controller, Mapping):
        return dict(controller)
    return dict(controller.to_config())


def fixed_time_residual(
    controller: Any,
    nbar: npt.ArrayLike,
    *,
    eps: Sequence[float] | float = 0.0,
    theta_ideal: Sequence[float] | float = 0.0,
    theta: float = 0.5,
    varsigma: float | None = None,
    vbar: float = 1.0,
) -> dict[str, Any]:
    """Evaluate ``T_max`` (73), ``Delta`` (70), ``V_inf`` (71) and the bound (72).

    Parameters
    ----------
    controller : fxtc.Controller or mapping
        The law (or its configuration).
    nbar : array_like
        ``n - 1`` trajectory bounds ``Nbar_j >= sup |d varrho_{j-1}/dt|``.
    eps : float or sequence of float, optional
        Assumed NN error bounds ``eps_i`` (default 0).
    theta_ideal : float or sequence of float, optional
        Assumed ideal parameters ``Theta_i`` (default 0).
    theta : float, optional
        ``theta`` of Lemma 2 (default 0.5).
    varsigma : float, optional
        Young constant; default ``max_j Nbar_j^2 tau_j`` (`docs/law.md` §7 recipe).
    vbar : float, optional
        Bound of each estimate and filter component (default 1).

    Returns
    -------
    dict
        ``t_max``, ``t_max_paper``, ``lambda1``, ``lambda2``, ``mu`` (list), ``p``, ``k``,
        ``varsigma``, ``delta_mu_term`` (the conversion term
        ``(2n-1) lambda_1 (1-p) p^(p/(1-p))``), ``v_inf_mu_term`` (``V_inf`` from it alone),
        ``delta_floor`` (``Delta`` at ``eps = Theta = 0``), ``v_inf_floor``,
        ``z1_bound_floor``, ``delta``, ``v_inf``, ``z1_bound`` (at the assumed values),
        ``kb1`` and ``z1_bound_over_kb1`` (1.0 means vacuous).

    Raises
    ------
    ValueError
        ``r_i = 0``, ``mu_j <= 0`` or constants out of range.
    """
    cfg = _config(controller)
    n = int(cfg["order"])
    alpha, beta, b = float(cfg["alpha"]), float(cfg["beta"]), float(cfg["b"])
    c1, c2, c3 = (np.asarray(cfg[k], dtype=np.float64) for k in ("c1", "c2", "c3"))
    a, gamma, r = (np.asarray(cfg[k], dtype=np.float64) for k in ("a", "gamma", "r"))
    tau = np.asarray(cfg.get("tau", []), dtype=np.float64)
    kb1 = float(cfg["kb"][0])
    nb = np.atleast_1d(np.asarray(nbar, dtype=np.float64))
    if nb.size != n - 1:
        raise ValueError(f"nbar: expected {n - 1} values, got {nb.size}")
    if not (0.0 < theta < 1.0) or not vbar > 0.0:
        raise ValueError(f"theta = {theta!r} must lie in (0, 1) and vbar = {vbar!r} be > 0")
    if np.any(r <= 0.0):
        raise ValueError("r: the bound needs leakage r_i > 0")
    if varsigma is None:
        varsigma = float(np.max(nb * nb * tau)) if n > 1 else 1.0
    if not varsigma > 0.0:
        raise ValueError(f"varsigma = {varsigma!r}: must be > 0")
    p = 0.5 * (1.0 + alpha)
    mu = 1.0 / tau - 0.5 - nb * nb / (2.0 * varsigma) if n > 1 else np.zeros(0)
    if np.any(mu <= 0.0):
        raise ValueError(f"mu = {mu.tolist()}: a filter is too slow for the bound (tau)")
    vpow = vbar ** (1.0 - beta)
    lambda1 = float(min(np.min(2.0**p * c1), np.min(r), np.min(mu, initial=math.inf)))
    lambda2 = float(
        min(np.min(2.0**beta * c2), np.min(r) * vpow, np.min(mu, initial=math.inf) * vpow)
    )
    k = 3 * n - 1
    kpow = k ** (beta - 1.0)
    t_max = 1.0 / (theta * lambda1 * (1.0 - p)) + kpow / (theta * lambda2 * (beta - 1.0))
    t_max_paper = 2.0 / (lambda1 * theta * (1.0 - alpha)) + 2.0 ** (beta - 1.0) / (
        lambda2 * theta * (beta - 1.0)
    )
    coeff = (1.0 - p) * p ** (p / (1.0 - p))
    mu_term = (2 * n - 1) * lambda1 * coeff

    def delta_of(e: Any, th: Any) -> float:
        ev = np.broadcast_to(np.asarray(e, dtype=np.float64), (n,))
        tv = np.broadcast_to(np.asarray(th, dtype=np.float64), (n,))
        d0 = float(np.sum(0.5 * a * a + ev * ev / (4.0 * b * c3) + b * r / gamma * tv * tv))
        d0 += (n - 1) * varsigma / 2.0
        return float(d0 + mu_term)

    def v_inf_of(delta: float) -> float:
        one = 1.0 - theta
        va = (delta / (one * lambda1)) ** (2.0 / (1.0 + alpha))
        vb = (kpow * delta / (one * lambda2)) ** (1.0 / beta)
        return float(min(va, vb))

    def z1_of(v: float) -> float:
        return kb1 * math.sqrt(-math.expm1(-2.0 * v))

    floor = delta_of(0.0, 0.0)
    delta = delta_of(eps, theta_ideal)
    v_floor, v_inf = v_inf_of(floor), v_inf_of(delta)
    return {
        "t_max": t_max,
        "t_max_paper": t_max_paper,
        "lambda1": lambda1,
        "lambda2": lambda2,
        "mu": mu.tolist(),
        "p": p,
        "k": k,
        "theta": theta,
        "varsigma": varsigma,
        "vbar": vbar,
        "nbar": nb.tolist(),
        "delta_mu_term": mu_term,
        "v_inf_mu_term": v_inf_of(mu_term),
        "delta_floor": floor,
        "v_inf_floor": v_floor,
        "z1_bound_floor": z1_of(v_floor),
        "eps": np.broadcast_to(np.asarray(eps, dtype=np.float64), (n,)).tolist(),
        "theta_ideal": np.broadcast_to(np.asarray(theta_ideal, dtype=np.float64), (n,)).tolist(),
        "delta": delta,
        "v_inf": v_inf,
        "z1_bound": z1_of(v_inf),
        "kb1": kb1,
        "z1_bound_over_kb1": z1_of(v_floor) / kb1,
    }
