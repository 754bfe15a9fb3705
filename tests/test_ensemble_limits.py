"""simulate_many's resources, bounded before anything is allocated or run (issue 23, point 5).

The memory estimate is compared with the peak resident set size of a fresh interpreter
(``VmHWM``, reset after a warm-up call; printed with ``-s``); the default limit honours a
cgroup's ``memory.max``; bad limits, threads and strides are a ConfigError naming the field;
a broadcast ``x0`` of 10**9 rows is refused before it is copied.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fxtc import _memory, plants, presets, simulation
from fxtc.ensemble import simulate_many
from fxtc.errors import ConfigError
from fxtc.simulation import Sine

INNER = plants.ExampleA()
REF = Sine(0.5, 1.0)
X0 = np.array([[0.2, -0.3], [0.1, -0.2], [0.15, 0.0], [0.0, 0.0]])

_PEAK = textwrap.dedent(
    """
    import gc, json, os, sys
    import numpy as np
    from fxtc import ensemble, ensemble_inputs, plants, presets
    from fxtc.simulation import Sine, sample_count

    m, t_end, every, engine, threads = json.loads(sys.argv[1])
    if engine == "numpy":
        ensemble._compiled_spec = lambda plant, reference: None
    cfg = presets.example_a_config()
    x0 = np.tile([0.2, -0.3], (m, 1)) + np.linspace(0.0, 0.05, m)[:, None]
    args = (plants.ExampleA(), cfg)
    ensemble.simulate_many(*args, x0[:4], 0.01, 1e-3, Sine(0.5, 1.0), record_every=every,
                           threads=threads)  # warm-up: imports, caches
    def status(key):
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) * 1024
    gc.collect()
    try:  # reset the peak (VmHWM) to the current size, so that the import's peak is gone
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
    except OSError:
        pass
    base = status("VmRSS")
    res = ensemble.simulate_many(*args, x0, t_end, 1e-3, Sine(0.5, 1.0), record_every=every,
                                 threads=threads)
    peak = status("VmHWM") - base
    steps = sample_count(t_end, 1e-3, 1)[0]
    est = ensemble_inputs.memory_estimate(m, 2, 2, steps, every, engine == "compiled", 0,
                                          threads)
    print(json.dumps({"estimate": est, "peak": peak, "ok": bool(res.ok.all())}))
    """
)


@pytest.mark.skipif(not Path("/proc/self/statm").exists(), reason="needs /proc (Linux)")
@pytest.mark.parametrize(
    ("m", "t_end", "every", "engine", "threads"),
    [
        (1000, 4.0, 1, "compiled", 1),  # trajectories
        (1000, 4.0, 1, "numpy", 2),
        (600, 10.0, 3, "compiled", 1),
        (120_000, 0.05, 0, "compiled", 1),  # metrics only: the per-run part
        (120_000, 0.05, 0, "numpy", 1),
    ],
)
def test_memory_estimate_is_within_20_percent_of_the_peak(
    m: int, t_end: float, every: int, engine: str, threads: int
) -> None:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    out = subprocess.run(
        [sys.executable, "-c", _PEAK, json.dumps([m, t_end, every, engine, threads])],
        check=True,
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    got = json.loads(out.stdout)
    ratio = got["peak"] / got["estimate"]
    print(f"M = {m}, t_end = {t_end}, record_every = {every}, {engine}, threads = {threads}: "
          f"estimate {got['estimate'] / 2**20:.1f} MiB, peak {got['peak'] / 2**20:.1f} MiB, "
          f"peak / estimate = {ratio:.3f}")  # fmt: skip
    assert got["ok"]
    assert 0.8 <= ratio <= 1.2


# ---------------------------------------------------------------------------- the limit
def _cgroup(tmp_path: Path, files: dict[str, dict[str, str]]) -> Path:
    root = tmp_path / "cgroup"
    for rel, content in files.items():
        here = root / rel
        here.mkdir(parents=True, exist_ok=True)
        for name, text in content.items():
            (here / name).write_text(text, encoding="ascii")
    return root


def test_the_default_limit_honours_the_cgroup_memory_max(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    host = _memory.available_memory(str(tmp_path / "none"))  # no cgroup: MemAvailable
    assert host > 0
    monkeypatch.setattr(_memory, "_groups", lambda: (["box", "job"], []))
    root = _cgroup(
        tmp_path,
        {
            ".": {"memory.max": "max\n"},
            "box": {"memory.max": str(2**31) + "\n", "memory.current": str(2**29) + "\n"},
            "box/job": {"memory.max": "max\n", "memory.current": str(2**20) + "\n"},
        },
    )
    assert _memory.available_memory(str(root)) == min(host, 2**31 - 2**29)
    monkeypatch.setattr(_memory, "CGROUP_ROOT", str(root))
    assert simulation.memory_limit() == 0.5 * min(host, 2**31 - 2**29)
    # 1200 runs of 20 s recorded every sample need about 0.9 GiB: above half of 1.5 GiB.
    x0 = np.tile([0.2, -0.3], (1200, 1))
    with pytest.raises(ConfigError, match=r"^simulate_many: M = 1200 runs, record_every = 1: "):
        simulate_many(INNER, presets.example_a_config(), x0, 20.0, 1e-3, REF, record_every=1)
    # "max" everywhere: no cgroup limit, the host's memory.
    (root / "box" / "memory.max").write_text("max\n", encoding="ascii")
    assert _memory.available_memory(str(root)) == pytest.approx(host, rel=0.2)


def test_a_cgroup_v1_limit_is_read_too(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(_memory, "_groups", lambda: ([], ["docker", "abc"]))
    root = _cgroup(
        tmp_path,
        {
            "memory/docker/abc": {
                "memory.limit_in_bytes": str(2**30),
                "memory.usage_in_bytes": str(2**28),
            },
            "memory": {"memory.limit_in_bytes": str(2**63 - 4096)},  # v1's "no limit"
        },
    )
    host = _memory.available_memory(str(tmp_path / "none"))
    assert _memory.available_memory(str(root)) == min(host, 2**30 - 2**28)


@pytest.mark.parametrize(
    ("limit", "match"),
    [
        (float("nan"), r"^memory_limit = nan: must be a number of bytes > 0"),
        (0, r"^memory_limit = 0: must be a number of bytes > 0"),
        (-1.0, r"^memory_limit = -1.0: must be a number of bytes > 0"),
        ("lots", r"^memory_limit = 'lots': must be a number of bytes > 0"),
        ([1e9], r"^memory_limit = .*must be a number of bytes > 0"),
    ],
)
def test_a_limit_that_is_not_a_positive_number_is_refused(limit: Any, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        simulate_many(INNER, presets.example_a_config(), X0, 0.1, 1e-3, REF, memory_limit=limit)


def test_an_infinite_limit_disables_the_check() -> None:
    res = simulate_many(INNER, presets.example_a_config(), X0, 0.1, 1e-3, REF, memory_limit=np.inf)
    assert res.ok.all()


def test_a_broadcast_x0_of_a_billion_rows_is_refused_before_it_is_copied() -> None:
    x0 = np.broadcast_to(np.array([0.2, -0.3]), (10**9, 2))
    calls: list[float] = []

    def ref(t: float) -> Any:
        calls.append(t)
        return REF(t)

    start = time.perf_counter()
    with pytest.raises(ConfigError, match=r"^simulate_many: M = 1000000000 runs, record_every = 0"):
        simulate_many(INNER, presets.example_a_config(), x0, 0.1, 1e-3, ref)
    assert time.perf_counter() - start < 5.0
    assert calls == []


# -------------------------------------------------------------------- threads, integers
@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"threads": 2**64}, r"^threads = 18446744073709551616: must be <= 2147483647"),
        ({"threads": 0}, r"^threads = 0: must be >= 1"),
        ({"record_every": 10**30}, r"^record_every = 10+: must be <= 9223372036854775807"),
        ({"record_every": -1}, r"^record_every = -1: must be >= 0"),
    ],
)
def test_overflowing_or_out_of_range_integers_name_the_field(
    options: dict[str, Any], match: str
) -> None:
    with pytest.raises(ConfigError, match=match):
        simulate_many(INNER, presets.example_a_config(), X0, 0.1, 1e-3, REF, **options)


def test_threads_are_capped_at_the_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    from fxtc import ensemble

    seen: list[int] = []
    real = ensemble._run_here

    def spy(spec: Any, columns: Any, meta: dict[str, Any], *args: Any) -> Any:
        seen.append(int(meta["threads"]))
        return real(spec, columns, meta, *args)

    cfg = presets.example_a_config()
    simulate_many(INNER, cfg, X0, 0.01, 1e-3, REF)  # warm-up: the first call imports pandas
    monkeypatch.setattr(ensemble, "_run_here", spy)
    start = time.perf_counter()
    capped = simulate_many(INNER, cfg, X0, 0.1, 1e-3, REF, threads=5000)
    elapsed = time.perf_counter() - start
    most = 4 * (os.cpu_count() or 1)
    res = simulate_many(INNER, cfg, X0, 0.1, 1e-3, REF, threads=10**6)
    print(f"threads = 5000 on 4 runs of 0.1 s: {elapsed:.4f} s on {seen[0]} threads")
    assert capped.ok.all() and res.ok.all() and seen == [min(most, 4)] * 2
    assert capped.metrics.equals(res.metrics)
    assert elapsed < 10.0
