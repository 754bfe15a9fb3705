"""``fxtc._fxtc.validate_config`` is the one validation path: it returns what
``Controller.from_config(cfg).to_config()`` returns, and refuses what it refuses with the same
exception, field, index, value and message."""

from __future__ import annotations

import copy
import math
import random
from typing import Any

import numpy as np
import pytest
from fxtc import presets
from fxtc._fxtc import Controller, preset_config, validate_config
from fxtc.errors import ConfigError

BAD_NUMBERS = [0.0, -1.0, math.nan, math.inf, -math.inf, 5e-324, 1e308, 1e-200, 10**400, "1", None]


def _verdict(fn: Any, cfg: Any) -> tuple[Any, ...]:
    try:
        out = fn(cfg)
    except ConfigError as e:
        return ("ConfigError", str(e), e.field, e.index, repr(e.value))
    except TypeError as e:
        return ("TypeError", str(e))
    return ("ok", out.to_config() if isinstance(out, Controller) else out)


def _mutations(seed: int, count: int) -> list[dict[str, Any]]:
    rng = random.Random(seed)
    base = presets.example_a_config()
    out = []
    keys = [k for k in base if k not in ("order", "mode", "rbf")]
    for _ in range(count):
        cfg = copy.deepcopy(base)
        kind = rng.randrange(6)
        key = rng.choice(keys)
        if kind == 0:
            value = rng.choice(BAD_NUMBERS)
            if isinstance(cfg[key], list):
                cfg[key][rng.randrange(len(cfg[key]))] = value
            else:
                cfg[key] = value
        elif kind == 1 and isinstance(cfg[key], list):
            cfg[key] = cfg[key] + [1.0] * rng.randrange(1, 4)
        elif kind == 2:
            cfg["rbf"][rng.randrange(2)]["width"] = rng.choice(BAD_NUMBERS)
        elif kind == 3:
            net = cfg["rbf"][rng.randrange(2)]
            row = rng.randrange(len(net["centers"]))
            net["centers"][row] = net["centers"][row][: rng.randrange(6)]
        elif kind == 4:
            cfg["order"] = rng.choice([0, 1, 3, 9, -1, 2.0, True, "2"])
        else:
            cfg.pop(key)
        out.append(cfg)
    return out


@pytest.mark.parametrize("name", ["example_a", "electromechanical"])
@pytest.mark.parametrize("mode", ["paper", "compensated"])
def test_valid_configs_are_normalised_like_to_config(name: str, mode: str) -> None:
    cfg = preset_config(name, mode)
    assert validate_config(cfg) == Controller.from_config(cfg).to_config() == cfg
    loose = dict(cfg, kb=np.array(cfg["kb"]), tau=tuple(cfg["tau"]))
    loose.pop("mode") if mode == "paper" else None
    assert validate_config(loose) == cfg


def test_mutated_configs_get_the_same_verdict_and_message() -> None:
    for cfg in _mutations(seed=7, count=300):
        a = _verdict(validate_config, copy.deepcopy(cfg))
        b = _verdict(Controller.from_config, copy.deepcopy(cfg))
        assert a == b, cfg
        if a[0] != "ok":
            assert len(a[1]) < 200, a


def test_validate_config_does_not_warn_or_mutate() -> None:
    cfg = dict(presets.example_a_config(), alpha=0.5)
    before = copy.deepcopy(cfg)
    out = validate_config(cfg)
    assert cfg == before and out == cfg


def test_unknown_preset_and_mode() -> None:
    with pytest.raises(ConfigError, match="unknown preset") as e:
        preset_config("example_b")
    assert e.value.field == "preset"
    with pytest.raises(ConfigError, match="unknown mode") as e:
        preset_config("example_a", "Paper")
    assert e.value.field == "mode"


def test_filter_init_is_part_of_the_schema() -> None:
    cfg = dict(presets.example_a_config(), filter_init="state")
    out = validate_config(cfg)
    assert out["filter_init"] == "state" and list(out)[:3] == ["order", "mode", "filter_init"]
    assert "filter_init" not in validate_config(dict(cfg, filter_init="virtual"))  # the default
    c = Controller.from_config(cfg)
    import pickle

    clone = pickle.loads(pickle.dumps(c))
    assert clone.to_config() == out
    # With s_i(0) = x_i(0), a start far from varrho_1(0) is admissible.
    assert math.isfinite(c.step([0.1, 0.9], 0.0, 0.0, 0.0, 1e-3))
    with pytest.raises(ConfigError, match=r"^filter_init = 'bogus': unknown") as e:
        validate_config(dict(cfg, filter_init="bogus"))
    assert e.value.field == "filter_init"
