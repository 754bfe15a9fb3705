"""Code only by consent: a file that names code to import is refused unless its reader opts in.

Reproducers of issue 23, item 1: a ``[reference]`` of ``type = "python"`` in a scenario or a
sweep file imported its module (running its side effects) and called its attribute with no
opt-in. Now the loaders need ``allow_code=True`` and the commands ``--allow-code``; without
it the error is one line naming the field, raised before anything is imported, and the
consent travels with a sweep to the threads and workers that rebuild it.
"""

from __future__ import annotations

import dataclasses
import json
import pickle
import sys
from pathlib import Path

import pytest
from fxtc import cli, montecarlo
from fxtc import references as R
from fxtc.errors import ConfigError
from fxtc.montecarlo.blocks import run_block
from fxtc.montecarlo.design import sample_design
from fxtc.scenario import load_scenario, scenario_from_dict

MODULE = "fxtc_sidefx_probe"


def _module(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A module beside the file whose import leaves a marker file (its side effect)."""
    marker = tmp_path / "imported.marker"
    (tmp_path / f"{MODULE}.py").write_text(
        "from pathlib import Path\n"
        f"Path({str(marker)!r}).write_text('imported')\n"
        "def ref(t):\n    return (0.0, 0.0, 0.0)\n",
        encoding="utf-8",
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, MODULE, raising=False)
    return marker


def _scenario(tmp_path: Path, function: str = f"{MODULE}:ref") -> Path:
    path = tmp_path / "s.toml"
    path.write_text(
        f'name = "code"\n[reference]\ntype = "python"\nfunction = "{function}"\n'
        "[simulation]\nt_end = 0.02\n",
        encoding="utf-8",
    )
    return path


def _sweep(tmp_path: Path) -> Path:
    doc = {
        "name": "code_sweep",
        "reference": {"type": "python", "function": f"{MODULE}:ref"},
        "simulation": {"t_end": 0.02},
        "sweep": {"n": 4, "block_size": 2, "x0": {"half_width": 0.01}},
    }
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def _one_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    return err[0]


def test_from_spec_refuses_a_python_reference_before_importing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    marker = _module(tmp_path, monkeypatch)
    with pytest.raises(ConfigError, match="allow_code") as info:
        R.from_spec({"type": "python", "function": f"{MODULE}:ref"})
    assert info.value.field == "reference.function" and "\n" not in str(info.value)
    assert not marker.exists() and MODULE not in sys.modules
    # A malformed path is still named as such, without consent and without import.
    with pytest.raises(ConfigError, match="module:attribute"):
        R.from_spec({"type": "python", "function": "no-colon"})
    ref = R.from_spec({"type": "python", "function": f"{MODULE}:ref"}, allow_code=True)
    assert ref(1.0) == (0.0, 0.0, 0.0) and marker.exists()


@pytest.mark.parametrize("function", ["code:interact", "sys:exit", "this:x", "unittest.__main__:x"])
def test_scenario_naming_code_is_refused_without_consent(
    function: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    for name in ("this", "unittest.__main__"):
        monkeypatch.delitem(sys.modules, name, raising=False)
    path = _scenario(tmp_path, function)
    with pytest.raises(ConfigError, match="refused without consent") as info:
        load_scenario(path)
    assert info.value.field == "reference.function"
    assert str(info.value).startswith(str(path)) and len(str(info.value)) < 200
    assert "this" not in sys.modules and "unittest.__main__" not in sys.modules


def test_simulate_cli_needs_allow_code(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    marker = _module(tmp_path, monkeypatch)
    path = _scenario(tmp_path)
    out = tmp_path / "out"
    assert cli.main(["simulate", str(path), "--out", str(out), "--no-figures"]) == 2
    line = _one_line(capsys)
    assert "reference.function" in line and "--allow-code" in line
    assert not marker.exists() and not out.exists()
    argv = ["simulate", str(path), "--out", str(out), "--no-figures", "--allow-code"]
    assert cli.main(argv) == 0
    assert marker.exists() and (out / "metrics.json").exists()


def test_sys_exit_named_by_a_file_does_not_end_the_command(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _scenario(tmp_path, "sys:exit")
    assert cli.main(["simulate", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "refused without consent" in _one_line(capsys)


def test_sweep_needs_allow_code_and_the_consent_travels_with_the_spec(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    marker = _module(tmp_path, monkeypatch)
    path = _sweep(tmp_path)
    with pytest.raises(ConfigError, match="refused without consent") as info:
        montecarlo.load_spec(path)
    assert info.value.field == "reference.function" and not marker.exists()
    out = tmp_path / "mc"
    argv = ["montecarlo", str(path), "--out", str(out), "--no-progress", "--no-figures"]
    assert cli.main(argv) == 2
    assert "--allow-code" in _one_line(capsys) and not marker.exists() and not out.exists()

    spec = montecarlo.load_spec(path, allow_code=True)
    assert spec.allow_code and marker.exists()
    # What a dask worker receives: the pickled spec, consent included.
    shipped = pickle.loads(pickle.dumps(spec))
    assert shipped.allow_code
    rows = sample_design(spec).iloc[:2]
    assert len(run_block(shipped, rows)) == 2
    # A spec without the consent builds nothing that imports, wherever it runs.
    monkeypatch.delitem(sys.modules, MODULE, raising=False)
    marker.unlink()
    with pytest.raises(ConfigError, match="refused without consent"):
        run_block(dataclasses.replace(shipped, allow_code=False), rows)
    assert not marker.exists() and MODULE not in sys.modules
    assert cli.main([*argv, "--allow-code"]) == 0


def test_scenario_from_dict_keeps_the_consent_in_the_case(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _module(tmp_path, monkeypatch)
    doc = {"reference": {"type": "python", "function": f"{MODULE}:ref"}}
    case = scenario_from_dict(doc, allow_code=True)
    assert case.allow_code and pickle.loads(pickle.dumps(case)).make_reference()(0.0) == (
        0.0,
        0.0,
        0.0,
    )
    with pytest.raises(ConfigError, match="refused without consent"):
        dataclasses.replace(case, allow_code=False).make_reference()


def test_the_reliability_page_has_a_security_section() -> None:
    page = Path(__file__).resolve().parents[1] / "docs" / "reliability.md"
    text = page.read_text(encoding="utf-8")
    head = "## Security: what a file can do, and what is written where"
    assert text.count(head) == 1
    section = text.split(head, 1)[1].split("\n## ", 1)[0]
    for needle in ("--allow-code", "allow_code=True", "Pickles are trusted input only", "--out"):
        assert needle in section, needle
    assert "O_EXCL" in section and "symbolic link" in section
