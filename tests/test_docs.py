"""The shared docstring entries of :mod:`fxtc._docs`: where they go and how a wrong one fails."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
from typing import Any

import fxtc
import pytest
from fxtc._docs import SHARED_PARAMETERS, shared_parameters

MARKER = re.compile(r"^\s*\{[^{}]+\}\s*$", re.M)


def _modules() -> list[Any]:
    out = []
    for info in pkgutil.walk_packages(fxtc.__path__, "fxtc."):
        try:
            out.append(importlib.import_module(info.name))
        except ImportError:  # an optional dependency (dask, matplotlib...) is missing
            continue
    return out


def test_the_entries_are_inserted_at_the_marker() -> None:
    doc = inspect.getdoc(fxtc.simulate)
    assert doc is not None
    section = doc.split("Parameters\n----------\n", 1)[1]
    names = [line.split(" : ")[0] for line in section.splitlines() if " : " in line]
    assert names[:7] == ["plant", "controller", "x0", "t_end", "dt", "reference", "substeps"]
    head, body = SHARED_PARAMETERS["controller"]
    assert "\n".join([head, *body]) in section
    assert not MARKER.search(doc)


def test_own_entries_keep_their_text_and_a_variant_has_its_name() -> None:
    def run(family: str, t_end: float, dt: float, x0: Any) -> None:
        """Run.

        Parameters
        ----------
        family : str
            Own text.
        {horizon, x0/many}
        """

    doc = inspect.getdoc(shared_parameters(run))
    assert doc is not None
    assert "family : str\n    Own text.\nt_end, dt : float\n" in doc
    assert "\nx0 : array_like\n    ``(n_x,)``" in doc


def test_an_unknown_key_fails_when_decorated() -> None:
    def run(plant: Any) -> None:
        """Run.

        Parameters
        ----------
        {plant/nonesuch}
        """

    with pytest.raises(ValueError, match=r"run: unknown shared parameter 'plant/nonesuch'"):
        shared_parameters(run)


def test_an_entry_for_a_parameter_not_taken_fails() -> None:
    def run(plant: Any) -> None:
        """Run.

        Parameters
        ----------
        {plant, horizon}
        """

    with pytest.raises(ValueError, match=r"'horizon' names 't_end', which it does not take"):
        shared_parameters(run)


def test_a_docstring_without_marker_fails() -> None:
    def run(plant: Any) -> None:
        """Run."""

    with pytest.raises(ValueError, match=re.escape("no {key, ...} marker line")):
        shared_parameters(run)


def test_no_marker_is_left_and_every_entry_is_used() -> None:
    used = set()
    for mod in _modules():
        for name, obj in vars(mod).items():
            if not (inspect.isfunction(obj) or inspect.isclass(obj)) or not obj.__doc__:
                continue
            assert not MARKER.search(obj.__doc__), f"{mod.__name__}.{name}: marker left"
            used.update(k for k, (head, _) in SHARED_PARAMETERS.items() if head in obj.__doc__)
    assert used == set(SHARED_PARAMETERS)
