"""Sweep files with a user plant class and swept plant parameters (``plant.<name>``).

Issue 20, point 2: ``plant = { class = "package.module:Class", ... }`` behind the opt-in
(``allow_code=True``, ``--allow-code``); without it one line naming ``plant.class``, before
any import. A swept ``plant.gain`` is a per-run parameter (the class declares it in
``per_run``): run ``i`` equals :func:`fxtc.simulate` of the plant with run ``i``'s value.
"""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path
from typing import Any

import fxtc
import numpy as np
import pandas as pd
import pytest
from fxtc import faults, presets
from fxtc import montecarlo as mc
from fxtc.cli import main as cli_main
from fxtc.errors import ConfigError, FxtcWarning
from fxtc.montecarlo.cli import main
from fxtc.montecarlo.store import read_table
from fxtc.scenario import scenario_from_dict
from fxtc.simulation import Sine, simulate
from test_own_plant import Spread

CLASS = "test_own_plant:Spread"


def _doc(**sweep: Any) -> dict[str, Any]:
    cfg = presets.example_a_config()
    return {
        "name": "own_sweep",
        "plant": {"class": CLASS, "gain": 1.0, "a": 0.1, "x0": [0.2, -0.3]},
        "controller": cfg,
        "simulation": {"t_end": 0.3},
        "sweep": {
            "method": "random",
            "n": 12,
            "seed": 5,
            "block_size": 5,
            "variables": {"plant.gain": {"min": 0.8, "max": 1.2}, "c1_1": {"min": 1.5, "max": 2.5}},
            **sweep,
        },
    }


def _write(path: Path, doc: dict[str, Any]) -> Path:
    p = path / "sweep.json"
    p.write_text(json.dumps(doc), encoding="utf-8")
    return p


def test_without_the_opt_in_one_line_names_the_field_before_any_import() -> None:
    doc = _doc()
    doc["plant"]["class"] = "fxtc_no_such_module_20:Plant"
    with pytest.raises(ConfigError, match=r"^<sweep>: plant\.class: names code to import") as e:
        mc.spec_from_dict(doc)
    assert "\n" not in str(e.value) and "--allow-code" in str(e.value)
    assert "fxtc_no_such_module_20" not in sys.modules


def test_the_cli_refuses_without_allow_code(tmp_path: Path, capsys: Any) -> None:
    spec = _write(tmp_path, _doc())
    assert main([str(spec), "--out", str(tmp_path / "o"), "--no-figures"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "plant.class" in err


@pytest.mark.parametrize(
    ("variables", "match"),
    [
        ({"plant.mass": {"min": 1.0, "max": 2.0}}, r"does not declare 'mass' in per_run"),
        ({"plant.gain": {"min": -1.0, "max": 2.0}}, None),
    ],
)
def test_a_swept_plant_parameter_must_be_declared(variables: Any, match: str | None) -> None:
    doc = _doc(variables=variables)
    if match is None:
        assert mc.spec_from_dict(doc, allow_code=True).columns == ("plant.gain",)
        return
    with pytest.raises(ConfigError, match=match):
        mc.spec_from_dict(doc, allow_code=True)


def test_a_preset_plant_has_no_plant_parameters_to_sweep() -> None:
    doc = _doc()
    doc["plant"] = {"preset": "example_a"}
    doc.pop("controller")
    with pytest.raises(ConfigError, match=r"plant\.gain: plant\.<name> sweeps a parameter"):
        mc.spec_from_dict(doc)


def test_a_sweep_of_a_plant_parameter_equals_simulate_of_each_run() -> None:
    res = mc.run(_doc(), allow_code=True, progress=False)
    t = res.table
    assert res.complete and len(t) == 12 and "plant.gain" in t.columns
    assert t["plant.gain"].between(0.8, 1.2).all() and t["plant.gain"].nunique() == 12
    for i in (0, 4, 5, 11):
        cfg = presets.example_a_config()
        cfg["c1"] = [float(t["c1_1"][i]), *cfg["c1"][1:]]
        plant = Spread(float(t["plant.gain"][i]), 0.1)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FxtcWarning)
            single = simulate(
                plant, fxtc.Controller.from_config(cfg), [0.2, -0.3], 0.3, 1e-3, Sine(0.5, 1.0)
            )
        m = single.metrics()
        assert t["max_abs_z1"][i] == m["max_abs_z1"]
        assert t["u_max"][i] == m["u_max"] and t["u_min"][i] == m["u_min"]


def test_the_cli_runs_and_resumes_a_user_plant_sweep(tmp_path: Path) -> None:
    spec_path = _write(tmp_path, _doc())
    out = tmp_path / "out"
    spec = mc.load_spec(spec_path, allow_code=True)
    # A sweep that stopped after block 1 (killed, say): blocks 0 and 1 on disk.
    res = mc.run(spec, out=out, stop_when=lambda t: len(t) >= 10, figures=False)
    assert res.status == "stopped"
    stamp = (out / "blocks" / "block_000000.parquet").stat().st_mtime_ns
    args = [str(spec_path), "--out", str(out), "--no-figures", "--allow-code", "--resume"]
    assert main(args) == 0
    assert (out / "blocks" / "block_000000.parquet").stat().st_mtime_ns == stamp
    table, meta = read_table(out / "runs.parquet")
    assert meta["status"] == "complete"
    pd.testing.assert_frame_equal(table, mc.run(spec, progress=False).table, check_exact=True)
    assert f"plant `{CLASS}`" in (out / "summary.md").read_text(encoding="utf-8")
    np.testing.assert_array_equal(table["run"], np.arange(12))


def test_a_faulty_user_plant_sweep_on_a_local_cluster_is_the_local_table() -> None:
    distributed = pytest.importorskip("distributed")
    doc = _doc(method="lhs", n=10, block_size=4)
    doc["fault"] = {"type": "abrupt", "T0": 0.2}
    doc["sweep"]["variables"]["fault.T0"] = {"min": 0.1, "max": 0.25}
    spec = mc.spec_from_dict(doc, allow_code=True)
    local = mc.run(spec, threads=1, progress=False).table
    assert local["fault.T0"].nunique() == 10
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None,
            silence_logs=50,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):  # fmt: skip
        remote = mc.run(spec, client=client, progress=False)
    assert remote.complete
    pd.testing.assert_frame_equal(local, remote.table, check_exact=True)
    # Run 3 is the plant of its gain behind the fault of its onset.
    i = 3
    plant = faults.with_fault(
        Spread(float(local["plant.gain"][i]), 0.1),
        faults.AdditiveFault(
            faults.Abrupt(float(local["fault.T0"][i])), faults.PaperChi(5.0, 0.3, 5.0)
        ),
    )
    cfg = presets.example_a_config()
    cfg["c1"] = [float(local["c1_1"][i]), *cfg["c1"][1:]]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FxtcWarning)
        single = simulate(
            plant, fxtc.Controller.from_config(cfg), [0.2, -0.3], 0.3, 1e-3, Sine(0.5, 1.0)
        )
    m = single.metrics()
    assert local["u_max"][i] == m["u_max"] and local["max_abs_z1"][i] == m["max_abs_z1"]


def test_fxtc_simulate_runs_a_user_plant_scenario(tmp_path: Path, capsys: Any) -> None:
    doc = _doc()
    doc.pop("sweep")
    scenario = tmp_path / "own.json"
    scenario.write_text(json.dumps(doc), encoding="utf-8")
    out = tmp_path / "out"
    assert cli_main(["simulate", str(scenario), "--out", str(out)]) == 2
    assert "plant.class" in capsys.readouterr().err
    assert cli_main(["simulate", str(scenario), "--out", str(out), "--allow-code"]) == 0
    table = capsys.readouterr().out
    assert f"| {CLASS}, none, x0=[0.2,-0.3] |" in table and "| u in [" in table


@pytest.mark.parametrize(
    ("plant", "match"),
    [
        ({"class": "fxtc_no_such_module_20:X"}, r"plant\.class = '.*': cannot import it \(Module"),
        ({"class": "test_own_plant:Nope"}, r"plant\.class = '.*': cannot import it \(Attr"),
        ({"class": "bad"}, r"plant\.class = 'bad': expected 'package\.module:Class'"),
        ({"class": CLASS, "gain": 1.0}, r"plant: Spread\(\.\.\.\) refused its parameters: "),
        ({"class": CLASS, "gain": 1.0, "a": 0.1}, r"plant\.x0: missing \(the plant has no x0\)"),
        ({"class": CLASS, "gain": 1.0, "a": 0.1, "preset": "example_a"}, r"plant\.preset: unknown"),
    ],
)
def test_a_bad_user_plant_table_is_one_line_naming_the_field(plant: Any, match: str) -> None:
    doc = {"plant": plant, "controller": presets.example_a_config()}
    with pytest.raises(ConfigError, match=r"^<scenario>: " + match) as e:
        scenario_from_dict(doc, allow_code=True)
    assert "\n" not in str(e.value) and len(str(e.value)) < 200


@pytest.mark.timeout(180)
def test_worker_processes_import_the_class_and_give_the_local_table() -> None:
    distributed = pytest.importorskip("distributed")
    spec = mc.spec_from_dict(_doc(), allow_code=True)
    local = mc.run(spec, threads=1, progress=False).table
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
            silence_logs=50,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):  # fmt: skip
        remote = mc.run(spec, client=client, progress=False)
    assert remote.complete
    pd.testing.assert_frame_equal(local, remote.table, check_exact=True)
