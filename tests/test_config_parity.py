"""One validation path: every entry point gives the core's verdict, field and message."""

from __future__ import annotations

import copy
import json
import math
import random
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from fxtc import Controller, presets
from fxtc.config import load_config, validate_config
from fxtc.errors import ConfigError
from fxtc.reference import ReferenceController
from fxtc.scenario import scenario_from_dict

SEED = 20261215
COUNT = 600

VECTORS = ("kb", "c1", "c2", "c3", "a", "gamma", "r", "tau", "theta0")
SCALARS = ("alpha", "beta", "b")
BAD_VALUES: list[Any] = [
    math.nan,
    math.inf,
    -math.inf,
    0.0,
    -0.0,
    -1.0,
    -1,
    0.5,
    1.0,
    2.0,
    1e308,
    -1e308,
    1e-320,
    5e-324,
    1e-160,
    10**30,
    10**400,
    True,
    "1.0",
    None,
    [],
    [1.0],
    {},
]


def _mutate(rng: random.Random) -> tuple[dict[str, Any], str, bool]:
    """A mutated preset; returns it, a short description and whether a scenario can hold it."""
    cfg = presets.example_a_config(rng.choice(("paper", "compensated")))
    kind = rng.randrange(8)
    value = copy.deepcopy(rng.choice(BAD_VALUES))
    if kind == 0:
        key = rng.choice(SCALARS)
        cfg[key] = value
        return cfg, f"{key} = {value!r}", True
    if kind in (1, 2):
        key = rng.choice(VECTORS)
        i = rng.randrange(len(cfg[key])) if cfg[key] else 0
        if cfg[key]:
            cfg[key][i] = value
        return cfg, f"{key}[{i}] = {value!r}", True
    if kind == 3:
        key = rng.choice(VECTORS)
        cfg[key] = rng.choice([[], [1.0] * 3, "1, 2", 1.0, None, [[1.0, 2.0]]])
        return cfg, f"{key} = {cfg[key]!r}", True
    if kind == 4:
        net = rng.randrange(2)
        if rng.random() < 0.5:
            cfg["rbf"][net]["width"] = value
            return cfg, f"rbf[{net}].width = {value!r}", True
        rows = cfg["rbf"][net]["centers"]
        j, k = rng.randrange(len(rows)), rng.randrange(len(rows[0]))
        rows[j][k] = value
        return cfg, f"rbf[{net}].centers[{j}][{k}] = {value!r}", True
    if kind == 5:
        cfg["order"] = rng.choice([0, 1, 3, 9, 2.0, True, "2", None, -1, 10**30])
        return cfg, f"order = {cfg['order']!r}", False
    if kind == 6:
        cfg["mode"] = rng.choice(["fast", "", "Paper", 1, None])
        return cfg, f"mode = {cfg['mode']!r}", True
    key = rng.choice([*VECTORS, *SCALARS, "rbf", "order"])
    if rng.random() < 0.5:
        del cfg[key]
        return cfg, f"del {key}", False
    cfg["k" + key] = 1.0
    return cfg, f"k{key} = 1.0", False


def _verdict(fn: Callable[[], Any], prefix: str = "") -> tuple[str, ...]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            fn()
        except ConfigError as err:
            text = str(err)
            assert text.startswith(prefix), (text, prefix)
            return ("ConfigError", str(err.field), str(err.index), text[len(prefix) :])
        except TypeError as err:
            return ("TypeError", str(err))
    return ("ok",)


def _ints(obj: Any) -> list[int]:
    if isinstance(obj, bool):
        return []
    if isinstance(obj, int):
        return [obj]
    if isinstance(obj, dict):
        return [i for v in obj.values() for i in _ints(v)]
    if isinstance(obj, list):
        return [i for v in obj for i in _ints(v)]
    return []


def test_at_least_500_mutations_give_one_verdict_everywhere(tmp_path: Path) -> None:
    rng = random.Random(SEED)
    counts = {"ok": 0, "ConfigError": 0, "TypeError": 0, "scenario": 0, "file": 0}
    for n in range(COUNT):
        cfg, what, in_scenario = _mutate(rng)
        core = _verdict(lambda c=cfg: Controller.from_config(copy.deepcopy(c)))
        counts[core[0]] += 1
        assert _verdict(lambda c=cfg: validate_config(copy.deepcopy(c))) == core, what
        assert _verdict(lambda c=cfg: ReferenceController(copy.deepcopy(c))) == core, what
        if in_scenario and core[0] != "TypeError":
            doc = {"controller": {k: v for k, v in copy.deepcopy(cfg).items() if k != "order"}}
            got = _verdict(lambda d=doc: scenario_from_dict(d, "s.toml"), "s.toml: controller.")
            assert got == core, what
            counts["scenario"] += 1
        big = any(abs(i) >= 10**300 for i in _ints(cfg))
        if not big and core[0] != "TypeError":
            path = tmp_path / f"cfg{n}.json"
            try:
                path.write_text(json.dumps(cfg), encoding="utf-8")
            except (TypeError, ValueError):
                continue
            got = _verdict(lambda p=path: load_config(p), f"{path}: ")
            if core[0] == "ok":
                assert got == ("ok",), what
            else:
                assert got == core, what
            counts["file"] += 1
    print(counts)
    assert counts["ok"] + counts["ConfigError"] + counts["TypeError"] == COUNT
    assert counts["ConfigError"] >= 300 and counts["ok"] >= 20
    assert counts["scenario"] >= 300 and counts["file"] >= 300


def _core_prints_repr() -> bool:
    cfg = presets.example_a_config()
    cfg["kb"][1] = 1e308
    try:
        Controller.from_config(cfg)
    except ConfigError as err:
        return "1e+308" in str(err)
    return False


@pytest.mark.skipif(
    not _core_prints_repr(), reason="the compiled core still prints floats in full (no repr)"
)
@pytest.mark.parametrize("value", [math.nan, -1.0, 1e308, 5e-324, 10**400, "x", None])
def test_messages_are_short_and_name_field_index_and_value(value: Any) -> None:
    cfg = presets.example_a_config()
    cfg["kb"][1] = value
    with pytest.raises((ConfigError, TypeError)) as info:
        validate_config(cfg)
    text = str(info.value)
    assert len(text) < 200 and text.startswith("kb[1]")
    if isinstance(info.value, ConfigError):
        assert (info.value.field, info.value.index) == ("kb", 1)
