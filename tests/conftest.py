"""Shared fixtures. Plots are rendered with the non-interactive Agg backend."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import pytest

VECTOR_DIR = Path(__file__).parent / "data" / "vectors"
VECTOR_NAMES = ("example_a_paper", "example_a_compensated", "electromechanical_paper")


def load_vector(name: str) -> dict[str, Any]:
    """Load one conformance vector file by stem."""
    return json.loads((VECTOR_DIR / f"{name}.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="session")
def controller_cls() -> Any:
    """The compiled controller class ``fxtc.Controller`` (never silently replaced)."""
    import fxtc

    return fxtc.Controller


@pytest.fixture(params=VECTOR_NAMES)
def vector(request: pytest.FixtureRequest) -> dict[str, Any]:
    """Each conformance vector file in turn."""
    return load_vector(request.param)
