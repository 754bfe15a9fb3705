"""Scenario files: structure, defaults, and the Case they describe."""

from __future__ import annotations

import copy
import math
import pickle
from pathlib import Path
from typing import Any

import fxtc
import pytest
from fxtc import faults, plants, presets
from fxtc import references as R
from fxtc.case import Case
from fxtc.config import validate_config
from fxtc.errors import ConfigError
from fxtc.scenario import load_scenario, scenario_from_dict
from fxtc.simulation import Sine

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_shipped_example_scenario_loads() -> None:
    case = load_scenario(EXAMPLES / "scenario_example_a.toml")
    assert isinstance(case, Case)
    assert case.name == "example_a_incipient"
    assert case.example == "A" and case.fault == "incipient" and case.T0 == 10.0
    plant = case.make_plant()
    assert isinstance(plant, plants.ExampleA)
    assert isinstance(plant.fault, faults.AdditiveFault)
    assert isinstance(plant.fault.profile, faults.Incipient)
    assert plant.fault.profile.nu == 8.0
    expected = presets.example_a_config("paper")
    expected.update(c1=[2.0, 40.0], c2=[3.0, 5.0], tau=[0.01])
    assert case.controller_config() == validate_config(expected)
    assert case.x0 == (0.2, -0.3) and case.dt == 1e-3 and case.t_end == 20.0
    assert case.make_reference()(0.0) == Sine(0.5, 1.0)(0.0)


def test_scenario_defaults_and_overrides() -> None:
    case = scenario_from_dict(
        {
            "plant": {"preset": "electromechanical", "R": 4.0, "disturbances": False},
            "fault": {"type": "loss_of_effectiveness", "T0": 3.0, "rho": 0.4},
            "controller": {"mode": "compensated", "c1": [11.0, 45.0, 100.0]},
            "simulation": {"t_end": 1.0},
        }
    )
    plant = case.make_plant()
    assert isinstance(plant, plants.Electromechanical)
    assert plant.R == 4.0 and not plant.disturbances
    assert case.x0 == (0.2, 0.0, 0.0) and case.dt == 1e-4 and case.t_end == 1.0
    cfg = case.controller_config()
    assert cfg["mode"] == "compensated" and cfg["c1"][0] == 11.0
    assert cfg["kb"] == presets.electromechanical_config()["kb"]
    fault = plant.fault
    assert isinstance(fault, faults.LossOfEffectiveness) and fault.rho == 0.4
    assert fault.apply(3.0, (0, 0, 0), 10.0) == pytest.approx(6.0)
    assert case.make_reference()(0.0)[1] == 1.0  # xd = sin t for the motor

    none = scenario_from_dict({})
    assert none.make_plant().fault is None and none.T0 is None and none.fault == "none"


def test_a_case_builds_what_simulate_runs() -> None:
    case = scenario_from_dict({"simulation": {"t_end": 0.01}})
    plant, ctrl, ref = case.build()
    assert ref(0.0)[0] == 0.0
    assert ctrl.mode == "paper" and ctrl.order == plant.order == 2
    baseline = Case("b", "A", "none", "blf-noff", 1e-3, None, 0.01, (0.2, -0.3))
    assert baseline.is_baseline and baseline.make_controller().mode == "blf"


@pytest.mark.parametrize(
    ("doc", "pattern"),
    [
        ({"plants": {}}, r"scenario\.plants: unknown key"),
        ({"plant": {"preset": "robot"}}, r"plant\.preset"),
        ({"plant": 3}, r"\[plant\] must be a table"),
        ({"plant": {"x0": [0.1]}}, r"plant\.x0"),
        ({"plant": {"x0": [0.1, "a"]}}, r"plant\.x0\[1\]"),
        (
            {"plant": {"x0": [0.1, 10**400]}},
            r"plant\.x0\[1\]: expected a real number, got int \(too large",
        ),
        ({"plant": {"J": 1.0}}, r"plant\.J: unknown key"),
        ({"plant": {"preset": "electromechanical", "L": -1.0}}, r"plant\.L = -1\.0"),
        ({"plant": {"preset": "electromechanical", "disturbances": 1}}, r"plant\.disturbances"),
        ({"fault": {"type": "incipient"}}, r"fault\.T0: missing"),
        ({"fault": {"type": "incipient", "T0": 1.0, "nu": 0.0}}, r"fault\.nu"),
        ({"fault": {"type": "abrupt", "T0": 1.0, "nu": 3.0}}, r"fault\.nu: unknown key"),
        ({"fault": {"type": "melt"}}, r"fault\.type"),
        ({"fault": {"type": "bias", "T0": 1.0}}, r"fault\.b: missing"),
        ({"fault": {"type": "bias", "T0": 1.0, "b": 1.0, "profile": "x"}}, r"fault\.profile"),
        ({"fault": {"type": "stuck", "T0": "soon", "value": 1.0}}, r"fault\.T0"),
        ({"controller": {"kb": [0.6, -1.0]}}, r"controller\.kb\[1\]"),
        ({"controller": {"order": 3}}, r"controller\.order: unknown key"),
        ({"controller": {"mode": "x"}}, r"controller\.mode"),
        ({"controller": {"mode": 3}}, r"controller\.mode"),
        ({"reference": {"type": "step"}}, r"reference\.type"),
        ({"reference": {"omega": math.nan}}, r"reference\.omega"),
        ({"simulation": {"dt": 0.0}}, r"simulation\.dt"),
        ({"simulation": {"dt": 10**400}}, r"simulation\.dt"),
        ({"simulation": {"substeps": 0}}, r"simulation\.substeps"),
        ({"simulation": {"substeps": 1.5}}, r"simulation\.substeps"),
        ({"simulation": {"steps": 4}}, r"simulation\.steps: unknown key"),
        ({"name": "a/b"}, "name"),
        ({"name": 7}, "name"),
    ],
)
def test_scenario_errors_name_file_and_entry(doc: dict[str, Any], pattern: str) -> None:
    with pytest.raises(ConfigError, match=pattern) as info:
        scenario_from_dict(copy.deepcopy(doc), source="my.toml")
    text = str(info.value)
    assert text.startswith("my.toml: ")
    assert "\n" not in text and len(text) < 200


def test_unknown_mode_message_is_the_cores() -> None:
    from fxtc import Controller

    cfg = presets.example_a_config()
    cfg["mode"] = "x"
    with pytest.raises(ConfigError) as core:
        Controller.from_config(cfg)
    with pytest.raises(ConfigError) as ours:
        scenario_from_dict({"controller": {"mode": "x"}}, source="s.toml")
    assert str(ours.value) == f"s.toml: controller.{core.value}"


REFERENCE_TABLES = {
    "constant": ("value = 0.1", R.Constant(0.1)),
    "sine": ("amplitude = 0.4\nomega = 2.0\nphase = 0.5", Sine(0.4, 2.0, 0.5)),
    "sum_of_sines": (
        "amplitudes = [0.3, 0.1]\nomegas = [1.0, 3.0]\nphases = [0.0, 0.2]\noffset = 0.05",
        R.SumOfSines([0.3, 0.1], [1.0, 3.0], [0.0, 0.2], 0.05),
    ),
    "polynomial": ("coefficients = [0.1, 0.02, -0.001]", R.Polynomial([0.1, 0.02, -0.001])),
    "smooth_step": (
        "initial = 0.0\nfinal = 0.3\nstart = 0.5\nduration = 2.0",
        R.SmoothStep(0.0, 0.3, 0.5, 2.0),
    ),
    "python": ('function = "my_refs:ramp"', R.PythonReference(lambda t: (0.01 * t, 0.01, 0.0))),
}


@pytest.mark.parametrize("kind", sorted(REFERENCE_TABLES))
def test_every_reference_type_through_a_scenario_file(
    kind: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "my_refs.py").write_text(
        "def ramp(t):\n    return (0.01 * t, 0.01, 0.0)\n", encoding="utf-8"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    body, expected = REFERENCE_TABLES[kind]
    path = tmp_path / "s.toml"
    path.write_text(
        f'name = "ref"\n[reference]\ntype = "{kind}"\n{body}\n[simulation]\nt_end = 0.05\n',
        encoding="utf-8",
    )
    case = load_scenario(path, allow_code=True)
    ref = case.make_reference()
    for t in (0.0, 0.3, 1.7, 4.0):
        assert ref(t) == expected(t)
    plant, ctrl, ref2 = case.build()
    res = fxtc.simulate(plant, ctrl, case.x0, case.t_end, case.dt, ref2, progress=False)
    assert len(res) == 51 and tuple(res.xd[-1]) == expected(0.05)
    assert pickle.loads(pickle.dumps(case)).make_reference()(1.0) == expected(1.0)


@pytest.mark.parametrize(
    ("table", "pattern"),
    [
        ({"type": "sum_of_sines", "amplitudes": [0.3], "omegas": [1.0, 2.0]}, r"omegas"),
        ({"type": "sum_of_sines", "amplitudes": [0.3]}, r"reference\.omegas: missing"),
        ({"type": "constant", "value": "high"}, r"reference\.value"),
        ({"type": "constant", "value": 0.1, "omega": 1.0}, r"reference\.omega: unknown key"),
        ({"type": "polynomial", "coefficients": []}, r"reference\.coefficients"),
        ({"type": "smooth_step", "initial": 0.0, "final": 1.0, "duration": 0.0}, "duration"),
        ({"type": "python", "function": "no_such_module_xyz:f"}, r"reference\.function"),
        ({"type": "sine", "amplitude": 1.0, "omega": 1.0, "value": 2.0}, r"reference\.value"),
    ],
)
def test_bad_reference_tables_name_file_and_entry(table: dict[str, Any], pattern: str) -> None:
    with pytest.raises(ConfigError, match=pattern) as info:
        scenario_from_dict({"reference": table}, source="my.toml", allow_code=True)
    assert str(info.value).startswith("my.toml: ") and "\n" not in str(info.value)
