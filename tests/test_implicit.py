"""The implicit discretisation (``docs/law.md`` §8.1): schema, oracle agreement, h -> 0."""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

import fxtc
import numpy as np
import pytest
from controller_cases import example_a, vector_inputs
from fxtc._implicit import implicit_root
from fxtc.config import dump_config, load_config
from fxtc.errors import ConfigError
from fxtc.reference import ReferenceController


def _implicit(mode: str = "compensated") -> dict[str, Any]:
    cfg = example_a(mode)
    cfg["discretisation"] = "implicit"
    return cfg


def test_schema_default_round_trip_and_refusal(tmp_path: Path) -> None:
    explicit = fxtc.Controller.from_config(example_a())
    assert "discretisation" not in explicit.to_config()
    cfg = _implicit()
    ctrl = fxtc.Controller.from_config(cfg)
    assert ctrl.to_config()["discretisation"] == "implicit"
    for suffix in (".toml", ".json"):
        path = dump_config(cfg, tmp_path / f"c{suffix}")
        assert load_config(path) == ctrl.to_config()
    with pytest.raises(ConfigError, match="discretisation") as err:
        fxtc.Controller.from_config({**cfg, "discretisation": "trapezoidal"})
    assert err.value.field == "discretisation"
    assert isinstance(err.value, ValueError)
    assert ReferenceController(cfg).discretisation == "implicit"


@pytest.mark.parametrize("mode", ["paper", "compensated"])
def test_oracle_agrees_with_the_core(mode: str) -> None:
    cfg = _implicit(mode)
    core = fxtc.Controller.from_config(cfg)
    oracle = ReferenceController(cfg)
    for x, xd, xd_dot, xd_ddot, dt in vector_inputs("example_a_compensated"):
        u = core.step(x, xd, xd_dot, xd_ddot, dt)
        v = oracle.step(x, xd, xd_dot, xd_ddot, dt)
        assert u == pytest.approx(v, rel=1e-10, abs=1e-11)
        np.testing.assert_allclose(core.varrho, oracle.varrho, rtol=1e-10, atol=1e-11)
        np.testing.assert_allclose(core.theta_hat, oracle.theta_hat, rtol=1e-10, atol=1e-13)


def test_implicit_differs_from_explicit_and_tends_to_it_linearly() -> None:
    diffs = []
    for h in (1e-3, 1e-4, 1e-5, 1e-6):
        u_i = fxtc.Controller.from_config(_implicit()).step([0.2, -0.3], 0.0, 0.5, 0.0, h)
        cfg = example_a("compensated")
        u_e = fxtc.Controller.from_config(cfg).step([0.2, -0.3], 0.0, 0.5, 0.0, h)
        diffs.append(abs(u_i - u_e))
    assert diffs[0] > 0.0
    for a, b in itertools.pairwise(diffs):
        assert b <= 0.12 * a, diffs


def test_root_solves_its_equation_with_the_sign_of_c() -> None:
    gains = (0.6, 2.0, 3.0, 0.5)
    for c in (-0.7, -0.1, -1e-9, 0.0, 1e-12, 0.3, 5.0):
        for h in (1e-4, 1e-2):
            y = implicit_root(c, h, gains, 0.6, 3.0)
            assert abs(y) < 0.6 and abs(y) <= abs(c)
            assert y == 0.0 or math.copysign(1.0, y) == math.copysign(1.0, c)
