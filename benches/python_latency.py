"""Latency of ``fxtc.Controller.step`` called from Python, against its floor and NumPy.

Measures, in one run:

* the floor: ``fxtc._fxtc._noop``, an empty compiled function with the five arguments of
  ``step`` that returns a new float;
* ``Controller.step`` with ``x`` as a float64 array, a list and a tuple, for Example A
  (n = 2, 11 nodes per network) in both modes and the electromechanical example (n = 3);
* ``Controller.step(..., out=record)``, which also fills a :class:`fxtc._fxtc.StepRecord`
  with every term of the step (ndarray ``x``), against the plain ``step`` of the same case;
* the pure-NumPy implementation of the same law (``fxtc.reference.ReferenceController``).

Inputs are the recorded closed-loop trajectories of the conformance vectors, replayed in
a loop (the controller is reset, untimed, at the start of every pass), so every call does the
work of a real sample.

Two timings per case:

* **per call**: ``time.perf_counter_ns()`` around every single call, over ``--calls`` calls
  after ``--warmup`` untimed ones. This gives the tail (p99, p99.9) but each sample also
  contains the cost of one timer call, reported on the "timer" row (subtract it to compare
  with the batch figure).
* **batch of 100**: 100 consecutive calls timed together, divided by 100. The timer cost is
  amortised; what remains is the call plus the Python ``for`` loop that a control loop pays
  anyway. Its median is the headline latency, and the ratios are computed from it.

The cases are measured in ``--rounds`` interleaved rounds (each gets ``calls / rounds``
calls per round), so that a transient disturbance of a shared machine spreads over all cases
instead of spoiling one; the statistics pool every round, and "best round" is the lowest
per-round batch median (the least disturbed). The garbage collector is disabled while
timing (the calls allocate nothing that survives).

Usage::

    python benches/python_latency.py [--calls N] [--rounds R] [--warmup N] [--json PATH]
"""

from __future__ import annotations

import argparse
import gc
import json
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import fxtc
import fxtc._fxtc as ext
import numpy as np
from _table import print_table

VECTORS = Path(__file__).resolve().parents[1] / "tests" / "data" / "vectors"
BATCH = 100


def load(name: str) -> tuple[dict[str, Any], list[tuple[Any, ...]]]:
    """Configuration and step inputs ``(x, xd, xd_dot, xd_ddot, dt)`` of a vector file."""
    vec = json.loads((VECTORS / f"{name}.json").read_text(encoding="utf-8"))
    rows = [
        (np.array(s["x"], dtype=np.float64), s["xd"], s["xd_dot"], s["xd_ddot"], s["dt"])
        for s in vec["steps"]
    ]
    return vec["config"], rows


def as_form(rows: list[tuple[Any, ...]], form: str) -> list[tuple[Any, ...]]:
    """The same rows with ``x`` as an ndarray, a list or a tuple."""
    conv: dict[str, Callable[[np.ndarray], Any]] = {
        "ndarray": lambda x: x,
        "list": lambda x: x.tolist(),
        "tuple": lambda x: tuple(x.tolist()),
    }
    return [(conv[form](x), *rest) for x, *rest in rows]


def percentile(sorted_values: list[float], q: float) -> float:
    """The ``q``-quantile (0..1) of sorted values, nearest rank."""
    if not sorted_values:
        return float("nan")
    k = min(len(sorted_values) - 1, max(0, round(q * (len(sorted_values) - 1))))
    return sorted_values[k]


def timer_overhead(calls: int) -> list[float]:
    """Back-to-back ``perf_counter_ns`` pairs [ns]: the cost included in each per-call sample."""
    pc = time.perf_counter_ns
    out = []
    for _ in range(calls):
        t0 = pc()
        out.append(pc() - t0)
    return out


def summary(values: list[float]) -> dict[str, float]:
    """Median, p99, p99.9 and count of a list of times."""
    s = sorted(values)
    return {
        "median": statistics.median(s),
        "p99": percentile(s, 0.99),
        "p999": percentile(s, 0.999),
        "n": len(s),
    }


class Case:
    """One timed case: a callable, its reset, its inputs, and the samples gathered so far."""

    def __init__(
        self,
        label: str,
        form: str,
        fn: Callable[..., Any],
        reset: Callable[[], None],
        rows: list[tuple[Any, ...]],
        config: str = "",
        record: Any = None,
    ) -> None:
        self.label, self.form, self.config = label, form, config
        self.fn, self.reset, self.rows, self.record = fn, reset, rows, record
        self.per_call: list[float] = []
        self.batches: list[float] = []
        self.round_medians: list[float] = []

    def per_call_times(self, calls: int) -> list[float]:
        """Per-call times [ns] of ``calls`` calls over the rows (reset untimed); with a
        ``record``, each call is ``fn(..., out=record)``."""
        fn, record, pc = self.fn, self.record, time.perf_counter_ns
        out: list[float] = []
        append = out.append
        while len(out) < calls:
            self.reset()
            if record is None:
                for x, xd, xd_dot, xd_ddot, dt in self.rows:
                    t0 = pc()
                    fn(x, xd, xd_dot, xd_ddot, dt)
                    append(pc() - t0)
            else:
                for x, xd, xd_dot, xd_ddot, dt in self.rows:
                    t0 = pc()
                    fn(x, xd, xd_dot, xd_ddot, dt, out=record)
                    append(pc() - t0)
        return out[:calls]

    def batch_times(self, calls: int) -> list[float]:
        """Mean time per call [ns] of consecutive batches of ``BATCH`` calls."""
        fn, record, pc = self.fn, self.record, time.perf_counter_ns
        rows = self.rows
        chunks = [rows[i : i + BATCH] for i in range(0, len(rows) - BATCH + 1, BATCH)]
        out: list[float] = []
        while len(out) * BATCH < calls:
            self.reset()
            for chunk in chunks:
                if record is None:
                    t0 = pc()
                    for x, xd, xd_dot, xd_ddot, dt in chunk:
                        fn(x, xd, xd_dot, xd_ddot, dt)
                else:
                    t0 = pc()
                    for x, xd, xd_dot, xd_ddot, dt in chunk:
                        fn(x, xd, xd_dot, xd_ddot, dt, out=record)
                out.append((pc() - t0) / BATCH)
        return out

    def warm_up(self, calls: int) -> None:
        """Untimed calls (caches, branch predictors, lazily imported classes)."""
        self.per_call_times(calls)

    def run_round(self, calls: int) -> None:
        """Gather ``calls`` per-call samples and ``calls`` calls in batches."""
        gc.disable()
        try:
            self.per_call += self.per_call_times(calls)
            batches = self.batch_times(calls)
        finally:
            gc.enable()
        self.batches += batches
        self.round_medians.append(statistics.median(batches))

    def result(self) -> dict[str, Any]:
        """The statistics of every sample of every round."""
        return {
            "case": self.label,
            "x": self.form,
            "config": self.config,
            "per_call": summary(self.per_call),
            "batch": summary(self.batches),
            "batch_best_round_median": min(self.round_medians),
        }


def cpu_model() -> str:
    """The CPU model name, if the platform tells."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def main(argv: list[str] | None = None) -> int:
    """Run every case, print a Markdown table, optionally write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=100_000, help="timed calls per case")
    parser.add_argument("--warmup", type=int, default=5_000, help="untimed calls per case")
    parser.add_argument(
        "--numpy-calls", type=int, default=None, help="timed calls of the NumPy step"
    )
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds")
    parser.add_argument("--json", type=Path, default=None, help="also write the results here")
    args = parser.parse_args(argv)
    numpy_calls = args.numpy_calls or args.calls

    try:
        from fxtc.reference import ReferenceController
    except ImportError:  # the NumPy implementation is optional for this script
        ReferenceController = None

    _, rows_a = load("example_a_paper")
    cases = [Case("empty call (_noop)", "ndarray", ext._noop, lambda: None, rows_a)]
    examples = [
        ("Example A, paper (n=2, 11 nodes)", "example_a_paper"),
        ("Example A, compensated (n=2, 11 nodes)", "example_a_compensated"),
        ("electromechanical, paper (n=3, 11 nodes)", "electromechanical_paper"),
    ]
    numpy_cases: list[Case] = []
    for label, name in examples:
        cfg, rows = load(name)
        for form in ("ndarray", "list", "tuple"):
            ctrl = fxtc.Controller.from_config(cfg)
            cases.append(Case(label, form, ctrl.step, ctrl.reset, as_form(rows, form), name))
        ctrl = fxtc.Controller.from_config(cfg)
        record = ext.StepRecord(ctrl)
        cases.append(
            Case(f"{label}, out=StepRecord", "ndarray", ctrl.step, ctrl.reset, rows, "", record)
        )
        if ReferenceController is not None:
            ref = ReferenceController.from_config(cfg)
            numpy_cases.append(
                Case(f"NumPy reference: {label}", "ndarray", ref.step, ref.reset, rows, name)
            )

    for case in cases:
        case.warm_up(args.warmup)
    for case in numpy_cases:
        case.warm_up(min(args.warmup, 1000))
    # Rounds interleave the cases, so that a disturbance of the machine spreads over all.
    for _ in range(args.rounds):
        for case in cases:
            case.run_round(-(-args.calls // args.rounds))
        for case in numpy_cases:
            case.run_round(-(-numpy_calls // args.rounds))
    timer = summary(timer_overhead(args.calls))

    results = [c.result() for c in cases]
    numpy_rows = {c.config: c.result() for c in numpy_cases}
    floor = results[0]["batch"]["median"]
    for r in results:
        r["ratio_to_empty"] = r["batch"]["median"] / floor
        ref_row = numpy_rows.get(r["config"])
        if ref_row is not None and r["x"] == "ndarray":
            r["numpy_over_this"] = ref_row["batch"]["median"] / r["batch"]["median"]
    all_rows = results + list(numpy_rows.values())

    header = (
        f"Python {platform.python_version()}, NumPy {np.__version__}, fxtc {ext.__version__}, "
        f"{cpu_model()}; {args.calls} timed calls per case ({numpy_calls} for NumPy) in "
        f"{args.rounds} interleaved rounds, batches of {BATCH}"
    )
    print(header)
    print()
    table = []
    for c in all_rows:
        pc, b = c["per_call"], c["batch"]
        ratio = f"{c['ratio_to_empty']:.1f}" if "ratio_to_empty" in c else ""
        speedup = f"{c['numpy_over_this']:.0f}x" if "numpy_over_this" in c else ""
        times = (pc["median"], pc["p99"], pc["p999"], b["median"])
        times += (c["batch_best_round_median"], b["p99"])
        table.append([c["case"], c["x"], *(f"{v:.0f}" for v in times), ratio, speedup])
    timer_times = (f"{timer[k]:.0f}" for k in ("median", "p99", "p999"))
    table.append(["timer (perf_counter_ns pair)", "", *timer_times, "", "", "", "", ""])
    header = ("case", "x", "per call median [ns]", "p99", "p99.9", "batch-100 median [ns/call]")
    header += ("best round", "batch p99", "/ empty call", "NumPy / this")
    print_table(header, "llrrrrrrrr", table)
    plain = {(r["case"], r["x"]): r for r in results}
    print()
    for r in results:
        if r["case"].endswith(", out=StepRecord"):
            base = plain[(r["case"].removesuffix(", out=StepRecord"), "ndarray")]
            r["record_over_plain"] = r["batch"]["median"] / base["batch"]["median"]
            print(
                f"{base['case']}: step(..., out=StepRecord) / step() = "
                f"{r['record_over_plain']:.2f} (batch-100 medians)"
            )
    if ReferenceController is None:
        print("\n(fxtc.reference is not available: no NumPy comparison)")

    if args.json is not None:
        args.json.write_text(
            json.dumps(
                {"header": header, "timer": timer, "cases": all_rows}, indent=2, default=float
            ),
            encoding="utf-8",
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
