"""Ctrl-C while ``simulate_many(client=)`` submits its blocks (issue 23, item 4).

Reproducer: Ctrl-C during ``client.map``, before any block was collected, raised a bare
``KeyboardInterrupt``. Now the call returns the table with ``complete = False``, every run
marked interrupted, as a Ctrl-C while the blocks are collected does.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from fxtc import presets
from fxtc.ensemble import simulate_many
from test_ensemble_failures import INNER, REF, _Client


class _InterruptedClient(_Client):
    """A client whose ``map`` is interrupted by Ctrl-C before it returns its futures."""

    def __init__(self) -> None:
        super().__init__()
        self.mapped = 0

    def map(self, func: Any, payloads: list[Any], key: list[str], **kwargs: Any) -> list[Any]:
        self.mapped += 1
        raise KeyboardInterrupt


def test_ctrl_c_while_the_blocks_are_submitted_returns_an_incomplete_table() -> None:
    pytest.importorskip("distributed")
    x0 = np.tile([0.2, -0.3], (5, 1)) + np.linspace(0, 0.05, 5)[:, None]
    client = _InterruptedClient()
    cfg = presets.example_a_config()
    res = simulate_many(INNER, cfg, x0, 0.1, 1e-3, REF, client=client, block_size=2)
    assert client.mapped == 1 and not res.complete
    assert list(res.metrics["run"]) == list(range(5)) and not res.done.any()
    violations = list(res.metrics["violation"])
    assert violations[0].startswith("interrupted: block of runs 0..1 not finished")
    assert violations[4].startswith("interrupted: block of runs 4..4 not finished")
    assert not res.ok.any()
