"""Figures render under Agg and show the expected content."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from fxtc import faults, plants, plotting, presets
from fxtc.reference import ReferenceController
from fxtc.simulation import SimulationResult, Sine, simulate
from matplotlib.figure import Figure


@pytest.fixture(scope="module")
def em_result() -> SimulationResult:
    plant = plants.Electromechanical(faults.AdditiveFault(faults.Abrupt(0.02)))
    ctrl = ReferenceController.from_config(presets.electromechanical_config())
    return simulate(plant, ctrl, plant.x0, 0.05, 1e-4, Sine(1.0, 1.0))


@pytest.fixture(scope="module")
def a_result() -> SimulationResult:
    plant = plants.ExampleA(faults.AdditiveFault(faults.Incipient(0.1, 8.0)))
    ctrl = ReferenceController.from_config(presets.example_a_config())
    return simulate(plant, ctrl, plant.x0, 0.2, 1e-3, Sine(0.5, 1.0))


def test_every_figure_renders(a_result: SimulationResult, em_result: SimulationResult) -> None:
    before = plt.get_fignums()
    for res in (a_result, em_result):
        figs = plotting.plot_all(res, title="t")
        assert list(figs) == list(plotting.FIGURES)
        for fig in figs.values():
            assert isinstance(fig, Figure)
            fig.canvas.draw()  # renders with Agg
    assert plt.get_fignums() == before  # no pyplot figure was created


def test_tracking_error_figure_content(a_result: SimulationResult) -> None:
    fig = plotting.plot_tracking_error(a_result)
    (ax,) = fig.axes
    line = ax.get_lines()[0]
    np.testing.assert_array_equal(line.get_ydata(), a_result.z[:, 0])
    legend = ax.get_legend()
    assert legend is not None
    labels = [t.get_text() for t in legend.get_texts()]
    assert "z1" in labels and any("T0 = 0.1" in s for s in labels)


def test_state_figures_have_bounds_and_one_axes_per_state(em_result: SimulationResult) -> None:
    fig = plotting.plot_states(em_result)
    assert len(fig.axes) == 2  # q_dot and I
    assert fig.axes[1].get_ylabel() == "I [A]"
    ydata = [ln.get_ydata() for ln in fig.axes[1].get_lines()]
    assert any(np.allclose(y, 20.0) for y in ydata) and any(np.allclose(y, -20.0) for y in ydata)
    fig = plotting.plot_tracking(em_result)
    (ax,) = fig.axes
    assert any(np.allclose(ln.get_ydata(), 1.2) for ln in ax.get_lines())
    fig = plotting.plot_theta_hat(em_result)
    assert (
        len([ln for ln in fig.axes[0].get_lines() if str(ln.get_label()).startswith("Theta")]) == 3
    )
    fig = plotting.plot_control_input(em_result)
    assert fig.axes[0].get_ylabel() == "control input V [V]"


def test_save_figures(tmp_path: Path, a_result: SimulationResult) -> None:
    paths = plotting.save_figures(a_result, tmp_path / "figs", prefix="case_")
    assert [p.name for p in paths] == [f"case_{n}.png" for n in plotting.FIGURES]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000


def test_envelope_keeps_extrema_and_bounds_size() -> None:
    t = np.arange(200_001) * 1e-4
    y = np.sin(40 * t) + 0.01 * t
    y[123_457] = 7.0
    y[98_765] = -9.0
    te, ye = plotting.envelope(t, y, max_points=1000)
    assert len(te) <= 1002 and np.all(np.diff(te) > 0)
    assert ye.max() == 7.0 and ye.min() == -9.0
    assert te[0] == 0.0 and te[-1] == t[-1]
    assert set(np.round(te / 1e-4).astype(int)) <= set(range(len(t)))
    short_t, short_y = plotting.envelope(t[:10], y[:10])
    assert short_t is not None and len(short_y) == 10
    with pytest.raises(ValueError, match="max_points"):
        plotting.envelope(t, y, max_points=2)


@pytest.mark.filterwarnings("ignore::fxtc.errors.FxtcWarning")
def test_truncated_result_plots(tmp_path: Path) -> None:
    plant = plants.ExampleA()
    ctrl = ReferenceController.from_config(presets.example_a_config())
    res = simulate(plant, ctrl, (0.9, 0.0), 0.1, 1e-3, Sine(0.5, 1.0))
    assert len(res) == 0
    for fig in plotting.plot_all(res).values():
        fig.canvas.draw()
