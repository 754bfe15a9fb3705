"""Shared fixtures. Plots are rendered with the non-interactive Agg backend."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import pytest

VECTOR_DIR = Path(__file__).parent / "data" / "vectors"
VECTOR_NAMES = (
    "example_a_paper",
    "example_a_compensated",
    "electromechanical_paper",
    "example_a_compensated_implicit",
)


def load_vector(name: str) -> dict[str, Any]:
    """Load one conformance vector file by stem."""
    return json.loads((VECTOR_DIR / f"{name}.json").read_text(encoding="utf-8"))


def sweep_doc(name: str, **sweep: Any) -> dict[str, Any]:
    """A short Monte Carlo sweep document of Example A (abrupt fault at 0.2 s); ``sweep``
    completes its ``sweep`` section."""
    return {
        "name": name,
        "simulation": {"t_end": 0.3},
        "fault": {"type": "abrupt", "T0": 0.2},
        "sweep": {"x0": {"half_width": [0.3, 0.6]}, **sweep},
    }


@pytest.fixture(scope="session")
def controller_cls() -> Any:
    """The compiled controller class ``fxtc.Controller`` (never silently replaced)."""
    import fxtc

    return fxtc.Controller


@pytest.fixture(params=VECTOR_NAMES)
def vector(request: pytest.FixtureRequest) -> dict[str, Any]:
    """Each conformance vector file in turn."""
    return load_vector(request.param)
