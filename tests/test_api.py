"""Meta-tests of the public Python API: exports and numpydoc parameter documentation."""

from __future__ import annotations

import inspect
import math
import re
import subprocess
import sys
from collections.abc import Iterator
from decimal import Decimal
from fractions import Fraction
from typing import Any

import fxtc
import numpy as np
import pytest
from fxtc import (
    _checks,
    analysis,
    baselines,
    case,
    cli,
    config,
    faults,
    plants,
    plotting,
    presets,
    protocol,
    reference,
    reproduce,
    scenario,
    simulation,
    study,
)
from fxtc.analysis import fixed_time, monte_carlo, runs
from fxtc.analysis import plot as analysis_plot
from fxtc.study import cases as study_cases
from fxtc.study import report as study_report
from fxtc.study import run as study_run

MODULES = [
    _checks,
    config,
    case,
    scenario,
    protocol,
    faults,
    plants,
    plotting,
    presets,
    reference,
    reproduce,
    simulation,
    cli,
    baselines,
    analysis,
    runs,
    monte_carlo,
    fixed_time,
    analysis_plot,
    study,
    study_cases,
    study_run,
    study_report,
]


def _public_callables() -> Iterator[tuple[str, Any]]:
    for mod in MODULES:
        for name in mod.__all__:
            obj = getattr(mod, name)
            if inspect.isfunction(obj):
                yield f"{mod.__name__}.{name}", obj
            elif inspect.isclass(obj) and obj.__module__ == mod.__name__:
                if getattr(obj, "_is_protocol", False):
                    continue  # an interface: its members are described by the class docstring
                if obj.__doc__:
                    yield f"{mod.__name__}.{name}", obj
                for meth_name, meth in vars(obj).items():
                    if meth_name.startswith("_") or not inspect.isfunction(meth):
                        continue
                    yield f"{mod.__name__}.{name}.{meth_name}", meth
                if isinstance(vars(obj).get("from_config"), classmethod):
                    yield f"{mod.__name__}.{name}.from_config", obj.from_config  # type: ignore[attr-defined]


CALLABLES = list(_public_callables())


def test_exports() -> None:
    for name in fxtc.__all__:
        assert hasattr(fxtc, name), name
    assert isinstance(fxtc.__version__, str) and re.match(r"\d+\.\d+", fxtc.__version__)
    assert issubclass(fxtc.BarrierViolation, fxtc.FxtcError)
    assert fxtc.plants is plants and fxtc.faults is faults and fxtc.plotting is plotting
    assert fxtc.presets is presets
    assert fxtc.analysis is analysis and fxtc.baselines is baselines
    assert len(CALLABLES) > 60


@pytest.mark.parametrize(("qualname", "obj"), CALLABLES, ids=[q for q, _ in CALLABLES])
def test_every_parameter_is_documented(qualname: str, obj: Any) -> None:
    doc = inspect.getdoc(obj)
    assert doc, f"{qualname} has no docstring"
    target = obj.__init__ if inspect.isclass(obj) else obj
    try:
        sig = inspect.signature(target)
    except (TypeError, ValueError):  # pragma: no cover - builtins
        return
    params = [
        p
        for p in sig.parameters.values()
        if p.name not in ("self", "cls") and p.kind is not inspect.Parameter.VAR_KEYWORD
    ]
    if not params:
        return
    assert "Parameters\n----------" in doc, f"{qualname}: no Parameters section"
    section = doc.split("Parameters\n----------", 1)[1]
    for p in params:
        name = ("*" + p.name) if p.kind is inspect.Parameter.VAR_POSITIONAL else p.name
        assert re.search(rf"^{re.escape(name)}\b.*:", section, re.M) or re.search(
            rf"^{re.escape(name)}\s*$", section, re.M
        ), f"{qualname}: parameter {p.name!r} undocumented"


def test_unknown_keyword_arguments_raise_type_error() -> None:
    with pytest.raises(TypeError):
        faults.Incipient(1.0, 8.0, rate=3.0)  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        plants.ExampleA(fault=None, noise=True)  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        simulation.Sine(1.0, 1.0, freq=2.0)  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        reproduce.default_cases(t_end=1.0, dt=1e-3)  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        config.validate_config({}, strict=True)  # type: ignore[call-arg]


def _controllers() -> list[Any]:
    cfg = presets.example_a_config("paper")
    return [
        fxtc.Controller.from_config(cfg),
        reference.ReferenceController.from_config(cfg),
        baselines.example_a_baseline("dsc"),
        baselines.example_a_baseline("blf", feedforward=False),
    ]


def test_every_controller_satisfies_the_protocol() -> None:
    for ctrl in _controllers():
        assert isinstance(ctrl, fxtc.StepController), type(ctrl).__name__
        assert ctrl.order == 2 and not ctrl.initialized
        u = ctrl.step([0.2, -0.3], 0.0, 1.0, 0.0, 1e-3)
        assert math.isfinite(u) and ctrl.initialized
        for arr, size in (
            (ctrl.z, 2),
            (ctrl.varrho, 2),
            (ctrl.theta_hat, 2),
            (ctrl.filter_state, 1),
        ):
            assert isinstance(arr, np.ndarray) and arr.shape == (size,)
        assert isinstance(ctrl.to_config(), dict)
    assert not isinstance(object(), fxtc.StepController)


BAD_STEPS = [
    ((["a", 0.0], 0.0, 0.0, 0.0, 1e-3), TypeError),
    (("ab", 0.0, 0.0, 0.0, 1e-3), TypeError),
    ((None, 0.0, 0.0, 0.0, 1e-3), TypeError),
    (([0.2, -0.3], "0", 0.0, 0.0, 1e-3), TypeError),
    (([0.2, -0.3], 0.0, None, 0.0, 1e-3), TypeError),
    (([0.2, -0.3], 0.0, 0.0, 0.0, "1e-3"), TypeError),
    (([0.2, -0.3], 0.0, 0.0, 0.0, True), TypeError),
    (([0.2, True], 0.0, 0.0, 0.0, 1e-3), TypeError),
    (([10**400, 0.0], 0.0, 0.0, 0.0, 1e-3), TypeError),
    (([Fraction(1, 5), 0.0], 0.0, 0.0, 0.0, 1e-3), TypeError),
    (([0.2, -0.3], Decimal("0.1"), 0.0, 0.0, 1e-3), TypeError),
    (([0.2, -0.3], 0.0, 0.0, 0.0, np.array(1e-3)), TypeError),
    (([0.2, -0.3], 0.0, 1j, 0.0, 1e-3), TypeError),
    (([0.2], 0.0, 0.0, 0.0, 1e-3), fxtc.InputError),
    (([0.2, -0.3, 0.0], 0.0, 0.0, 0.0, 1e-3), fxtc.InputError),
    ((np.zeros((2, 1)), 0.0, 0.0, 0.0, 1e-3), fxtc.InputError),
    (([0.2, math.nan], 0.0, 0.0, 0.0, 1e-3), fxtc.InputError),
    (([0.2, -0.3], math.inf, 0.0, 0.0, 1e-3), fxtc.InputError),
    (([0.2, -0.3], 0.0, 0.0, math.nan, 1e-3), fxtc.InputError),
    (([0.2, -0.3], 0.0, 0.0, 0.0, 0.0), fxtc.InputError),
    (([0.2, -0.3], 0.0, 0.0, 0.0, -1.0), fxtc.InputError),
    (([0.2, -0.3], 0.0, 0.0, 0.0, math.inf), fxtc.InputError),
    (([0.2, -0.3], 0.0, 0.0, 0.0, np.zeros(2)), fxtc.InputError),
]


@pytest.mark.parametrize(("args", "kind"), BAD_STEPS, ids=[str(i) for i in range(len(BAD_STEPS))])
def test_every_controller_raises_the_same_exception_type(args: tuple, kind: type) -> None:
    for ctrl in _controllers():
        with pytest.raises(kind) as info:
            ctrl.step(*args)
        assert type(info.value) is kind, (type(ctrl).__name__, info.value)
        assert not ctrl.initialized, type(ctrl).__name__
        if isinstance(info.value, fxtc.InputError):
            assert info.value.argument in ("x", "xd", "xd_dot", "xd_ddot", "dt")


def test_checkers_message_format() -> None:
    with pytest.raises(TypeError, match=r"^kb\[1\]: expected a real number, got str$"):
        _checks.finite("a", "kb", index=1)
    with pytest.raises(fxtc.ConfigError, match=r"^kb\[1\] = -1\.0: must be > 0$") as info:
        _checks.positive(-1, "kb", index=1)
    assert (info.value.field, info.value.index, info.value.value) == ("kb", 1, -1.0)
    with pytest.raises(fxtc.InputError, match=r"^dt = -1e-320: must be > 0$") as err:
        _checks.positive(-1e-320, "dt", error=fxtc.InputError)
    with pytest.raises(fxtc.ConfigError, match=r"^t = -1e\+308: must be > 0$"):
        _checks.positive(-1e308, "t")
    with pytest.raises(fxtc.ConfigError, match=r"^n = 1: must be <= 0$"):
        _checks.integer(1, "n", maximum=0)
    assert _checks.show(10**400) == "<int of 1329 bits>" and len(_checks.show("x" * 500)) <= 60
    assert _checks.real(np.float32(0.5), "a") == 0.5 and _checks.real(np.int8(2), "a") == 2.0
    for bad in (np.array(2.0), True, 1j, "1", None):
        with pytest.raises(TypeError):
            _checks.real(bad, "a")
    with pytest.raises(TypeError, match=r"got int \(too large for a float, 1329 bits\)"):
        _checks.real(10**400, "alpha")
    with pytest.raises(fxtc.ConfigError, match=r"^x: expected 2 entries, got 3$"):
        _checks.vector([1, 2, 3], "x", 2)
    with pytest.raises(fxtc.ConfigError, match=r"expected one of 'a', 'b'"):
        _checks.choice("c", "kind", ("a", "b"))
    assert err.value.argument == "dt"


def test_submodules_are_reachable_after_import_fxtc() -> None:
    # `import fxtc; fxtc.montecarlo.run(...)` is how the README calls a sweep: every
    # submodule the docs name resolves from the package, and a typo still fails.
    code = (
        "import sys, fxtc\n"
        "assert 'fxtc.montecarlo' not in sys.modules\n"
        "assert callable(fxtc.montecarlo.run)\n"
        "for name in ('analysis', 'baselines', 'case', 'claims', 'control', 'feasibility',\n"
        "             'protocol', 'reference', 'references', 'reproduce', 'scenario', 'study'):\n"
        "    assert getattr(fxtc, name).__name__ == 'fxtc.' + name, name\n"
        "    assert name in dir(fxtc), name\n"
        "try:\n"
        "    fxtc.montecarl\n"
        "except AttributeError as e:\n"
        "    assert 'montecarl' in str(e)\n"
        "else:\n"
        "    raise SystemExit('a misspelt submodule resolved')\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
