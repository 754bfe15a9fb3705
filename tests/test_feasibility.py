"""Feasibility tools: admissibility of a start, admissible starts and sets, barriers from bounds."""

from __future__ import annotations

import copy
import json
import math
import warnings

import fxtc
import matplotlib.pyplot as plt
import numpy as np
import pytest
from fxtc import feasibility as F
from fxtc import plants, presets
from fxtc.errors import ConfigError, FxtcWarning, InputError

REF0 = fxtc.Sine(0.5, 1.0)(0.0)


@pytest.mark.parametrize("mode", ["paper", "compensated"])
def test_admissibility_agrees_with_the_first_step(mode: str) -> None:
    ctrl = presets.example_a(mode)
    rng = np.random.default_rng(3)
    for x in rng.uniform([-0.6, -1.5], [0.6, 1.5], size=(40, 2)).tolist():
        rep = F.admissibility(ctrl, x, *REF0)
        probe = copy.copy(ctrl)
        try:
            probe.step(x, *REF0, 1e-3)
        except fxtc.BarrierViolation as err:
            assert not rep.admissible and rep.stage == err.index
            assert rep.z[err.index - 1] == err.z
            assert rep.margin[err.index - 1] <= 0.0
            assert all(m > 0.0 for m in rep.margin[: err.index - 1])
            assert rep.reason is not None and f"stage {err.index}" in rep.reason
            assert rep.suggestion is not None
            assert F.admissibility(ctrl, list(rep.suggestion), *REF0).admissible
        else:
            assert rep.admissible and rep.stage is None and rep.reason is None
            np.testing.assert_array_equal(rep.z, probe.z)
            np.testing.assert_array_equal(rep.varrho, probe.varrho)
            np.testing.assert_allclose(rep.margin, np.asarray(rep.kb) - np.abs(probe.z))


def test_admissibility_leaves_the_controller_unchanged() -> None:
    ctrl = presets.example_a()
    ctrl.step([0.2, -0.3], *REF0, 1e-3)
    state = ctrl.get_state().copy()
    z = ctrl.z.copy()
    F.admissibility(ctrl, [0.2, 0.9], *REF0)
    F.admissibility(ctrl, [0.1, -0.2], *REF0)
    np.testing.assert_array_equal(ctrl.get_state(), state)
    np.testing.assert_array_equal(ctrl.z, z)


def test_admissibility_third_order_and_stage_one() -> None:
    ctrl = presets.electromechanical()
    rep = F.admissibility(ctrl, [0.2, 0.0, 0.0], 0.0, 1.0)
    # A report for every stage; refused stages say which and why.
    assert len(rep.z) == len(rep.kb) == len(rep.margin) == 3
    if not rep.admissible:
        assert rep.stage is not None and rep.stage >= 2
        assert all(math.isnan(v) for v in rep.z[rep.stage :])
        assert "kb_" in str(rep)
    bad = F.admissibility(presets.example_a(), [2.0, 0.0], *REF0)
    assert not bad.admissible and bad.stage == 1 and bad.suggestion is None
    assert math.isnan(bad.z[1])
    json.dumps(bad.to_dict())  # NaN written as null
    assert bad.to_dict()["z"][1] is None
    with pytest.raises(InputError):
        F.admissibility(presets.example_a(), [0.1, 0.2, 0.3], *REF0)


def test_public_names() -> None:
    assert fxtc.admissibility is F.admissibility
    assert fxtc.admissible_start is F.admissible_start


@pytest.mark.parametrize("mode", ["paper", "compensated"])
def test_admissible_start(mode: str) -> None:
    ctrl = presets.example_a(mode)
    before = ctrl.get_state().copy()
    for z1 in (-0.5, 0.0, 0.3):
        for off in (-0.5, 0.0, 0.9):
            x = fxtc.admissible_start(ctrl, z1, offsets=off)
            rep = F.admissibility(ctrl, x, *REF0)
            assert rep.admissible
            assert rep.z[0] == pytest.approx(z1)
            assert rep.z[1] == pytest.approx(off * rep.kb[1], abs=1e-9)
    np.testing.assert_array_equal(ctrl.get_state(), before)
    with pytest.raises(ConfigError, match="z1_0") as err:
        fxtc.admissible_start(ctrl, 0.6)
    assert err.value.field == "z1_0"
    with pytest.raises(ConfigError, match="offsets") as err:
        fxtc.admissible_start(ctrl, 0.1, offsets=[1.0])
    with pytest.raises(TypeError):
        fxtc.admissible_start(ctrl, "0.1")  # type: ignore[arg-type]


@pytest.mark.parametrize("mode", ["paper", "compensated"])
@pytest.mark.parametrize("offset", [0.0, 0.5, -0.5])
def test_unchecked_admissible_start_places_z1_and_z2(mode: str, offset: float) -> None:
    ctrl = presets.example_a(mode)
    x0 = fxtc.admissible_start(ctrl, 0.45, offsets=offset, check=False)
    assert not ctrl.initialized  # the probe ran on a copy
    assert x0 == fxtc.admissible_start(ctrl, 0.45, offsets=offset)
    ctrl.step(x0, *REF0, 1e-3)
    assert ctrl.z[0] == pytest.approx(0.45, abs=1e-12)
    assert ctrl.z[1] == pytest.approx(offset * 1.0, abs=1e-9)
    assert abs(x0[1]) > 1.0  # |varrho_1(0)| is large that close to the barrier
    with pytest.raises(ConfigError, match="z1_0"):
        fxtc.admissible_start(presets.example_a(mode), 0.6, check=False)


def test_admissible_start_third_order() -> None:
    ctrl = presets.electromechanical()
    x = fxtc.admissible_start(ctrl, 0.1, fxtc.Sine(1.0, 1.0), offsets=[0.2, -0.2])
    rep = F.admissibility(ctrl, x, *fxtc.Sine(1.0, 1.0)(0.0))
    assert rep.admissible
    np.testing.assert_allclose(rep.z, [0.1, 0.2 * rep.kb[1], -0.2 * rep.kb[2]], atol=1e-9)


def test_admissible_set_small_grid() -> None:
    res = F.admissible_set("paper", (9, 7), horizon=0.2)
    d = res.to_dict()
    assert d["grid"] == [9, 7]
    assert res.admissible.shape == (7, 9)
    assert 0.0 < d["fraction_admissible"] < 1.0
    f = d["fraction_admissible_exceeding_x_bounds"]
    assert f is not None and 0.0 <= f <= 1.0
    assert not (res.exceeds & ~res.admissible).any()
    np.testing.assert_allclose(d["box"], [[-0.6, 0.6], [-1.0, 1.0]], atol=1e-12)
    # Cell by cell, the mask is what admissibility says.
    ctrl = presets.example_a("paper")
    for j in (0, 3, 6):
        for i in (0, 4, 8):
            x = [float(res.x1[i]), float(res.x2[j])]
            assert res.admissible[j, i] == F.admissibility(ctrl, x, *REF0).admissible
    # An exceeding start does leave the box.
    if res.exceeds.any():
        j, i = (int(v[0]) for v in np.nonzero(res.exceeds))
        run = fxtc.simulate(
            plants.ExampleA(), presets.example_a("paper"), [res.x1[i], res.x2[j]], 0.2, 1e-3,
            fxtc.Sine(0.5, 1.0), progress=False,
        )  # fmt: skip
        assert (np.abs(run.x) >= np.asarray(plants.ExampleA.state_bounds)).any()
    json.dumps(d)


def test_admissible_set_peak_u_is_the_peak_of_each_run() -> None:
    res = F.admissible_set("compensated", (5, 4), horizon=0.2)
    assert res.peak_u is not None and res.peak_u.shape == res.admissible.shape
    assert np.array_equal(np.isfinite(res.peak_u), res.admissible)
    j, i = (int(v[0]) for v in np.nonzero(res.admissible))
    run = fxtc.simulate(
        plants.ExampleA(), presets.example_a("compensated"), [res.x1[i], res.x2[j]], 0.2, 1e-3,
        fxtc.Sine(0.5, 1.0), progress=False,
    )  # fmt: skip
    assert res.peak_u[j, i] == pytest.approx(np.max(np.abs(run.u)), rel=1e-12)
    assert F.admissible_set("paper", (3, 3), horizon=0.0).peak_u is None


def test_admissible_set_modes_differ_and_no_runs() -> None:
    a = F.admissible_set("paper", (11, 11), horizon=0.0)
    b = F.admissible_set("compensated", (11, 11), horizon=0.0)
    assert a.fraction_admissible_exceeding_x_bounds is None
    assert not np.array_equal(a.admissible, b.admissible)
    with pytest.raises(ConfigError, match="grid"):
        F.admissible_set("paper", (0, 3))
    with pytest.raises(ConfigError, match="box"):
        F.admissible_set("paper", (3, 3), box=((1.0, -1.0), (0.0, 1.0)), horizon=0.0)
    with pytest.raises(ConfigError, match="mode"):
        F.admissible_set("fast", (3, 3), horizon=0.0)


def test_plot_admissible_set_into_own_axes() -> None:
    res = F.admissible_set("compensated", (5, 5), horizon=0.0)
    fig, (ax1, ax2) = plt.subplots(1, 2)
    out = F.plot_admissible_set(res, ax=ax2)
    assert out is fig
    assert ax2.patches and not ax1.patches
    assert "compensated" in ax2.get_title()
    plt.close(fig)
    fig2 = F.plot_admissible_set(res, title="t")
    assert fig2.axes[0].get_title() == "t"
    plt.close(fig2)


def test_document_and_figure_of_both_modes() -> None:
    sets = F.example_a_admissible((5, 5), horizon=0.05)
    doc = F.admissible_document(sets)
    assert set(doc) == {"example_a"} and set(doc["example_a"]) == {"paper", "compensated"}
    for mode, d in doc["example_a"].items():
        assert d["grid"] == [5, 5]
        assert d["fraction_admissible"] == sets[mode].fraction_admissible
        assert "fraction_admissible_exceeding_x_bounds" in d
    json.dumps(doc)
    fig = F.plot_admissible_sets(sets)
    assert len(fig.axes) == 2
    plt.close(fig)


def test_barriers_from_state_bounds() -> None:
    assert F.barriers_from_state_bounds([0.6], 0.5) == [pytest.approx(0.1)]
    assert F.barriers_from_state_bounds([1.5, 5.0], 1.0, [3.0]) == [0.5, 2.0]
    with pytest.warns(FxtcWarning, match="full-state guarantee holds for x_1 only"):
        kb = F.barriers_from_state_bounds([0.6, 1.0], 0.5)
    assert kb[0] == pytest.approx(0.1) and kb[1] is None
    with pytest.raises(ConfigError, match="cannot hold"):
        F.barriers_from_state_bounds([0.5, 1.0], 0.5, [0.1])
    with pytest.raises(ConfigError, match="cannot hold for x_2") as err:
        F.barriers_from_state_bounds([0.6, 1.0], 0.5, [1.2])
    assert err.value.index == 1
    with pytest.raises(ConfigError, match="varrho_bounds"):
        F.barriers_from_state_bounds([0.6, 1.0], 0.5, strict=True)
    with pytest.raises(ConfigError, match="expected 1"):
        F.barriers_from_state_bounds([0.6, 1.0], 0.5, [0.1, 0.2])
    with pytest.raises(ConfigError, match=r"state_bounds\[1\]"):
        F.barriers_from_state_bounds([0.6, -1.0], 0.5, [0.1])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        F.barriers_from_state_bounds([0.6], 0.5)  # n = 1: nothing to warn about


def test_varrho_bounds_from_a_run() -> None:
    res = fxtc.simulate(
        plants.ExampleA(), presets.example_a(), [0.2, -0.3], 0.5, 1e-3, fxtc.Sine(0.5, 1.0),
        progress=False,
    )  # fmt: skip
    vb = F.varrho_bounds(res.varrho)
    assert vb == [float(np.max(np.abs(res.varrho[:, 0])))]
    with pytest.raises(ValueError, match="shape"):
        F.varrho_bounds(np.zeros(3))


def _documented_callables() -> list[tuple[str, object]]:
    import inspect

    from fxtc import references

    mods: list[object] = [F, references]
    try:
        import fxtc.control

        mods.append(fxtc.control)
    except ImportError:  # pragma: no cover - python-control not installed
        pass
    out: list[tuple[str, object]] = []
    for mod in mods:
        for name in mod.__all__:  # type: ignore[attr-defined]
            obj = getattr(mod, name)
            if inspect.isfunction(obj) or inspect.isclass(obj):
                out.append((f"{mod.__name__}.{name}", obj))  # type: ignore[attr-defined]
                if inspect.isclass(obj):
                    out += [
                        (f"{mod.__name__}.{name}.{m}", f)  # type: ignore[attr-defined]
                        for m, f in vars(obj).items()
                        if not m.startswith("_") and inspect.isfunction(f)
                    ]
    return out


DOCUMENTED = _documented_callables()


@pytest.mark.parametrize(("qualname", "obj"), DOCUMENTED, ids=[q for q, _ in DOCUMENTED])
def test_every_parameter_is_documented(qualname: str, obj: object) -> None:
    import inspect
    import re

    doc = inspect.getdoc(obj)
    assert doc, f"{qualname} has no docstring"
    target = obj.__init__ if inspect.isclass(obj) else obj  # type: ignore[misc]
    params = [
        p for p in inspect.signature(target).parameters.values() if p.name not in ("self", "cls")
    ]
    if not params:
        return
    assert "Parameters\n----------" in doc, f"{qualname}: no Parameters section"
    section = doc.split("Parameters\n----------", 1)[1]
    for p in params:
        assert re.search(rf"^{re.escape(p.name)}\b.*:", section, re.M), (
            f"{qualname}: parameter {p.name!r} undocumented"
        )
