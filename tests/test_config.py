"""Configuration validation (through the core) and TOML/JSON files."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
from fxtc import presets
from fxtc.config import CONFIG_KEYS, dump_config, load_config, validate_config
from fxtc.errors import ConfigError, FxtcWarning

VECTOR_FIELDS = ["kb", "c1", "c2", "c3", "a", "gamma", "r", "theta0", "tau"]
BAD_NUMBERS = [math.nan, math.inf, -math.inf, 0.0, -1.0]


@pytest.mark.parametrize("key", VECTOR_FIELDS)
@pytest.mark.parametrize("bad", BAD_NUMBERS)
def test_every_vector_field_rejects_bad_numbers(key: str, bad: float) -> None:
    cfg = presets.electromechanical_config()
    idx = len(cfg[key]) - 1
    cfg[key][idx] = bad
    if key in ("r", "theta0") and bad == 0.0:
        assert validate_config(cfg)[key][idx] == 0.0  # >= 0 fields accept zero
        return
    with pytest.raises(ConfigError) as info:
        validate_config(cfg)
    assert info.value.field == key
    assert info.value.index == idx
    assert f"{key}[{idx}]" in str(info.value)


@pytest.mark.parametrize(
    ("key", "bad", "pattern"),
    [
        ("alpha", 0.0, "alpha"),
        ("alpha", 1.0, "alpha"),
        ("alpha", math.nan, "alpha"),
        ("beta", 1.0, "beta"),
        ("beta", math.inf, "beta"),
        ("b", 0.0, "b = "),
        ("b", -math.inf, "b = "),
        ("order", 0, "order"),
        ("order", 2.0, "order"),
        ("order", True, "order"),
        ("mode", "fast", "mode"),
        ("kb", [0.6], "kb: expected 2 entries, got 1"),
        ("tau", [0.01, 0.02], "tau: expected 1 entries, got 2"),
        ("c1", "2, 40", "c1"),
        ("c1", [True, 40.0], r"c1\[0\]"),
        ("rbf", [], "rbf: expected 2 entries"),
    ],
)
def test_scalar_and_structure_errors(key: str, bad: Any, pattern: str) -> None:
    cfg = presets.example_a_config()
    cfg[key] = bad
    with pytest.raises(ConfigError, match=pattern) as info:
        validate_config(cfg)
    assert info.value.field == key


@pytest.mark.parametrize(
    ("mutate", "pattern", "field"),
    [
        (lambda c: c["rbf"][1].__setitem__("width", 0.0), r"rbf\[1\]\.width", "rbf[1].width"),
        (lambda c: c["rbf"][0].__setitem__("width", math.nan), r"rbf\[0\]\.width", "rbf[0].width"),
        (
            lambda c: c["rbf"][0]["centers"][2].__setitem__(1, math.inf),
            r"rbf\[0\]\.centers\[7\]",
            "rbf[0].centers",
        ),
        (
            lambda c: c["rbf"][1]["centers"].__setitem__(0, [0.0, 0.0, 0.0]),
            r"rbf\[1\]\.centers",
            "rbf[1].centers",
        ),
        (lambda c: c["rbf"][0].__setitem__("centers", []), r"rbf\[0\]\.centers", "rbf[0].centers"),
        (lambda c: c["rbf"][0].pop("width"), r"rbf\[0\]\.width: missing", "rbf[0].width"),
        (lambda c: c["rbf"][0].__setitem__("extra", 1), r"rbf\[0\]", "rbf[0].extra"),
    ],
)
def test_rbf_errors_name_network_and_element(mutate: Any, pattern: str, field: str) -> None:
    cfg = presets.example_a_config()
    mutate(cfg)
    with pytest.raises(ConfigError, match=pattern) as info:
        validate_config(cfg)
    assert info.value.field == field


def test_unknown_and_missing_keys() -> None:
    cfg = presets.example_a_config()
    cfg["kp"] = [1.0, 2.0]
    with pytest.raises(ConfigError, match="kp: unknown"):
        validate_config(cfg)
    for key in CONFIG_KEYS:
        if key == "mode":
            continue
        cfg = presets.example_a_config()
        del cfg[key]
        with pytest.raises(ConfigError, match=f"{key}: missing"):
            validate_config(cfg)


def test_mode_defaults_to_paper_and_output_is_normalised() -> None:
    cfg = presets.example_a_config()
    del cfg["mode"]
    cfg["kb"] = (0.6, 1)  # tuple with an int
    out = validate_config(cfg)
    assert out["mode"] == "paper"
    assert out["kb"] == [0.6, 1.0] and isinstance(out["kb"][1], float)
    assert list(out) == list(CONFIG_KEYS)


def test_overflowing_derived_constants_are_rejected() -> None:
    cfg = presets.example_a_config()
    cfg["kb"][0] = 1e200
    with pytest.raises(ConfigError, match="overflow"):
        validate_config(cfg)
    cfg = presets.example_a_config()
    cfg["a"][1] = 1e-200
    with pytest.raises(ConfigError, match=r"a\[1\]"):
        validate_config(cfg)


def test_small_alpha_is_valid_and_the_controller_warns() -> None:
    from fxtc import Controller

    cfg = presets.example_a_config()
    cfg["alpha"] = 0.5
    assert validate_config(cfg)["alpha"] == 0.5
    with pytest.warns(FxtcWarning, match="Remark 4"):
        Controller.from_config(cfg)


def test_source_is_prefixed() -> None:
    cfg = presets.example_a_config()
    cfg["gamma"][0] = -2.0
    with pytest.raises(ConfigError, match=r"^gains\.toml: gamma\[0\]") as info:
        validate_config(cfg, source="gains.toml")
    assert info.value.index == 0


@pytest.mark.parametrize("suffix", [".toml", ".json"])
@pytest.mark.parametrize("preset", ["example_a", "electromechanical"])
def test_config_file_round_trip(tmp_path: Path, suffix: str, preset: str) -> None:
    cfg = presets.PRESETS[preset]("compensated")
    path = dump_config(cfg, tmp_path / f"cfg{suffix}")
    loaded = load_config(path)
    assert loaded == validate_config(cfg)
    assert loaded["kb"] == cfg["kb"]  # bit-exact floats (e.g. 20/Dm)


def test_handwritten_toml(tmp_path: Path) -> None:
    text = """
order = 1
alpha = 0.7
beta = 1.5
b = 1
kb = [1.0]
c1 = [1.0]
c2 = [1.0]
c3 = [1.0]
a = [1.0]
gamma = [1.0]
r = [0.0]
tau = []
theta0 = [0.0]

[[rbf]]
width = 2.0
centers = [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]
"""
    p = tmp_path / "c.toml"
    p.write_text(text, encoding="utf-8")
    cfg = load_config(p)
    assert cfg["order"] == 1 and cfg["mode"] == "paper" and cfg["b"] == 1.0
    assert cfg["rbf"][0]["centers"][1] == [1.0, 1.0, 1.0]


def test_file_errors_name_the_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="format"):
        load_config(tmp_path / "cfg.yaml")
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("order = [", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"bad\.toml: cannot parse"):
        load_config(bad)
    arr = tmp_path / "arr.json"
    arr.write_text("[1, 2]", encoding="utf-8")
    with pytest.raises(ConfigError, match="top level"):
        load_config(arr)
    wrong = tmp_path / "wrong.json"
    cfg = presets.example_a_config()
    cfg["tau"] = [0.0]
    wrong.write_text(json.dumps(cfg), encoding="utf-8")
    with pytest.raises(ConfigError, match=r"wrong\.json: tau\[0\] = 0(\.0)?: must be > 0") as info:
        load_config(wrong)
    assert info.value.field == "tau"


def test_dump_refuses_invalid_config(tmp_path: Path) -> None:
    cfg = presets.example_a_config()
    cfg["c2"][0] = math.nan
    with pytest.raises(ConfigError, match=r"c2\[0\]"):
        dump_config(cfg, tmp_path / "x.toml")
    assert not (tmp_path / "x.toml").exists()


# ------------------------------------------------------------------ hostile files


def _expect_one_line(path: Path, pattern: str) -> ConfigError:
    with pytest.raises(ConfigError, match=pattern) as info:
        load_config(path)
    text = str(info.value)
    assert text.startswith(str(path)) and "\n" not in text
    assert len(text) - len(str(path)) < 200
    return info.value


def test_non_utf8_file_is_a_config_error(tmp_path: Path) -> None:
    p = tmp_path / "latin1.toml"
    p.write_bytes("order = 2 # caf\xe9\n".encode("latin-1"))
    _expect_one_line(p, r"not UTF-8 text \(byte 15\)")


@pytest.mark.parametrize("suffix", [".json", ".toml"])
def test_deep_nesting_is_a_config_error(tmp_path: Path, suffix: str) -> None:
    p = tmp_path / f"deep{suffix}"
    depth = 100_000
    if suffix == ".json":
        p.write_text('{"kb": ' + "[" * depth + "]" * depth + "}", encoding="utf-8")
    else:
        p.write_text("kb = " + "[" * depth + "]" * depth + "\n", encoding="utf-8")
    _expect_one_line(p, "cannot parse")


@pytest.mark.parametrize("suffix", [".json", ".toml"])
def test_integer_of_5000_digits_is_a_short_config_error(tmp_path: Path, suffix: str) -> None:
    p = tmp_path / f"big{suffix}"
    big = "9" * 5000
    text = f'{{"order": {big}}}' if suffix == ".json" else f"order = {big}\n"
    p.write_text(text, encoding="utf-8")
    _expect_one_line(p, "more than 300 digits")


def test_integer_of_400_digits_is_refused_before_the_core(tmp_path: Path) -> None:
    p = tmp_path / "big.json"
    p.write_text('{"alpha": 1' + "0" * 400 + "}", encoding="utf-8")
    _expect_one_line(p, "more than 300 digits")


def test_duplicate_json_key_is_an_error(tmp_path: Path) -> None:
    p = tmp_path / "dup.json"
    cfg = presets.example_a_config()
    text = json.dumps(cfg)
    p.write_text(text[:-1] + ', "alpha": 0.7}', encoding="utf-8")
    _expect_one_line(p, "duplicate key 'alpha'")


def test_oversized_file_is_refused_unread(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from fxtc import config

    monkeypatch.setattr(config, "MAX_DOCUMENT_BYTES", 64)
    p = tmp_path / "big.json"
    p.write_text(json.dumps(presets.example_a_config()), encoding="utf-8")
    _expect_one_line(p, "larger than 64 bytes")


def test_directory_and_unwritable_destination(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "dir.toml" if (tmp_path / "dir.toml").mkdir() is None else "")
    blocker = tmp_path / "file"
    blocker.write_text("x", encoding="utf-8")
    with pytest.raises(ConfigError, match="cannot write"):
        dump_config(presets.example_a_config(), blocker / "cfg.toml")


def test_validation_is_the_cores(tmp_path: Path) -> None:
    from fxtc import Controller

    cfg = presets.example_a_config()
    cfg["beta"] = 1e308  # refused by the core (derived constants overflow)
    with pytest.raises(ConfigError) as core:
        Controller.from_config(cfg)
    with pytest.raises(ConfigError) as ours:
        validate_config(cfg)
    assert str(ours.value) == str(core.value)
    assert (ours.value.field, ours.value.index) == (core.value.field, core.value.index)
