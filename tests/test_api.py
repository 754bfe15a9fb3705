"""Meta-tests of the public Python API: exports and numpydoc parameter documentation."""

from __future__ import annotations

import inspect
import re
from collections.abc import Iterator
from typing import Any

import fxtc
import pytest
from fxtc import (
    analysis,
    baselines,
    cli,
    config,
    faults,
    plants,
    plotting,
    presets,
    reference,
    reproduce,
    simulation,
)

MODULES = [
    config,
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
]


def _public_callables() -> Iterator[tuple[str, Any]]:
    for mod in MODULES:
        for name in mod.__all__:
            obj = getattr(mod, name)
            if inspect.isfunction(obj):
                yield f"{mod.__name__}.{name}", obj
            elif inspect.isclass(obj) and obj.__module__ == mod.__name__:
                if obj.__doc__ and "Protocol" not in obj.__doc__:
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
