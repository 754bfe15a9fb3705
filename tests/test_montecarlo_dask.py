"""Sweeps on a dask.distributed cluster: identity with local runs, a lost worker, no hang."""

from __future__ import annotations

import json
import os
import signal
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
from conftest import sweep_doc
from fxtc import montecarlo as mc
from fxtc.montecarlo.cli import main
from fxtc.montecarlo.distributed import SchedulerUnreachable, block_key, connect
from fxtc.montecarlo.runner import run_sweep
from fxtc.montecarlo.store import read_table

distributed = pytest.importorskip("distributed")

pytestmark = pytest.mark.timeout(180)


def doc(**sweep: Any) -> dict[str, Any]:
    variables = {"c1_1": {"min": 1.5, "max": 2.5}, "fault.T0": {"min": 0.1, "max": 0.25}}
    defaults = {"method": "lhs", "n": 24, "seed": 5, "block_size": 4, "variables": variables}
    return sweep_doc("mc_dask", **{**defaults, **sweep})


def cluster(**kw: Any) -> Any:
    return distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",
        silence_logs=50,
        **kw,
    )


@pytest.fixture(scope="module")
def client() -> Iterator[Any]:
    with cluster() as c, distributed.Client(c) as cl:
        yield cl


def test_cluster_table_identical_to_local(client: Any) -> None:
    spec = mc.spec_from_dict(doc())
    local = mc.run(spec, threads=1, progress=False).table
    remote = mc.run(spec, client=client, progress=False)
    assert remote.complete
    pd.testing.assert_frame_equal(local, remote.table, check_exact=True)
    assert list(remote.table["run"]) == list(range(24))
    # Two threads per task, other block size: still the same bits.
    other = mc.run(mc.spec_from_dict(doc(block_size=7)), client=client, threads=2)
    pd.testing.assert_frame_equal(local, other.table, check_exact=True)


def test_keys_are_deterministic() -> None:
    a = mc.spec_from_dict(doc())
    b = mc.spec_from_dict(doc())
    assert block_key(a, 3) == block_key(b, 3) == f"fxtc-montecarlo-{a.hash}-000003"
    assert block_key(a, 3) != block_key(mc.spec_from_dict(doc(seed=6)), 3)


def test_stop_when_on_a_cluster_keeps_a_prefix(client: Any) -> None:
    spec = mc.spec_from_dict(doc())
    res = mc.run(spec, client=client, stop_when=lambda t: len(t) >= 8)
    assert res.stopped
    assert list(res.table["run"]) == list(range(8))
    pd.testing.assert_frame_equal(res.table, mc.run(spec).table.iloc[:8], check_exact=True)


def test_cli_with_scheduler(client: Any, tmp_path: Path) -> None:
    spec = tmp_path / "s.json"
    spec.write_text(json.dumps(doc()), encoding="utf-8")
    address = client.scheduler.address
    assert main([str(spec), "--out", str(tmp_path / "a"), "--no-figures"]) == 0
    rc = main([str(spec), "--out", str(tmp_path / "b"), "--scheduler", address, "--no-figures"])
    assert rc == 0
    a, _ = read_table(tmp_path / "a" / "runs.parquet")
    b, meta = read_table(tmp_path / "b" / "runs.parquet")
    assert meta["status"] == "complete"
    pd.testing.assert_frame_equal(a, b, check_exact=True)


@pytest.mark.timeout(60)
def test_unreachable_scheduler_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SchedulerUnreachable, match="cannot reach the dask scheduler"):
        connect("tcp://127.0.0.1:9", timeout=2.0)
    spec = tmp_path / "s.json"
    spec.write_text(json.dumps(doc()), encoding="utf-8")
    rc = main(
        [
            str(spec),
            "--scheduler",
            "tcp://127.0.0.1:9",
            "--connect-timeout",
            "2",
            "--out",
            str(tmp_path / "o"),
        ]
    )
    assert rc == 2
    err = capsys.readouterr().err
    assert "cannot reach the dask scheduler at 'tcp://127.0.0.1:9' within 2 s" in err
    assert not (tmp_path / "o").exists()


def test_lost_worker_blocks_run_again_elsewhere() -> None:
    # Blocks long enough (a few tenths of a second) that a worker dies while busy.
    spec = mc.spec_from_dict(doc(n=16, block_size=2, method="random"))
    spec = mc.spec_from_dict({**spec.doc, "simulation": {"t_end": 3.0}})
    local = mc.run(spec, progress=False).table
    killed: list[int] = []
    with cluster() as c, distributed.Client(c) as cl:
        pids = cl.run(os.getpid)
        victim = sorted(pids.values())[0]

        def on_block(block: int, table: pd.DataFrame) -> None:
            if not killed:
                os.kill(victim, signal.SIGKILL)
                killed.append(block)

        res = run_sweep(spec, client=cl, on_block=on_block)
    assert killed
    assert res.complete and not res.failed
    pd.testing.assert_frame_equal(local, res.table, check_exact=True)


class _Future:
    """A future as `as_completed` may yield it: its status read later can say "lost"."""

    def __init__(self, key: str, status: str, value: Any = None, error: Exception | None = None):
        self.key, self.status, self._value, self._error = key, status, value, error

    def result(self) -> Any:
        if self._error is not None:
            raise self._error
        return self._value

    def exception(self) -> Exception | None:
        return self._error

    def release(self) -> None:
        pass


def test_a_result_lost_with_its_worker_is_awaited_not_a_failure(monkeypatch: Any) -> None:
    # The race of a worker dying after its block finished, before the client fetched the
    # result: the scheduler computes it again, and the future's status says "lost" meanwhile.
    from fxtc.montecarlo import distributed as mcd
    from fxtc.montecarlo.blocks import BlockFailure

    spec = mc.spec_from_dict(doc(n=4, block_size=1))
    design = mc.sample_design(spec)
    table = pd.DataFrame({"run": [0]})
    cancelled = distributed.client.FutureCancelledError("k3", reason="scheduler-cancel")

    class Client:
        def map(self, fn: Any, *args: Any, key: list[str], **kw: Any) -> list[_Future]:
            return [
                _Future(key[0], "lost", value=table),
                _Future(key[1], "finished", value=table),
                _Future(key[2], "error", error=RuntimeError("boom")),
                _Future(key[3], "cancelled", error=cancelled),
            ]

        def cancel(self, futures: Any) -> None:
            pass

    monkeypatch.setattr(distributed, "as_completed", lambda futures: iter(futures))
    out = dict(mcd.iter_blocks(Client(), spec, design, [0, 1, 2, 3]))
    assert out[0] is table and out[1] is table
    assert isinstance(out[2], BlockFailure) and isinstance(out[3], BlockFailure)
    assert "block 2 failed: RuntimeError: boom" in str(out[2])
    assert "block 3 failed: FutureCancelledError" in str(out[3])


def test_simulate_many_in_blocks_on_a_cluster_equals_local(client: Any) -> None:
    import numpy as np
    from fxtc import faults, plants, presets
    from fxtc.ensemble import simulate_many
    from fxtc.simulation import Sine

    m = 10
    rng = np.random.default_rng(0)
    x0 = np.array([0.2, -0.3]) + rng.uniform(-0.05, 0.05, (m, 2))
    t0 = np.linspace(0.1, 0.25, m)
    plant = plants.ExampleA(faults.AdditiveFault(faults.Abrupt(t0)))
    cfg = presets.example_a_config()
    c1 = np.tile(cfg["c1"], (m, 1))
    c1[:, 0] = np.linspace(1.5, 2.5, m)
    kw: dict[str, Any] = {"T0": t0, "overrides": {"c1": c1}}
    local = simulate_many(plant, cfg, x0, 0.3, 1e-3, Sine(0.5, 1.0), progress=False, **kw)
    remote = simulate_many(
        plant, cfg, x0, 0.3, 1e-3, Sine(0.5, 1.0), client=client, block_size=3, **kw
    )
    pd.testing.assert_frame_equal(local.metrics, remote.metrics, check_exact=True)


def test_simulate_many_with_a_client_equals_local(client: Any) -> None:
    import fxtc
    import numpy as np
    from fxtc import faults, plants, presets

    m = 7
    x0 = np.array([0.2, -0.3]) + np.linspace(-0.04, 0.04, m)[:, None]
    t0 = np.linspace(0.1, 0.25, m)
    plant = plants.ExampleA(faults.CompositeFault(faults.Bias(faults.Abrupt(t0), 0.5)))
    cfg = presets.example_a_config()
    kw: dict[str, Any] = {"T0": t0, "overrides": {"alpha": np.linspace(0.6, 0.8, m)}}
    local = fxtc.simulate_many(plant, cfg, x0, 0.3, 1e-3, fxtc.Sine(0.5, 1.0), **kw)
    remote = fxtc.simulate_many(
        plant, cfg, x0, 0.3, 1e-3, fxtc.Sine(0.5, 1.0), client=client, progress=False, **kw
    )
    pd.testing.assert_frame_equal(local.metrics, remote.metrics, check_exact=True)
    assert (remote.ok == local.ok).all() and remote.complete and remote.info["client"]
    assert remote.x is None
