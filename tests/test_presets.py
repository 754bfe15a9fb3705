"""Preset gains (``docs/law.md`` §13) against the conformance vectors' configurations."""

from __future__ import annotations

from typing import Any

import pytest
from conftest import load_vector
from fxtc import plants, presets
from fxtc.config import validate_config
from fxtc.errors import ConfigError


@pytest.mark.parametrize(
    ("vector_name", "factory", "mode"),
    [
        ("example_a_paper", presets.example_a_config, "paper"),
        ("example_a_compensated", presets.example_a_config, "compensated"),
        ("electromechanical_paper", presets.electromechanical_config, "paper"),
    ],
)
def test_presets_equal_vector_configs(vector_name: str, factory, mode: str) -> None:
    expected = load_vector(vector_name)["config"]
    got = factory(mode)
    assert got == expected  # exact, including kb_3 = 20/Dm bit for bit
    assert validate_config(got) == got  # already normalised


def test_electromechanical_third_barrier_is_20A_in_controller_units() -> None:
    cfg = presets.electromechanical_config()
    dm = plants.Electromechanical().Dm
    assert cfg["kb"][2] == 20.0 / dm
    assert cfg["kb"][2] == pytest.approx(311.527, rel=1e-6)


def test_modes_differ_only_in_mode() -> None:
    for factory in (presets.example_a_config, presets.electromechanical_config):
        p, c = factory("paper"), factory("compensated")
        assert p["mode"] == "paper" and c["mode"] == "compensated"
        c["mode"] = "paper"
        assert p == c


def test_rbf_layout() -> None:
    cfg = presets.electromechanical_config()
    for i, net in enumerate(cfg["rbf"], start=1):
        assert len(net["centers"]) == 11
        assert all(len(row) == presets.rbf_input_dim(i) for row in net["centers"])
        assert all(len(set(row)) == 1 for row in net["centers"])  # diagonal nodes
    assert [row[0] for row in cfg["rbf"][0]["centers"]] == [float(v) for v in range(-5, 6)]
    assert [row[0] for row in cfg["rbf"][2]["centers"]] == [float(v) for v in range(-50, 51, 10)]
    assert [net["width"] for net in cfg["rbf"]] == [2.0, 2.0, 50.0]
    assert [presets.rbf_input_dim(i) for i in (1, 2, 3, 4)] == [3, 4, 5, 6]
    assert presets.diagonal_centers(2, 0.0, 1.0, 3) == [[0.0, 0.0], [0.5, 0.5], [1.0, 1.0]]
    assert presets.diagonal_centers(2, 0.5, 1.0, 1) == [[0.5, 0.5]]


def test_presets_return_fresh_objects() -> None:
    a = presets.example_a_config()
    a["kb"][0] = 9.0
    a["rbf"][0]["centers"][0][0] = 9.0
    b = presets.example_a_config()
    assert b["kb"][0] == 0.6 and b["rbf"][0]["centers"][0][0] == -5.0


def test_unknown_mode_is_rejected() -> None:
    with pytest.raises(ConfigError, match="mode"):
        presets.example_a_config("adaptive")
    with pytest.raises(ConfigError, match="mode"):
        presets.electromechanical_config("Paper")
    with pytest.raises(TypeError):
        presets.example_a_config(mode="paper", order=2)  # type: ignore[call-arg]


@pytest.mark.parametrize(
    ("builder", "order"), [(presets.example_a, 2), (presets.electromechanical, 3)]
)
@pytest.mark.parametrize("mode", ["paper", "compensated"])
def test_controller_builders(controller_cls: Any, builder, order: int, mode: str) -> None:
    ctrl = builder(mode)
    assert isinstance(ctrl, controller_cls)
    assert ctrl.order == order and ctrl.mode == mode
    assert ctrl.to_config() == presets.PRESETS[builder.__name__](mode)
