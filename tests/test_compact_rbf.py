"""The compact RBF form ``{nodes, low, high, width}`` (``docs/configuration.md``).

A diagonal grid of ``nodes`` centres from ``low`` to ``high`` in every input dimension of the
stage's network, built by the core's ``Rbf::diagonal``; accepted per stage or once for every
stage, in a dict, a TOML file, a JSON file and a scenario's ``[controller]`` table, through
the one validation path.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import fxtc
import fxtc._fxtc as ext
import pytest
from fxtc import config, presets
from fxtc.errors import ConfigError
from fxtc.scenario import scenario_from_dict

GRID = {"nodes": 11, "low": -5.0, "high": 5.0, "width": 2.0}


def explicit_third_order() -> dict[str, Any]:
    """The third-order example of docs/configuration.md with explicit centres."""
    return {
        "order": 3,
        "mode": "paper",
        "alpha": 0.6,
        "beta": 2.0,
        "b": 1.0,
        "kb": [0.5, 2.0, 20.0],
        "c1": [5.0, 10.0, 20.0],
        "c2": [1.0, 1.0, 1.0],
        "c3": [0.1, 0.1, 0.1],
        "a": [1.0, 1.0, 1.0],
        "gamma": [10.0, 10.0, 10.0],
        "r": [0.01, 0.01, 0.01],
        "tau": [0.01, 0.005],
        "theta0": [0.0, 0.0, 0.0],
        "rbf": [
            {"centers": presets.diagonal_centers(3, -5.0, 5.0), "width": 2.0},
            {"centers": presets.diagonal_centers(4, -5.0, 5.0), "width": 2.0},
            {"centers": presets.diagonal_centers(5, -20.0, 20.0), "width": 20.0},
        ],
    }


def compact_third_order() -> dict[str, Any]:
    cfg = explicit_third_order()
    cfg["rbf"] = [
        dict(GRID),
        dict(GRID),
        {"nodes": 11, "low": -20.0, "high": 20.0, "width": 20.0},
    ]
    return cfg


THIRD_ORDER_TOML = """
order = 3
mode = "paper"
alpha = 0.6
beta = 2.0
b = 1.0
kb = [0.5, 2.0, 20.0]
c1 = [5.0, 10.0, 20.0]
c2 = [1.0, 1.0, 1.0]
c3 = [0.1, 0.1, 0.1]
a = [1.0, 1.0, 1.0]
gamma = [10.0, 10.0, 10.0]
r = [0.01, 0.01, 0.01]
tau = [0.01, 0.005]
theta0 = [0.0, 0.0, 0.0]
rbf = [
    { nodes = 11, low = -5.0, high = 5.0, width = 2.0 },
    { nodes = 11, low = -5.0, high = 5.0, width = 2.0 },
    { nodes = 11, low = -20.0, high = 20.0, width = 20.0 },
]
"""


def test_compact_equals_expanded_per_stage() -> None:
    expanded = config.validate_config(explicit_third_order())
    assert config.validate_config(compact_third_order()) == expanded
    ctrl = fxtc.Controller.from_config(compact_third_order())
    assert ctrl.to_config() == expanded  # to_config writes the explicit centres
    assert ctrl.nodes == (11, 11, 11)
    ref = fxtc.Controller.from_config(explicit_third_order())
    x = [0.1, 0.0, 0.0]
    assert ctrl.step(x, 0.0, 0.5, 0.0, 1e-3) == ref.step(x, 0.0, 0.5, 0.0, 1e-3)


def test_one_entry_for_every_stage() -> None:
    cfg = presets.example_a_config()
    compact = {**cfg, "rbf": dict(GRID)}
    assert ext.validate_config(compact) == ext.validate_config(cfg)
    # Each stage gets its own input dimension: 3, then 4.
    rows = ext.validate_config(compact)["rbf"]
    assert [len(net["centers"][0]) for net in rows] == [3, 4]
    assert [len(net["centers"]) for net in rows] == [11, 11]


def test_the_forms_can_be_mixed_across_stages() -> None:
    cfg = presets.example_a_config()
    mixed = {**cfg, "rbf": [dict(GRID), cfg["rbf"][1]]}
    assert ext.validate_config(mixed) == ext.validate_config(cfg)


def test_diagonal_centers_is_the_same_grid() -> None:
    for low, high, count in ((-5.0, 5.0, 11), (-20.0, 20.0, 7), (0.1, 0.7, 64), (1.0, 2.0, 1)):
        cfg = fxtc.presets.example_a_config()
        net = {"nodes": count, "low": low, "high": high, "width": 1.0}
        cfg["rbf"] = [net, net]
        got = ext.validate_config(cfg)["rbf"]
        for stage, dim in ((0, 3), (1, 4)):
            want = presets.diagonal_centers(dim, low, high, count)
            assert got[stage]["centers"] == want, (low, high, count)


def test_toml_and_json_files(tmp_path: Path) -> None:
    expanded = config.validate_config(explicit_third_order())
    toml_path = tmp_path / "third_order.toml"
    toml_path.write_text(THIRD_ORDER_TOML, encoding="utf-8")
    assert config.load_config(toml_path) == expanded
    one = tmp_path / "one.toml"
    one.write_text(
        "\n".join(
            line for line in THIRD_ORDER_TOML.splitlines() if not line.startswith(("rbf", " ", "]"))
        ).replace(
            "order = 3", "order = 3\nrbf = { nodes = 11, low = -5.0, high = 5.0, width = 2.0 }"
        ),
        encoding="utf-8",
    )
    one_cfg = config.load_config(one)
    assert one_cfg["rbf"][:2] == expanded["rbf"][:2]
    json_path = tmp_path / "third_order.json"
    json_path.write_text(json.dumps(compact_third_order()), encoding="utf-8")
    assert config.load_config(json_path) == expanded
    # dump_config writes the explicit form, which reads back to the same configuration.
    out = config.dump_config(compact_third_order(), tmp_path / "dumped.toml")
    assert config.load_config(out) == expanded


def test_scenario_controller_table() -> None:
    doc = {"plant": {"preset": "example_a"}, "controller": {"rbf": dict(GRID)}}
    case = scenario_from_dict(doc)
    assert case.controller_config() == presets.example_a_config()
    doc = {"plant": {"preset": "example_a"}, "controller": {"rbf": {**GRID, "nodes": 65}}}
    with pytest.raises(ConfigError, match=r"rbf\[0\]\.nodes = 65: exceeds"):
        scenario_from_dict(doc).controller_config()


def with_net(net: Any) -> dict[str, Any]:
    cfg = presets.example_a_config()
    cfg["rbf"] = [net, cfg["rbf"][1]]
    return cfg


@pytest.mark.parametrize(
    ("net", "field", "message"),
    [
        (
            {**GRID, "nodes": 65},
            "rbf[0].nodes",
            "rbf[0].nodes = 65: exceeds this controller type's capacity 64",
        ),
        ({**GRID, "nodes": 2**200}, "rbf[0].nodes", "rbf[0].nodes = <int of 201 bits>: exceeds"),
        ({**GRID, "nodes": 0}, "rbf[0].nodes", "rbf[0].nodes = 0: must be > 0"),
        ({**GRID, "nodes": -2}, "rbf[0].nodes", "rbf[0].nodes = -2: must be > 0"),
        ({**GRID, "nodes": -(2**80)}, "rbf[0].nodes", "must be > 0"),
        ({**GRID, "nodes": 11.0}, "rbf[0].nodes", "rbf[0].nodes = 11.0: must be an integer"),
        ({**GRID, "nodes": True}, "rbf[0].nodes", "rbf[0].nodes = True: must be an integer"),
        ({**GRID, "nodes": "11"}, "rbf[0].nodes", "must be an integer"),
        ({**GRID, "low": float("nan")}, "rbf[0].low", "rbf[0].low = nan: must be finite"),
        ({**GRID, "high": float("inf")}, "rbf[0].high", "rbf[0].high = inf: must be finite"),
        ({**GRID, "low": -1e308, "high": 1e308}, "rbf[0].high", "rbf[0].high = 1e+308"),
        ({**GRID, "high": "5"}, "rbf[0].high", "rbf[0].high = '5': must be a real number"),
        ({**GRID, "width": 0.0}, "rbf[0].width", "rbf[0].width = 0.0: must be > 0"),
        ({k: v for k, v in GRID.items() if k != "low"}, "rbf[0].low", "rbf[0].low: missing"),
        ({**GRID, "step": 1.0}, "rbf[0].step", "rbf[0]: unknown key 'step'"),
        ({**GRID, "centers": [[0.0] * 3]}, "rbf[0].centers", "exclude each other"),
    ],
)
def test_errors_name_the_compact_field(net: Any, field: str, message: str) -> None:
    cfg = with_net(net)
    for entry in (ext.validate_config, fxtc.Controller.from_config, config.validate_config):
        with pytest.raises(ConfigError) as err:
            entry(cfg)
        assert message in str(err.value)
        assert err.value.field == field
        assert err.value.index == 0
        assert "\n" not in str(err.value) and len(str(err.value)) < 200


def test_one_entry_errors_and_structure() -> None:
    cfg = presets.example_a_config()
    with pytest.raises(ConfigError, match=r"rbf\[0\]\.nodes = 65"):
        ext.validate_config({**cfg, "rbf": {**GRID, "nodes": 65}})
    with pytest.raises(ConfigError, match="single object for every stage must be the compact form"):
        ext.validate_config({**cfg, "rbf": {"centers": [[0.0] * 3], "width": 1.0}})
    with pytest.raises(ConfigError, match=r"rbf: expected 2 entries, got 1"):
        ext.validate_config({**cfg, "rbf": [dict(GRID)]})


def test_a_huge_node_count_is_refused_without_building_anything() -> None:
    # O(1): the count is read as an integer, never expanded.
    cfg = with_net({**GRID, "nodes": 10**4000})
    with pytest.raises(ConfigError, match="exceeds this controller type's capacity 64"):
        ext.validate_config(cfg)


def test_the_documented_compact_example_equals_the_explicit_one() -> None:
    import re
    import tomllib

    doc = (Path(__file__).resolve().parents[1] / "docs" / "configuration.md").read_text(
        encoding="utf-8"
    )
    blocks = [tomllib.loads(b) for b in re.findall(r"```toml\n(.*?)```", doc, flags=re.S)]
    third = [b for b in blocks if b.get("order") == 3]
    explicit = [b for b in third if isinstance(b["rbf"][0], dict) and "centers" in b["rbf"][0]]
    compact = [b for b in third if isinstance(b["rbf"], list) and "nodes" in b["rbf"][0]]
    assert explicit and compact
    assert config.validate_config(compact[0]) == config.validate_config(explicit[0])
    assert config.validate_config(compact[0]) == config.validate_config(explicit_third_order())
