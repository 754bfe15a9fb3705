"""Safe writes (issue 23, item 2): exclusive temporary files, atomic outputs, names kept in --out.

Reproducers: a symbolic link planted at a fixed temporary name (``manifest.json.tmp``,
``runs.csv.tmp``, ``block_*.parquet.tmp``) was followed and overwrote its target; a full disk
left a corrupt ``.npz`` beside a valid ``metrics.json`` and a manifest saying "running";
``name = ".."`` and ``--out ""`` wrote into the current directory.
"""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path
from typing import Any

import pytest
from conftest import sweep_doc
from fxtc import cli
from fxtc._atomic import atomic_path, output_name, write_text, write_with
from fxtc.errors import ConfigError
from fxtc.result import SimulationResult
from fxtc.scenario import scenario_from_dict

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _sweep(tmp_path: Path) -> Path:
    doc = sweep_doc("safe", method="random", n=6, seed=1, block_size=3)
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def _scenario(tmp_path: Path, name: str = "safe") -> Path:
    path = tmp_path / "s.toml"
    path.write_text(f'name = "{name}"\n[simulation]\nt_end = 0.05\n', encoding="utf-8")
    return path


def _full_disk(*args: Any, **kwargs: Any) -> None:
    raise OSError(errno.ENOSPC, "No space left on device")


def _leftovers(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.rglob("*") if ".tmp" in p.name)


def test_a_planted_symlink_at_the_old_temporary_names_is_never_followed(tmp_path: Path) -> None:
    victim = tmp_path / "victim.txt"
    victim.write_text("precious", encoding="utf-8")
    out = tmp_path / "mc"
    out.mkdir()
    for name in ("manifest.json.tmp", "runs.csv.tmp", "runs.parquet.tmp", "summary.md.tmp"):
        (out / name).symlink_to(victim)
    argv = ["montecarlo", str(_sweep(tmp_path)), "--out", str(out), "--no-progress"]
    assert cli.main([*argv, "--no-figures"]) == 0
    assert victim.read_text(encoding="utf-8") == "precious"
    assert json.loads((out / "manifest.json").read_text(encoding="utf-8"))["status"] == "complete"
    assert not (out / "manifest.json").is_symlink() and (out / "runs.csv").stat().st_size > 0


def test_the_temporary_file_is_new_private_and_beside_the_target(tmp_path: Path) -> None:
    target = tmp_path / "data.npz"
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".npz" and tmp.name != target.name
        assert not tmp.is_symlink() and tmp.stat().st_size == 0
        assert tmp.stat().st_mode & 0o077 == 0  # mkstemp: readable by its owner only
        tmp.write_bytes(b"new")
    assert target.read_bytes() == b"new" and _leftovers(tmp_path) == []


def test_a_failed_write_leaves_the_previous_file(tmp_path: Path) -> None:
    target = write_text(tmp_path / "metrics.json", "old\n")

    def half(tmp: Path) -> None:
        tmp.write_text("ne", encoding="utf-8")
        _full_disk()

    with pytest.raises(OSError, match="No space"):
        write_with(target, half)
    assert target.read_text(encoding="utf-8") == "old\n" and _leftovers(tmp_path) == []
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(tmp_path / "fresh.csv") as tmp:
            tmp.write_text("partial", encoding="utf-8")
            raise KeyboardInterrupt
    assert not (tmp_path / "fresh.csv").exists() and _leftovers(tmp_path) == []


def test_simulate_on_a_full_disk_leaves_no_metrics_beside_a_broken_npz(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    argv = ["simulate", str(_scenario(tmp_path)), "--out", str(out), "--no-figures"]
    monkeypatch.setattr(SimulationResult, "save_npz", _full_disk)
    assert cli.main(argv) == 2
    assert "No space left on device" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == []  # no metrics.json, no partial .npz
    monkeypatch.undo()
    assert cli.main(argv) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert set(before) == {"metrics.json", "safe.npz"}
    monkeypatch.setattr(SimulationResult, "save_npz", _full_disk)
    assert cli.main(argv) == 2
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # the previous run, whole


def test_montecarlo_manifest_says_when_the_outputs_failed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from fxtc.montecarlo import cli as mc_cli

    out = tmp_path / "mc"
    monkeypatch.setattr(mc_cli, "write_table", _full_disk)
    argv = ["montecarlo", str(_sweep(tmp_path)), "--out", str(out), "--no-progress"]
    assert cli.main([*argv, "--no-figures"]) == 2
    assert "No space left on device" in capsys.readouterr().err
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    assert manifest["status"] == "failed" and "No space left on device" in manifest["reason"]
    assert len(list((out / "blocks").glob("block_*.parquet"))) == 2  # the blocks are kept
    assert _leftovers(out) == []


@pytest.mark.parametrize("name", ["..", ".", "", "a/b", "..\\x", "tab\there"])
def test_output_names_stay_inside_out(name: str, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="must be a file name") as info:
        output_name(name, "name")
    assert info.value.field == "name"
    with pytest.raises(ConfigError, match="must be a file name") as info:
        scenario_from_dict({"name": name}, source="s.toml")
    assert str(info.value).startswith("s.toml: ") and "\n" not in str(info.value)


def test_a_scenario_named_dotdot_writes_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    assert cli.main(["simulate", str(_scenario(tmp_path, "..")), "--no-figures"]) == 2
    assert "name = '..': must be a file name" in capsys.readouterr().err
    assert list(work.iterdir()) == [] and not (tmp_path / "metrics.json").exists()


@pytest.mark.parametrize("command", ["simulate", "montecarlo", "reproduce", "claims"])
def test_an_empty_out_is_refused(
    command: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.chdir(tmp_path)
    argv = {"simulate": [str(_scenario(tmp_path))], "montecarlo": [str(_sweep(tmp_path))]}
    before = sorted(os.listdir(tmp_path))
    assert cli.main([command, *argv.get(command, []), "--out", ""]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out = '': must name a directory" in err[0], err
    assert sorted(os.listdir(tmp_path)) == before
