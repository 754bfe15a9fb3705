"""Sweep files and the CLI (issue 23, items 3, 5 and 7): no silent wrong result, bounded up front.

Reproducers: ``c1_01``, ``x0_01`` and a non-ASCII digit were sampled and never applied;
``--resume`` took a block with the right hash but missing columns; ``t_end = 1e15`` or an
overflowing ``--threads`` failed every block (exit 1); ``stop_when.metric = "nope"`` never
stopped; a UTF-8 BOM was a parse error; ``--mc-samples 100000000000`` was not refused; a
scheduler address of another protocol printed a ``Client.__del__`` traceback; the design of
``n = 10**7`` runs took minutes before the first block.
"""

from __future__ import annotations

import json
import os
import socket
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from conftest import sweep_doc
from fxtc import cli
from fxtc import montecarlo as mc
from fxtc.errors import ConfigError
from fxtc.montecarlo import design as D
from fxtc.montecarlo.spec import MAX_RUNS, _apply
from fxtc.montecarlo.variables import parse_name
from fxtc.scenario import scenario_from_dict


def doc(**sweep: Any) -> dict[str, Any]:
    return sweep_doc("files", **{"method": "random", "n": 6, "seed": 2, "block_size": 3, **sweep})


def write(tmp_path: Path, d: dict[str, Any], name: str = "sweep.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(d), encoding="utf-8")
    return path


def one_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    return err[0]


# ------------------------------------------------------------------ variable names
@pytest.mark.parametrize(
    ("name", "drop_x0"),
    [("c1_01", False), ("c2_02", False), ("x0_01", True), ("c1_\u0661", False)],
)
def test_non_canonical_variable_names_are_refused(name: str, drop_x0: bool) -> None:
    d = doc(variables={name: {"min": 1.0, "max": 2.0}})
    if drop_x0:
        del d["sweep"]["x0"]
    with pytest.raises(ConfigError, match="is not canonical") as info:
        mc.spec_from_dict(d, source="s.toml")
    assert info.value.field == f"sweep.variables.{name}" and len(str(info.value)) < 200
    assert parse_name(name)[0] == "unknown"


def test_both_spellings_of_one_gain_cannot_hide_each_other() -> None:
    d = doc(variables={"c1_1": {"min": 1.0, "max": 2.0}, "c1_01": {"min": 3.0, "max": 4.0}})
    with pytest.raises(ConfigError, match=r"sweep\.variables\.c1_01"):
        mc.spec_from_dict(d)


def test_one_parser_of_names_and_every_swept_value_is_applied() -> None:
    assert parse_name("c1_2") == ("controller", "c1", 1)
    assert parse_name("x0_1") == ("x0", "x0", 0)
    assert parse_name("alpha") == ("controller", "alpha", None)
    assert parse_name("fault.T0") == ("fault", "T0", None)
    assert parse_name("c1_0") == ("unknown", "c1_0", None)
    assert parse_name("c1_01") == ("unknown", "c1_01", None)
    with pytest.raises(ConfigError, match="unknown field"):
        _apply({"name": "x"}, {"c1_01": 2.0})
    spec = mc.spec_from_dict(doc(variables={"c1_2": {"min": 1.0, "max": 2.0}}))
    table = mc.run(spec, progress=False).table
    for i in (0, 5):
        cfg = spec.scenario_for({"c1_2": float(table["c1_2"][i])}).controller_config()
        assert cfg["c1"][1] == table["c1_2"][i] != spec.scenario().controller_config()["c1"][1]


def test_a_zero_index_is_an_unknown_field() -> None:
    with pytest.raises(ConfigError, match="unknown field to sweep"):
        mc.spec_from_dict(doc(variables={"c1_0": {"min": 1.0, "max": 2.0}}))


# ------------------------------------------------------------------ complex values
@pytest.mark.parametrize(
    ("where", "pattern"),
    [
        ({"plant": {"x0": [0.1 + 1j, 0.0]}}, r"plant\.x0\[0\]: expected a real number"),
        ({"controller": {"alpha": 0.5 + 0j}}, "alpha"),
        ({"simulation": {"t_end": 0.3 + 0j}}, r"simulation\.t_end"),
    ],
)
def test_complex_values_in_a_document_are_refused(where: dict[str, Any], pattern: str) -> None:
    d = doc()
    for key, table in where.items():
        d.setdefault(key, {}).update(table)
    with pytest.raises((TypeError, ConfigError), match=pattern):
        mc.spec_from_dict(d)
    with pytest.raises((TypeError, ConfigError), match=pattern):
        scenario_from_dict({k: v for k, v in d.items() if k != "sweep"})


def test_a_complex_bound_of_a_variable_is_refused() -> None:
    d = doc(variables={"c1_1": {"min": 1.0 + 1j, "max": 2.0}})
    with pytest.raises(ConfigError, match=r"sweep\.variables\.c1_1\.min = \(1\+1j\): must be"):
        mc.spec_from_dict(d)


# ------------------------------------------------------------------ --resume
def _forge(path: Path, change: Any) -> None:
    """Rewrite a block file with ``change`` applied to its table, metadata kept."""
    arrow = pq.read_table(path)
    meta = arrow.schema.metadata
    table = pa.Table.from_pandas(change(arrow.to_pandas()), preserve_index=False)
    pq.write_table(table.replace_schema_metadata({**(table.schema.metadata or {}), **meta}), path)


@pytest.mark.parametrize(
    ("change", "pattern"),
    [
        (lambda t: t.drop(columns=["t_c_0.05"]), "missing column 't_c_0.05'"),
        (lambda t: t.assign(extra=1.0), "unexpected column 'extra'"),
        (
            lambda t: t.assign(x0_1=t["x0_1"].astype(str)),
            "column 'x0_1' holds text, expected float",
        ),
        (
            lambda t: t.assign(run=t["run"].astype(float)),
            "column 'run' holds float, expected integer",
        ),
    ],
)
def test_resume_checks_every_column_and_kind_of_a_block(
    change: Any, pattern: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec_path = write(tmp_path, doc())
    out = tmp_path / "out"
    res = mc.run(mc.load_spec(spec_path), out=out, stop_when=lambda t: len(t) >= 3, figures=False)
    assert res.status == "stopped"
    block = out / "blocks" / "block_000000.parquet"
    argv = ["montecarlo", str(spec_path), "--out", str(out), "--resume", "--no-progress"]
    _forge(block, lambda t: t)  # rewritten as it was: accepted
    assert cli.main([*argv, "--no-figures"]) == 0
    capsys.readouterr()
    _forge(block, change)
    assert cli.main([*argv, "--no-figures"]) == 2
    line = one_line(capsys)
    assert pattern in line and "block_000000.parquet" in line and len(line) < 300


def test_resume_refuses_an_unreadable_block(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec_path = write(tmp_path, doc())
    out = tmp_path / "out"
    mc.run(mc.load_spec(spec_path), out=out, stop_when=lambda t: len(t) >= 3, figures=False)
    (out / "blocks" / "block_000000.parquet").write_bytes(b"PAR1 not a parquet file")
    argv = ["montecarlo", str(spec_path), "--out", str(out), "--resume", "--no-progress"]
    assert cli.main(argv) == 2
    assert "is not a readable block" in one_line(capsys)


# ------------------------------------------------------------------ checked up front
def test_a_horizon_beyond_the_sample_limit_is_a_file_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = doc()
    d["simulation"]["t_end"] = 1e15
    argv = ["montecarlo", str(write(tmp_path, d)), "--out", str(tmp_path / "o"), "--no-progress"]
    assert cli.main(argv) == 2
    line = one_line(capsys)
    assert "simulation.t_end" in line and "at most 1e+12" in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("threads", "pattern"),
    [
        (str(2**64), "must be <= "),
        (str(2**40), "must be <= 2147483647"),
        ("0", "must be >= 1"),
    ],
)
def test_montecarlo_threads_are_bounded_before_anything_runs(
    threads: str, pattern: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "o"
    argv = ["montecarlo", str(write(tmp_path, doc())), "--out", str(out), "--no-progress"]
    assert cli.main([*argv, "--threads", threads]) == 2
    line = one_line(capsys)
    assert line.startswith("fxtc montecarlo: error: --threads = ") and pattern in line
    assert not out.exists()
    most = 4 * (os.cpu_count() or 1)
    assert cli.main([*argv, "--threads", str(most), "--no-figures"]) == 0  # capped at the blocks


@pytest.mark.parametrize(
    ("option", "pattern"),
    [
        (["--mc-samples", "100000000000"], "mc_samples = 100000000000: must be <= 1000000"),
        (["--jobs", str(2**64)], "jobs = 18446744073709551616: must be <= "),
    ],
)
def test_reproduce_size_options_are_refused_before_allocating(
    option: list[str], pattern: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "r"
    assert cli.main(["reproduce", "--out", str(out), *option]) == 2
    assert pattern in one_line(capsys) and not out.exists()


def test_stop_when_names_a_column_of_the_table() -> None:
    with pytest.raises(ConfigError, match=r"stop_when\.metric = 'nope': not a numeric column") as i:
        mc.spec_from_dict(doc(stop_when={"metric": "nope", "stderr": 0.1}))
    assert i.value.field == "sweep.stop_when.metric"
    with pytest.raises(ConfigError, match="not a numeric column"):
        mc.spec_from_dict(doc(stop_when={"metric": "violation", "stderr": 0.1}))
    spec = mc.spec_from_dict(doc(stop_when={"metric": "max_abs_z1", "stderr": 1e9}))
    assert spec.stop_when is not None and spec.stop_when.metric == "max_abs_z1"


def test_retries_are_bounded() -> None:
    with pytest.raises(ConfigError, match=r"sweep\.retries"):
        mc.spec_from_dict(doc(retries=10**30))


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_a_utf8_byte_order_mark_is_accepted(suffix: str, tmp_path: Path) -> None:
    path = tmp_path / f"s{suffix}"
    text = 'name = "bom"\n' if suffix == ".toml" else '{"name": "bom"}'
    path.write_bytes(b"\xef\xbb\xbf" + text.encode("utf-8"))
    from fxtc.scenario import load_scenario

    assert load_scenario(path).name == "bom"


# ------------------------------------------------------------------ scheduler addresses
@pytest.mark.parametrize(
    ("address", "pattern"),
    [
        ("garbage://x", "protocol 'garbage' is not supported"),
        ("inproc://", "protocol 'inproc' is not supported"),
        ("ucx://127.0.0.1:8786", "protocol 'ucx' is not supported"),
        ("", "expected tcp://HOST:PORT"),
        ("tcp://127.0.0.1", "expected tcp://HOST:PORT"),
        ("tcp://127.0.0.1:99999", "expected tcp://HOST:PORT"),
    ],
)
def test_a_bad_scheduler_address_is_one_line_before_any_connection(
    address: str, pattern: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "o"
    argv = ["montecarlo", str(write(tmp_path, doc())), "--out", str(out), "--no-progress"]
    assert cli.main([*argv, "--scheduler", address]) == 2
    line = one_line(capsys)
    assert line.startswith("fxtc montecarlo: error: --scheduler = ") and pattern in line
    assert not out.exists()


@pytest.mark.parametrize(
    ("timeout", "pattern"),
    [("inf", "must be finite"), ("nan", "must be finite"), ("1e300", "must be <= 3600 s")],
)
def test_connect_timeout_is_finite_and_bounded(
    timeout: str, pattern: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["montecarlo", str(write(tmp_path, doc())), "--out", str(tmp_path / "o")]
    rc = cli.main([*argv, "--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", timeout])
    assert rc == 2
    line = one_line(capsys)
    assert "--connect-timeout = " in line and pattern in line


@pytest.fixture(params=["garbage", "silent"])
def not_a_scheduler(request: pytest.FixtureRequest) -> Iterator[str]:
    """A loopback listener that is not a dask scheduler: it sends garbage, or nothing."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(4)
    server.settimeout(0.2)
    stop = threading.Event()
    held: list[socket.socket] = []

    def serve() -> None:
        while not stop.is_set():
            try:
                conn, _ = server.accept()
            except OSError:
                continue
            held.append(conn)
            if request.param == "garbage":
                conn.sendall(b"\xff" * 64)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        stop.set()
        thread.join()
        for conn in held:
            conn.close()
        server.close()


@pytest.mark.timeout(60)
def test_a_listener_that_is_not_a_scheduler_is_one_line(
    not_a_scheduler: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("distributed")
    out = tmp_path / "o"
    argv = ["montecarlo", str(write(tmp_path, doc())), "--out", str(out), "--no-progress"]
    rc = cli.main([*argv, "--scheduler", not_a_scheduler, "--connect-timeout", "2"])
    assert rc == 2
    line = one_line(capsys)
    assert f"cannot reach the dask scheduler at '{not_a_scheduler}' within 2 s" in line
    assert "__del__" not in line and not out.exists()


# ------------------------------------------------------------------ the design in blocks
@pytest.mark.parametrize("method", ["random", "sobol", "lhs", "grid"])
def test_the_design_built_block_by_block_equals_the_whole_design(method: str) -> None:
    sweep: dict[str, Any] = {"method": method, "n": 16 if method != "grid" else 2, "seed": 4}
    sweep["variables"] = {"c1_1": {"min": 1.0, "max": 2.0}, "fault.T0": {"min": 0.1, "max": 0.2}}
    sweep["block_size"] = 5
    if method == "grid":
        sweep["x0"] = {"half_width": [0.3, 0.6], "points": 3}
    spec = mc.spec_from_dict(sweep_doc("design", **sweep))
    whole = D.sample_design(spec)
    lazy = D.Design(spec, warn=False)
    parts = [lazy.rows(b) for b in range(spec.n_blocks)]
    pd.testing.assert_frame_equal(
        pd.concat(parts, ignore_index=True), whole, check_exact=True, check_dtype=True
    )
    assert lazy.joint == (method == "lhs")


def test_the_largest_sweep_builds_only_the_block_it_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    def whole(spec: Any) -> Any:
        raise AssertionError("the whole design was built")

    monkeypatch.setattr(D, "unit_design", whole)
    monkeypatch.setattr(D, "_grid", whole)
    for method, n in (("random", MAX_RUNS), ("sobol", 1 << 23)):
        spec = mc.spec_from_dict(doc(method=method, n=n))
        last = D.Design(spec).rows(spec.n_blocks - 1)
        start, stop = spec.block_range(spec.n_blocks - 1)
        assert list(last["run"]) == list(range(start, stop)) and stop == n
        assert np.isfinite(last["x0_1"].to_numpy()).all()
