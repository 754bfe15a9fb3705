"""Error behaviour of the compiled controller: every configuration field against every kind
of bad value, malformed step inputs, barrier violations and overflow, and the guarantee that
no error changes the controller."""

from __future__ import annotations

import math
import re
from typing import Any

import fxtc
import numpy as np
import pytest
from controller_cases import example_a, generated_config, snapshot, vector_inputs
from fxtc.errors import BarrierViolation, ConfigError, FxtcError, InputError, NumericalError

NAN, INF = math.nan, math.inf

# --- configuration: field x bad value ----------------------------------------------------

# (field, index in the field, where the value sits in the dict)
SCALARS = ["alpha", "beta", "b"]
POSITIVE = ["kb", "c1", "c2", "c3", "a", "gamma"]
NON_NEGATIVE = ["r", "theta0"]
FIELDS = [*SCALARS, *POSITIVE, *NON_NEGATIVE, "tau", "width", "centers"]
BAD = ["nan", "inf", "-inf", "zero", "negative", "wrong-length", "wrong-type"]
CENTER_ROW, CENTER_COL = 2, 1  # element 2 * 3 + 1 = 7 of rbf[0].centers


def _location(field: str) -> tuple[str, str, int | None]:
    """(message prefix, ConfigError.field, ConfigError.index) of the entry under test."""
    if field in SCALARS:
        return field, field, None
    if field == "tau":
        return "tau[0]", "tau", 0
    if field == "width":
        return "rbf[1].width", "rbf[1].width", 1
    if field == "centers":
        return f"rbf[0].centers[{CENTER_ROW * 3 + CENTER_COL}]", "rbf[0].centers", 0
    return f"{field}[1]", field, 1


def _set(cfg: dict[str, Any], field: str, value: Any) -> None:
    if field in SCALARS:
        cfg[field] = value
    elif field == "tau":
        cfg["tau"][0] = value
    elif field == "width":
        cfg["rbf"][1]["width"] = value
    elif field == "centers":
        cfg["rbf"][0]["centers"][CENTER_ROW][CENTER_COL] = value
    else:
        cfg[field][1] = value


def _case(field: str, bad: str) -> tuple[dict[str, Any], Any]:
    """The broken configuration and the expected outcome: None (valid) or
    (regex, field, index, value-check)."""
    cfg = example_a()
    prefix, fname, index = _location(field)
    loc = re.escape(prefix)
    value = {"nan": NAN, "inf": INF, "-inf": -INF, "zero": 0.0, "negative": -1.0}.get(bad)
    if bad in ("nan", "inf", "-inf"):
        _set(cfg, field, value)
        return cfg, (rf"^{loc} = -?(nan|inf): must be finite", fname, index, value)
    if bad in ("zero", "negative"):
        _set(cfg, field, value)
        if field == "centers" or (field in NON_NEGATIVE and bad == "zero"):
            return cfg, None
        rule = {
            "alpha": r"must lie in \(0\.0, 1\.0\)",
            "beta": r"must be > 1\.0",
        }.get(field, r"must be >= 0" if field in NON_NEGATIVE else r"must be > 0")
        return cfg, (rf"^{loc} = -?[01]\.0: {rule}", fname, index, value)
    if bad == "wrong-type":
        _set(cfg, field, "x")
        return cfg, (rf"^{loc} = 'x': must be a real number", fname, index, "x")
    # wrong length
    if field in SCALARS:
        cfg[field] = [0.7, 0.8]
        return cfg, (rf"^{field} = \[0\.7, 0\.8\]: must be a real number", field, None, [0.7, 0.8])
    if field == "width":
        cfg["rbf"][1]["width"] = [2.0]
        return cfg, (r"^rbf\[1\]\.width = \[2\.0\]: must be", "rbf[1].width", 1, [2.0])
    if field == "centers":
        cfg["rbf"][0]["centers"][CENTER_ROW].append(0.0)
        return cfg, (
            rf"^rbf\[0\]\.centers row {CENTER_ROW}: expected 3 entries, got 4",
            "rbf[0].centers",
            0,
            4,
        )
    cfg[field].append(1.0)
    expected = 1 if field == "tau" else 2
    return cfg, (
        rf"^{field}: expected {expected} entries, got {expected + 1}",
        field,
        None,
        expected + 1,
    )


CASES = [(f, b) for f in FIELDS for b in BAD]


@pytest.mark.parametrize(("field", "bad"), CASES, ids=[f"{f}-{b}" for f, b in CASES])
def test_config_field_bad_value(field: str, bad: str) -> None:
    cfg, expected = _case(field, bad)
    if expected is None:
        fxtc.Controller.from_config(cfg)  # a valid value for this field
        return
    regex, fname, index, value = expected
    with pytest.raises(ConfigError, match=regex) as e:
        fxtc.Controller.from_config(cfg)
    err = e.value
    assert isinstance(err, ValueError) and isinstance(err, FxtcError)
    assert err.field == fname
    assert err.index == index
    if isinstance(value, float) and math.isnan(value):
        assert isinstance(err.value, float) and math.isnan(err.value)
    else:
        assert err.value == value


def test_every_field_rejects_every_non_finite_value() -> None:
    # The summary figure of the table above: no construction succeeds with a non-finite field.
    rejected = 0
    for field in FIELDS:
        for bad in ("nan", "inf", "-inf"):
            cfg, _ = _case(field, bad)
            with pytest.raises(ConfigError):
                fxtc.Controller.from_config(cfg)
            rejected += 1
    assert rejected == 3 * len(FIELDS)


@pytest.mark.parametrize(
    ("field", "value", "location"),
    [
        ("kb", 1e200, "kb[1]"),
        ("a", 1e-200, "a[1]"),
        ("tau", 1e-320, "tau[0]"),
        ("width", 1e-200, "rbf[1].width"),
        ("beta", 1e308, "beta"),
    ],
)
def test_config_derived_constant_overflow(field: str, value: float, location: str) -> None:
    cfg = example_a()
    _set(cfg, field, value)
    with pytest.raises(ConfigError, match=re.escape(location) + r" = .*overflow") as e:
        fxtc.Controller.from_config(cfg)
    assert e.value.value == value


def test_alpha_one_and_beta_one_are_rejected() -> None:
    for key, value, rule in (("alpha", 1.0, r"\(0\.0, 1\.0\)"), ("beta", 1.0, r"> 1\.0")):
        with pytest.raises(ConfigError, match=rule):
            fxtc.Controller.from_config(dict(example_a(), **{key: value}))


@pytest.mark.parametrize("key", ["order", "alpha", "beta", "b", "kb", "tau", "theta0", "rbf"])
def test_missing_key(key: str) -> None:
    cfg = example_a()
    del cfg[key]
    with pytest.raises(ConfigError, match=rf"^{key}: missing") as e:
        fxtc.Controller.from_config(cfg)
    assert e.value.field == key and e.value.index is None


@pytest.mark.parametrize("key", ["kbb", "Alpha", "theta_0", "gain"])
def test_unknown_key_is_refused(key: str) -> None:
    cfg = example_a()
    cfg[key] = 1.0
    with pytest.raises(ConfigError, match=rf"^{key}: unknown configuration key") as e:
        fxtc.Controller.from_config(cfg)
    assert e.value.field == key


def test_non_string_key_is_refused() -> None:
    cfg: dict[Any, Any] = example_a()
    cfg[3] = 1.0
    with pytest.raises(ConfigError, match="unknown configuration key"):
        fxtc.Controller.from_config(cfg)


@pytest.mark.parametrize("order", ["2", 2.0, True, None, [2]])
def test_order_must_be_an_integer(order: Any) -> None:
    with pytest.raises(ConfigError, match=r"^order = .*: must be an integer") as e:
        fxtc.Controller.from_config(dict(example_a(), order=order))
    assert e.value.field == "order"


def test_order_mismatch_with_lists() -> None:
    with pytest.raises(ConfigError, match=r"^rbf: expected 3 entries, got 2") as e:
        fxtc.Controller.from_config(dict(example_a(), order=3))
    assert e.value.field == "rbf" and e.value.value == 2


@pytest.mark.parametrize("mode", ["papr", "Paper", 3, None])
def test_unknown_mode(mode: Any) -> None:
    with pytest.raises(ConfigError, match=r"^mode = ") as e:
        fxtc.Controller.from_config(dict(example_a(), mode=mode))
    assert e.value.field == "mode"


@pytest.mark.parametrize(
    ("mutate", "match", "field"),
    [
        (lambda c: c.update(rbf=c["rbf"][:1]), r"^rbf: expected 2 entries, got 1", "rbf"),
        (lambda c: c.update(rbf="abc"), r"^rbf = 'abc': must be", "rbf"),
        (lambda c: c["rbf"].__setitem__(1, 5), r"^rbf\[1\] = 5: must be an object", "rbf"),
        (lambda c: c["rbf"][0].update(extra=1), r"^rbf\[0\]: unknown key 'extra'", "rbf[0].extra"),
        (lambda c: c["rbf"][1].pop("width"), r"^rbf\[1\]\.width: missing", "rbf[1].width"),
        (lambda c: c["rbf"][0].pop("centers"), r"^rbf\[0\]\.centers: missing", "rbf[0].centers"),
        (
            lambda c: c["rbf"][0].update(centers=[]),
            r"^rbf\[0\]\.centers: expected 3 entries, got 0",
            "rbf[0].centers",
        ),
        (
            lambda c: c["rbf"][0].update(centers=[1.0, 2.0, 3.0]),
            r"^rbf\[0\]\.centers row 0 = 1\.0: must be a list",
            "rbf[0].centers",
        ),
        (
            lambda c: c["rbf"][1].update(centers=np.zeros((4, 3))),
            r"^rbf\[1\]\.centers row 0: expected 4 entries, got 3",
            "rbf[1].centers",
        ),
        (lambda c: c.update(kb=0.6), r"^kb = 0\.6: must be a list", "kb"),
        (lambda c: c.update(kb="ab"), r"^kb = 'ab': must be a list", "kb"),
        (lambda c: c.update(kb={"a": 1}), r"^kb = \{'a': 1\}: must be a list", "kb"),
        (lambda c: c.update(kb=[0.6, True]), r"^kb\[1\] = True: must be a real number", "kb"),
        (lambda c: c.update(kb=[0.6, None]), r"^kb\[1\] = None: must be a real number", "kb"),
        (lambda c: c.update(kb=[0.6, [1.0]]), r"^kb\[1\] = \[1\.0\]: must be a real", "kb"),
        (lambda c: c.update(alpha=True), r"^alpha = True: must be a real number", "alpha"),
        (lambda c: c.update(alpha=np.array([0.6])), r"^alpha = array", "alpha"),
        (lambda c: c.update(alpha=0.7 + 0j), r"^alpha = \(0\.7\+0j\): must be a real", "alpha"),
    ],
)
def test_structure_errors(mutate: Any, match: str, field: str) -> None:
    cfg = example_a()
    mutate(cfg)
    with pytest.raises(ConfigError, match=match) as e:
        fxtc.Controller.from_config(cfg)
    assert e.value.field == field


@pytest.mark.parametrize("cfg", [None, [("order", 2)], "order=2", 2])
def test_config_must_be_a_mapping(cfg: Any) -> None:
    with pytest.raises(TypeError, match="cfg: expected a dict"):
        fxtc.Controller.from_config(cfg)


# --- step inputs -------------------------------------------------------------------------


@pytest.fixture
def running() -> Any:
    """Example A advanced by 20 samples of its vector file."""
    c = fxtc.Controller.from_config(example_a())
    for args in vector_inputs("example_a_paper")[:20]:
        c.step(*args)
    return c


GOOD = ([0.1, 0.0], 0.05, 0.5, 0.0, 1e-3)


def _args(**kw: Any) -> tuple[Any, ...]:
    names = ("x", "xd", "xd_dot", "xd_ddot", "dt")
    return tuple(kw.get(n, g) for n, g in zip(names, GOOD, strict=True))


INPUT_ERRORS = [
    ({"x": [0.1, 0.0, 0.0]}, "x", r"^x: expected shape \(2,\), got \(3,\)$"),
    ({"x": [0.1]}, "x", r"^x: expected shape \(2,\), got \(1,\)$"),
    ({"x": []}, "x", r"^x: expected shape \(2,\), got \(0,\)$"),
    ({"x": [0.0] * 10}, "x", r"got \(10,\)$"),
    ({"x": np.zeros(9)}, "x", r"got \(9,\)$"),
    ({"x": np.zeros((2, 2))}, "x", r"^x: expected shape \(2,\), got \(2, 2\)$"),
    ({"x": np.zeros((1, 2), dtype=np.float32)}, "x", r"got \(1, 2\)$"),
    ({"x": np.array(0.1)}, "x", r"got \(\)$"),
    ({"x": [[0.1, 0.2], [0.3, 0.4]]}, "x", r"got \(2, 2\)$"),
    ({"x": ([0.1], [0.2])}, "x", r"got \(2, 1\)$"),
    ({"x": [0.1, NAN]}, "x", r"^x\[1\] = nan: inputs must be finite"),
    ({"x": np.array([INF, 0.0])}, "x", r"^x\[0\] = inf"),
    ({"x": (0.0, -INF)}, "x", r"^x\[1\] = -inf"),
    ({"xd": NAN}, "xd", r"^xd = nan"),
    ({"xd_dot": INF}, "xd_dot", r"^xd_dot = inf"),
    ({"xd_ddot": -INF}, "xd_ddot", r"^xd_ddot = -inf"),
    ({"xd": np.array([0.1])}, "xd", r"^xd: expected a scalar, got an array of shape \(1,\)"),
    ({"dt": 0.0}, "dt", r"^dt = 0\.0: must be finite and > 0"),
    ({"dt": -1e-3}, "dt", r"^dt = -0\.001"),
    ({"dt": NAN}, "dt", r"^dt = nan"),
    ({"dt": INF}, "dt", r"^dt = inf"),
    ({"dt": 0}, "dt", r"^dt = 0"),
]


@pytest.mark.parametrize(("kw", "argument", "match"), INPUT_ERRORS)
def test_input_errors(running: Any, kw: dict[str, Any], argument: str, match: str) -> None:
    before = snapshot(running)
    with pytest.raises(InputError, match=match) as e:
        running.step(*_args(**kw))
    assert e.value.argument == argument
    assert isinstance(e.value, ValueError) and isinstance(e.value, FxtcError)
    assert snapshot(running) == before


TYPE_ERRORS = [
    ({"x": "ab"}, r"^x: expected a sequence or 1-D array of real numbers, got str"),
    ({"x": b"ab"}, r"got bytes"),
    ({"x": None}, r"got NoneType"),
    ({"x": 0.1}, r"got float"),
    ({"x": {0: 0.1, 1: 0.2}}, r"got dict"),
    ({"x": [0.1, "a"]}, r"^x\[1\]: expected a real number, got str"),
    ({"x": [0.1, None]}, r"^x\[1\]: expected a real number, got NoneType"),
    ({"x": [True, 0.0]}, r"^x\[0\]: expected a real number, got bool"),
    ({"x": np.array([1 + 1j, 0])}, r"^x: expected a real-valued array, got dtype complex128"),
    ({"x": np.array(["a", "b"])}, r"got dtype <U1"),
    ({"x": np.array([True, False])}, r"got dtype bool"),
    ({"x": [np.complex128(0.1), 0.0]}, r"^x\[0\]: expected a real number, got complex128"),
    ({"x": np.array([0.1, 0.2], dtype=object)}, r"got dtype object"),
    ({"xd": "0.1"}, r"^xd: expected a real number, got str"),
    ({"xd_dot": None}, r"^xd_dot: expected a real number, got NoneType"),
    ({"xd_ddot": [0.0]}, r"^xd_ddot: expected a real number, got list"),
    ({"dt": True}, r"^dt: expected a real number, got bool"),
    ({"dt": 1e-3 + 0j}, r"^dt: expected a real number, got complex"),
    ({"dt": np.bool_(True)}, r"^dt: expected a real number, got bool"),
    ({"xd": np.complex128(0.5)}, r"^xd: expected a real number, got complex128"),
    ({"xd": np.array(0.5 + 0j)}, r"^xd: expected a real number, got ndarray"),
    ({"xd": 10**400}, r"^xd: expected a real number, got int"),
]


@pytest.mark.parametrize(("kw", "match"), TYPE_ERRORS)
def test_type_errors(running: Any, kw: dict[str, Any], match: str) -> None:
    before = snapshot(running)
    with pytest.raises(TypeError, match=match):
        running.step(*_args(**kw))
    assert snapshot(running) == before


# --- barrier violations and overflow -----------------------------------------------------


def test_first_call_violation_leaves_the_controller_uninitialised() -> None:
    c = fxtc.Controller.from_config(example_a())
    before = snapshot(c)
    with pytest.raises(BarrierViolation) as e:
        c.step([0.7, 0.0], 0.0, 0.5, 0.0, 1e-3)
    err = e.value
    assert (err.stage, err.z, err.kb) == (1, 0.7, 0.6)
    assert err.index == err.stage  # the alias
    assert isinstance(err, ArithmeticError) and isinstance(err, FxtcError)
    assert str(err).startswith("barrier violated at stage 1: ")
    assert not c.initialized
    assert snapshot(c) == before
    # A good first call afterwards is exactly a first call.
    fresh = fxtc.Controller.from_config(example_a())
    assert c.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3) == fresh.step([0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)


def test_violation_at_the_second_step(running: Any) -> None:
    s2 = running.filter_state[0]
    before = snapshot(running)
    with pytest.raises(BarrierViolation) as e:
        running.step([0.1, s2 + 1.0], 0.05, 0.5, 0.0, 1e-3)
    assert (e.value.index, e.value.z, e.value.kb) == (2, (s2 + 1.0) - s2, 1.0)
    assert snapshot(running) == before


@pytest.mark.parametrize("x1", [0.6, -0.6, 0.65, 1e300, -1e300])
def test_violation_boundary_is_exact(x1: float) -> None:
    c = fxtc.Controller.from_config(example_a())
    with pytest.raises(BarrierViolation) as e:
        c.step([x1, 0.0], 0.0, 0.0, 0.0, 1e-3)
    assert e.value.z == x1 and e.value.kb == 0.6


@pytest.mark.parametrize("scale", [1 - 1e-12, 1 - 1e-15, 1 - 2**-52])
def test_just_inside_the_barrier_is_finite_or_an_error(scale: float) -> None:
    c = fxtc.Controller.from_config(example_a())
    before = snapshot(c)
    try:
        u = c.step([0.6 * scale, 0.0], 0.0, 0.0, 0.0, 1e-3)
    except FxtcError:
        assert snapshot(c) == before
    else:
        assert math.isfinite(u)
        assert np.isfinite(c.get_state()).all()


def test_numerical_error_on_overflow() -> None:
    cfg = example_a()
    cfg["c2"] = [1e308, 1e308]
    c = fxtc.Controller.from_config(cfg)
    before = snapshot(c)
    with pytest.raises(NumericalError, match=r"varrho_1 is not finite") as e:
        c.step([0.599, 0.0], 0.0, 0.0, 0.0, 1e-3)
    assert isinstance(e.value, ArithmeticError) and isinstance(e.value, FxtcError)
    assert snapshot(c) == before


def test_errors_never_change_a_running_controller() -> None:
    # Interleave every kind of failing call with good steps: the trajectory is the clean one.
    inputs = vector_inputs("example_a_paper")[:60]
    clean = fxtc.Controller.from_config(example_a())
    expected = [clean.step(*a) for a in inputs]
    c = fxtc.Controller.from_config(example_a())
    bad_calls: list[tuple[Any, ...]] = [
        ([NAN, 0.0], 0.0, 0.0, 0.0, 1e-3),
        ([5.0, 0.0], 0.0, 0.0, 0.0, 1e-3),
        ([0.0, 0.0], 0.0, 0.0, 0.0, -1.0),
        ([0.0, 0.0, 0.0], 0.0, 0.0, 0.0, 1e-3),
        ("xx", 0.0, 0.0, 0.0, 1e-3),
    ]
    got = []
    for k, args in enumerate(inputs):
        with pytest.raises((FxtcError, TypeError)):
            c.step(*bad_calls[k % len(bad_calls)])
        got.append(c.step(*args))
    assert got == expected


def test_generated_high_order_violation_names_the_step() -> None:
    cfg = generated_config(6)
    c = fxtc.Controller.from_config(cfg)
    x = [0.0] * 6
    x[4] = 1e6
    with pytest.raises(BarrierViolation) as e:
        c.step(x, 0.0, 0.0, 0.0, 1e-3)
    assert e.value.index == 5 and e.value.kb == cfg["kb"][4]
