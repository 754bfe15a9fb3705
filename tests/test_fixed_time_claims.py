"""The fixed-time test (settling time against V(0), its slopes and classes) and the band
diagnostic's checks (monotone fall, zero crossing, several starts, alpha -> 1, regulation)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from fxtc import baselines
from fxtc.claims.band import (
    DEFAULT_BANDS,
    RUN_VERDICTS,
    band_diagnostic,
    fall_check,
    first_crossing,
    settling_times,
    time_per_efold,
)
from fxtc.claims.controllers import example_a_controllers
from fxtc.claims.settling import DEFAULT_V0, classify, settling_sweep, slopes


class Integrator:
    """``x_dot = u``: under ``u = -k x`` the error decays like ``e^{-k t}`` exactly."""

    def rhs(self, t: float, x: Any, u: float) -> list[float]:
        return [u]

    def rhs_many(self, t: float, X: npt.NDArray[Any], U: npt.NDArray[Any]) -> npt.NDArray[Any]:
        return U[:, None].copy()


def test_an_exponential_controller_gets_ln10_over_2k_per_decade_and_is_exponential() -> None:
    k, dt, band = 4.0, 1e-3, 1e-4
    ctrl = baselines.DSCBaseline([k], [], kb=[1.0])
    sweep = settling_sweep({"p": ctrl}, Integrator(), v0=DEFAULT_V0, band=band, t_end=3.0, dt=dt)
    d = sweep["controllers"]["p"]
    rate = -math.log(1.0 - k * dt) / dt  # the sampled loop: z_{k+1} = (1 - k dt) z_k
    want = math.log(10.0) / (2.0 * rate)  # t_c = ln(z0/band)/rate, V(0) = z0^2/2
    assert not d["barrier"] and d["decades"] > 3.0
    assert d["slope_lower"] == pytest.approx(want, rel=0.03)
    assert d["slope_upper"] == pytest.approx(want, rel=0.03)
    assert d["classification"] == "exponential"
    for z0, tc in zip(d["z1_0"], d["t_c"], strict=True):
        assert tc == pytest.approx(math.log(z0 / band) / rate, abs=2 * dt)


def test_slopes_and_classes_of_synthetic_settling_times() -> None:
    v = np.geomspace(1e-4, 1.0, 9)
    lv = np.log10(v)
    s_lo, s_hi, n_lo, n_hi = slopes(v, list(0.3 + 0.2 * lv))
    assert s_lo == pytest.approx(0.2) and s_hi == pytest.approx(0.2) and n_lo == n_hi == 5
    assert classify(s_lo, s_hi) == "exponential"
    level = 0.5 * (1.0 - np.exp(-3.0 * (lv + 4.0)))  # rises, then stays at 0.5
    assert classify(*slopes(v, list(level))[:2]) == "levels off"
    power = 0.5 * v**0.25  # finite time without the fixed-time term: t ~ V^p
    assert classify(*slopes(v, list(power))[:2]) == "grows faster than log V(0)"
    assert classify(0.2, 0.2, n_unsettled=1) == "does not settle from every start"
    assert classify(None, 0.2) == "inconclusive" and classify(-0.1, 0.0) == "inconclusive"
    gaps: list[float | None] = [None, None, None, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    assert slopes(v, gaps)[0] is None  # fewer than 3 settled runs in the lower half


def test_the_integral_baseline_is_not_classified_finite_or_fixed_time() -> None:
    ctrl = example_a_controllers()["integral"]
    sweep = settling_sweep({"integral": ctrl}, v0=DEFAULT_V0[::2], t_end=2.0, dt=1e-3)
    d = sweep["controllers"]["integral"]
    assert d["classification"] == "exponential"
    assert d["slope_upper"] / d["slope_lower"] > 0.5 and d["decades"] > 3.0
    assert all(tc is not None for tc in d["t_c"])


def test_settling_sweep_refuses_a_bad_v0() -> None:
    from fxtc.errors import ConfigError

    with pytest.raises(ConfigError, match="v0"):
        settling_sweep({}, v0=[1e-3, -1.0])


def _check(z1: npt.NDArray[np.float64], dt: float = 1e-4) -> dict[str, Any]:
    t = np.arange(z1.size) * dt
    bands = list(DEFAULT_BANDS[:13])  # 0.1 to 1e-3
    tc = settling_times(t, z1, bands)
    efold = time_per_efold(bands, tc)
    return fall_check(bands, tc, efold, first_crossing(t, z1), dt)


def test_fall_check_tells_exponential_finite_time_and_a_zero_crossing_apart() -> None:
    t = np.arange(30_000) * 1e-4
    assert _check(0.1 * np.exp(-5.0 * t))["verdict"] == "no fall"
    # |z|^(1 - alpha) falling linearly to 0 at 0.5 s (alpha = 0.6): a finite-time law
    finite = _check(0.1 * np.clip(1.0 - t / 0.5, 0.0, None) ** 2.5)
    assert finite["verdict"] == "falls before the first zero crossing"
    assert finite["monotone"] and finite["fall"] == pytest.approx(0.01**0.4, rel=0.2)  # ~ b^0.4
    # a linear error that crosses zero with a finite slope, overshoots to -0.02, then decays
    line = np.where(t <= 0.6, 0.1 * (1.0 - t / 0.5), -0.02 * np.exp(-10.0 * (t - 0.6)))
    crossing = _check(line)
    assert crossing["fall"] < 0.5 and not crossing["before_crossing"]
    assert crossing["verdict"] == "the fall reaches a zero crossing"
    wobble = 0.1 * np.exp(-5.0 * t) * (1.0 + 0.3 * np.sin(40.0 * t))
    assert _check(wobble)["verdict"] in ("no fall", "falls, not monotonically")
    assert first_crossing(t, 0.1 * np.exp(-t)) is None


def test_band_diagnostic_starts_cases_and_the_alpha_control() -> None:
    names = ("integral", "compensated", "compensated, alpha = 0.999")
    out = band_diagnostic(names, t_end=1.0, dt=1e-3)
    assert out["alpha_control"] == 0.999 and len(out["starts"]) >= 5
    for case in ("tracking", "regulation"):
        fams = out["cases"][case]
        assert set(fams) == set(names)
        assert not fams["integral"]["verdict"].startswith("finite-time"), case
        for d in fams.values():
            assert len(d["runs"]) == len(out["starts"])
            assert {r["verdict"] for r in d["runs"]} <= set(RUN_VERDICTS)
    with pytest.raises(KeyError):
        band_diagnostic(("nobody",), t_end=0.1, dt=1e-3)
