"""Benchmark of many-run simulation (a script, not a test).

Figures, each measured in this one run of the script:

1. ``ensemble``: Example A runs (20 s at dt = 1e-3, the paper's abrupt fault at T0 = 10 s,
   x0 uniform in [0.2, -0.3] +- 0.05, metrics only) through :func:`fxtc.simulate_many`,
   against an all-Numba loop of the same runs (the law ported as scalar code without
   temporary arrays, plant and RK4 jitted, metrics online, ``prange`` over the runs);
2. ``bank``: the bank's cost per controller step (Example A, M runs, one thread, called
   from Python), against a Python loop over ``M / 10`` ``fxtc.Controller`` s, rounds of the
   two alternating;
3. ``simulate``: one :func:`fxtc.simulate` run against a hand-written loop around
   ``Controller.step`` with an RK4 of ``ExampleA.rhs``;
4. ``memory``: peak resident memory of ``simulate_many`` over 100,000 runs (metrics only,
   t_end = 0.5 s), in a fresh process.

Usage::

    python benches/ensemble.py                 # everything, full size
    python benches/ensemble.py --runs 1000 --t-end 2 --skip-memory   # a quick look

Numba is a benchmark-only dependency (``pip install -e ".[bench]"``).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from typing import Any

import fxtc
import numpy as np
from fxtc import faults, plants, presets
from fxtc.rk4 import stepper
from fxtc.simulation import Sine

DT = 1e-3
T0 = 10.0


def _x0(m: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.array([0.2, -0.3]) + rng.uniform(-0.05, 0.05, (m, 2))


# ------------------------------------------------------------------------------ Numba loop
def _numba_kernel() -> Any:
    import numba as nb

    @nb.njit(inline="always")
    def basis(zin: Any, dim: int, centers: Any, count: int, eta: float) -> float:
        p = 0.0
        scale = -2.0 / (eta * eta)
        for j in range(count):
            sq = 0.0
            for d in range(dim):
                diff = zin[d] - centers[j, d]
                sq += diff * diff
            p += math.exp(sq * scale)
        return p

    @nb.njit(inline="always")
    def stage(
        i: int, z: float, z_prev: float, d_prev: float, zin: Any, dim: int, th: float, law: Any
    ) -> tuple[bool, float, float, float]:
        # Stage i (0-based) of the law: (inside the barrier, D_i, varrho_i, theta_hat_i_dot)
        # with D_i = kb_i^2 - z_i^2 and xi_i = z_i / D_i; z_prev, d_prev are the z and D of
        # stage i - 1 (0 and 1 for the first stage, whose coupling term is then 0); law holds
        # the gains, the exponents, b and the networks.
        kb, c1, c2, c3, a, gamma, r, alpha, beta, b, centers, counts, eta = law
        if not abs(z) < kb[i]:
            return False, 0.0, 0.0, 0.0
        d = kb[i] * kb[i] - z * z
        xi = z / d
        az = abs(z)
        sg = 1.0 if z > 0.0 else (-1.0 if z < 0.0 else 0.0)
        v = -c1[i] * sg * az**alpha * d ** ((1.0 - alpha) / 2.0)
        v -= c2[i] * sg * az ** (2.0 * beta - 1.0) * d ** (1.0 - beta)
        p = basis(zin, dim, centers[i], counts[i], eta[i])
        a2 = 2.0 * a[i] * a[i]
        v -= (d / d_prev) * z_prev
        v -= (b * th / a2) * xi * p
        v -= b * c3[i] * xi
        return True, d, v, (gamma[i] / a2) * xi * xi * p - 2.0 * r[i] * th

    @nb.njit(inline="always")
    def plant(t: float, y1: float, y2: float, u: float, t0: float) -> tuple[float, float]:
        # Example A (74) with the paper's fault (75), abrupt at t0, on the held input.
        ua = u
        if t >= t0:
            ua = u + (5.0 * (y1 * y2 + 0.3 * math.sin(u)) + 5.0)
        return y2 + 0.1 * y1 * y1, 0.1 * y1 * y2 - 0.2 * y1 + ua

    @nb.njit(parallel=True, fastmath=False)
    def run(
        x0: Any,
        steps: int,
        dt: float,
        t0: float,
        kb: Any,
        c1: Any,
        c2: Any,
        c3: Any,
        a: Any,
        gamma: Any,
        r: Any,
        tau: Any,
        alpha: float,
        beta: float,
        b: float,
        centers: Any,
        counts: Any,
        eta: Any,
        out: Any,
    ) -> None:
        m = x0.shape[0]
        law = (kb, c1, c2, c3, a, gamma, r, alpha, beta, b, centers, counts, eta)
        for run_i in nb.prange(m):
            x1 = x0[run_i, 0]
            x2 = x0[run_i, 1]
            th0 = 0.0
            th1 = 0.0
            s2 = 0.0
            init = False
            max_z1 = 0.0
            max_win = 0.0
            max_after = 0.0
            last5 = -1
            last2 = -1
            last1 = -1
            before = 0
            umin = math.inf
            umax = -math.inf
            peak1 = 0.0
            peak2 = 0.0
            bm0 = math.inf
            bm1 = math.inf
            stopped = -1
            zin = np.empty(4)
            h = dt
            h2 = 0.5 * h
            h6 = h / 6.0
            for k in range(steps + 1):
                t = k * dt
                xd = 0.5 * math.sin(t)
                xd_dot = 0.5 * math.cos(t)
                # stage 1
                z1 = x1 - xd
                zin[0] = x1
                zin[1] = xd
                zin[2] = xd_dot
                ok, d1, v1, thd0 = stage(0, z1, 0.0, 1.0, zin, 3, th0, law)
                if not ok:
                    stopped = k
                    break
                # stage 2
                if not init:
                    s2 = v1
                w = s2 - v1
                s_dot = -w / tau[0]
                z2 = x2 - s2
                zin[0] = x1
                zin[1] = x2
                zin[2] = s2
                zin[3] = s_dot
                ok, _, u, thd1 = stage(1, z2, z1, d1, zin, 4, th1, law)
                if not ok:
                    stopped = k
                    break
                if not (math.isfinite(u) and math.isfinite(v1)):
                    stopped = k
                    break
                th0 += dt * thd0
                th1 += dt * thd1
                s2 = v1 + (s2 - v1) * math.exp(-dt / tau[0])
                init = True
                # online metrics
                max_z1 = max(max_z1, abs(z1))
                if t < t0:
                    before += 1
                    if t >= 1.0:
                        max_win = max(max_win, abs(z1))
                    if not abs(z1) < 0.05:
                        last5 = k
                    if not abs(z1) < 0.02:
                        last2 = k
                    if not abs(z1) < 0.01:
                        last1 = k
                else:
                    max_after = max(max_after, abs(z1))
                umin = min(umin, u)
                umax = max(umax, u)
                peak1 = max(peak1, abs(x1))
                peak2 = max(peak2, abs(x2))
                bm0 = min(bm0, kb[0] - abs(z1))
                bm1 = min(bm1, kb[1] - abs(z2))
                if k == steps:
                    break
                # plant + paper fault (abrupt at t0), RK4 with the held input
                k1a, k1b = plant(t, x1, x2, u, t0)
                k2a, k2b = plant(t + h2, x1 + h2 * k1a, x2 + h2 * k1b, u, t0)
                k3a, k3b = plant(t + h2, x1 + h2 * k2a, x2 + h2 * k2b, u, t0)
                k4a, k4b = plant(t + h, x1 + h * k3a, x2 + h * k3b, u, t0)
                x1 = x1 + h6 * (k1a + 2.0 * (k2a + k3a) + k4a)
                x2 = x2 + h6 * (k1b + 2.0 * (k2b + k3b) + k4b)
            out[run_i, 0] = max_z1
            out[run_i, 1] = max_win
            out[run_i, 2] = max_after
            out[run_i, 3] = (last5 + 1) * dt if last5 + 1 < before else math.nan
            out[run_i, 4] = (last2 + 1) * dt if last2 + 1 < before else math.nan
            out[run_i, 5] = (last1 + 1) * dt if last1 + 1 < before else math.nan
            out[run_i, 6] = umin
            out[run_i, 7] = umax
            out[run_i, 8] = min(0.6 - peak1, 1.0 - peak2)
            out[run_i, 9] = min(bm0, bm1)
            out[run_i, 10] = stopped

    return run


def numba_runs(x0: np.ndarray, t_end: float, threads: int) -> tuple[np.ndarray, float, float]:
    """Run the Numba loop; return (results, compile-and-run seconds, run seconds)."""
    import numba as nb

    nb.set_num_threads(threads)
    cfg = presets.example_a_config()
    kernel = _numba_kernel()
    counts = np.array([len(net["centers"]) for net in cfg["rbf"]], dtype=np.int64)
    centers = np.zeros((2, int(counts.max()), 4))
    for i, net in enumerate(cfg["rbf"]):
        c = np.asarray(net["centers"], dtype=np.float64)
        centers[i, : c.shape[0], : c.shape[1]] = c
    args = [
        np.asarray(cfg[k], dtype=np.float64)
        for k in ("kb", "c1", "c2", "c3", "a", "gamma", "r", "tau")
    ]
    eta = np.array([net["width"] for net in cfg["rbf"]])
    params = (*args, cfg["alpha"], cfg["beta"], cfg["b"], centers, counts, eta)
    out = np.zeros((x0.shape[0], 11))
    start = time.perf_counter()
    kernel(x0[:2], 10, DT, T0, *params, out[:2])  # compile
    compiled = time.perf_counter()
    steps = round(t_end / DT)
    kernel(x0, steps, DT, T0, *params, out)
    end = time.perf_counter()
    return out, end - start, end - compiled


# ------------------------------------------------------------------------------ figures
def figure_ensemble(runs: int, t_end: float, threads: int) -> None:
    x0 = _x0(runs)
    plant = plants.ExampleA(faults.AdditiveFault(faults.Abrupt(T0)))
    cfg = presets.example_a_config()
    ref = Sine(0.5, 1.0)
    start = time.perf_counter()
    res = fxtc.simulate_many(plant, cfg, x0, t_end, DT, ref, threads=threads, progress=False)
    fx = time.perf_counter() - start
    nb_out, nb_total, nb_run = numba_runs(x0, t_end, threads)
    ok = int(res.ok.sum())
    diff = np.nanmax(np.abs(res.metrics["max_abs_z1"].to_numpy() - nb_out[:, 0]))
    print(f"ensemble: {runs} runs x {t_end:g} s, {threads} threads")
    print(f"  simulate_many      {fx:8.2f} s   ({ok} runs ok)")
    print(f"  numba loop         {nb_run:8.2f} s   (+ compile: {nb_total:.2f} s)")
    print(f"  speed vs numba     {nb_run / fx:8.2f} x   (max |max_abs_z1 diff| {diff:.1e})")


def _timed_round(runs: int, samples: int, step: Any, prepare: Any = lambda x: x) -> list[float]:
    """Per-sample cost per run of ``step(k, t, prepare(x), refs, u)``, in ns.

    ``step`` writes the ``runs`` controls into ``u`` or returns them; between samples a cheap
    plant update keeps the states moving. ``prepare`` and storing what ``step`` returns run
    outside the timing.
    """
    x = _x0(runs)
    u = np.zeros(runs)
    plant = plants.ExampleA()
    ref = Sine(0.5, 1.0)
    per_step = []
    for k in range(samples):
        t = k * DT
        refs = ref(t)
        arg = prepare(x)
        start = time.perf_counter()
        out = step(k, t, arg, refs, u)
        per_step.append((time.perf_counter() - start) / runs * 1e9)
        if out is not None:
            u[:] = out
        x = x + DT * plant.rhs_many(t, x, u)
    return per_step


def _bank_round(runs: int, samples: int) -> list[float]:
    """Per-sample cost of one controller step of a fresh bank of ``runs`` runs, in ns."""
    bank = fxtc._fxtc._ControllerBank(presets.example_a_config(), runs, None, 1)

    def step(k: int, t: float, x: np.ndarray, refs: Any, u: np.ndarray) -> None:
        xd, xd_dot, xd_ddot = refs
        bank.step(k, t, x, xd, xd_dot, xd_ddot, DT, math.inf, u)

    per_step = _timed_round(runs, samples, step)
    if not (bank.status()["code"] == 0).all():
        raise RuntimeError("a bank run stopped: the figure would not be the usual path")
    return per_step


def _loop_round(runs: int, samples: int) -> list[float]:
    """Per-sample cost of one step of ``runs`` ``fxtc.Controller`` s stepped in a Python loop
    (the alternative to a bank), on the same runs as :func:`_bank_round`, in ns."""
    cfg = presets.example_a_config()
    ctrls = [fxtc.Controller.from_config(cfg) for _ in range(runs)]

    def step(k: int, t: float, rows: list[list[float]], refs: Any, u: np.ndarray) -> list[float]:
        xd, xd_dot, xd_ddot = refs
        return [c.step(row, xd, xd_dot, xd_ddot, DT) for c, row in zip(ctrls, rows, strict=True)]

    return _timed_round(runs, samples, step, prepare=lambda x: x.tolist())


def figure_bank(runs: int, samples: int, rounds: int = 7) -> None:
    # Bank rounds and Python-loop rounds alternate, so that both see the same machine; the
    # loop steps a tenth of the runs (its cost per step does not depend on their number).
    banks, loops = [], []
    for _ in range(rounds):
        banks.append(statistics.median(_bank_round(runs, samples)))
        loops.append(statistics.median(_loop_round(max(1, runs // 10), samples)))
    bank, loop = statistics.median(banks), statistics.median(loops)
    ratios = [b / lp for b, lp in zip(banks, loops, strict=True)]
    print(f"bank: M = {runs}, {samples} samples, one thread, {rounds} rounds (all runs going)")
    print(
        f"  per controller step {bank:8.1f} ns   "
        f"(median of the rounds' medians; rounds {min(banks):.1f} .. {max(banks):.1f} ns)"
    )
    print(
        f"  Controller.step loop {loop:7.1f} ns   "
        f"(rounds {min(loops):.1f} .. {max(loops):.1f} ns; bank / loop "
        f"{statistics.median(ratios):.3f}, rounds {min(ratios):.3f} .. {max(ratios):.3f})"
    )


def _hand_loop(ctrl: Any, t_end: float) -> tuple[list[list[float]], list[float]]:
    rhs = plants.ExampleA(faults.AdditiveFault(faults.Abrupt(T0))).rhs
    ref = Sine(0.5, 1.0)
    x = [0.2, -0.3]
    steps = round(t_end / DT)
    advance = stepper(rhs, len(x), DT, 1)
    xs: list[list[float]] = []
    us: list[float] = []
    for k in range(steps + 1):
        t = k * DT
        xd, xd_dot, xd_ddot = ref(t)
        u = ctrl.step(x, xd, xd_dot, xd_ddot, DT)
        xs.append(x)
        us.append(u)
        if k == steps:
            break
        x = advance(t, x, u)
    return xs, us


def figure_simulate(t_end: float, repeats: int) -> None:
    cfg = presets.example_a_config()
    plant = plants.ExampleA(faults.AdditiveFault(faults.Abrupt(T0)))
    sims: list[float] = []
    hands: list[float] = []
    for _ in range(repeats):
        c1 = fxtc.Controller.from_config(cfg)
        start = time.perf_counter()
        res = fxtc.simulate(plant, c1, (0.2, -0.3), t_end, DT, Sine(0.5, 1.0), progress=False)
        sims.append(time.perf_counter() - start)
        c2 = fxtc.Controller.from_config(cfg)
        start = time.perf_counter()
        xs, us = _hand_loop(c2, t_end)
        hands.append(time.perf_counter() - start)
    same = np.array_equal(res.x, np.array(xs)) and np.array_equal(res.u, np.array(us))
    sim, hand = statistics.median(sims), statistics.median(hands)
    print(f"simulate: one run of {t_end:g} s with the fault, median of {repeats} (best)")
    print(f"  fxtc.simulate      {sim * 1e3:8.1f} ms   ({min(sims) * 1e3:.1f} ms)")
    print(
        f"  hand-written loop  {hand * 1e3:8.1f} ms   ({min(hands) * 1e3:.1f} ms; identical "
        f"trajectory: {same})"
    )
    print(f"  ratio              {sim / hand:8.2f}")


def figure_memory(runs: int) -> None:
    code = (
        "import resource, numpy as np, fxtc\n"
        "from fxtc import plants, presets, faults\n"
        "from fxtc.simulation import Sine\n"
        f"x0 = np.array([0.2, -0.3]) + np.random.default_rng(0).uniform(-0.05, 0.05, ({runs}, 2))\n"
        "p = plants.ExampleA(faults.AdditiveFault(faults.Abrupt(10.0)))\n"
        "r = fxtc.simulate_many(p, presets.example_a_config(), x0, 0.5, 1e-3, Sine(0.5, 1.0),"
        " progress=False)\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, int(r.ok.sum()))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=3600
    )
    kib, ok = (int(v) for v in proc.stdout.split())
    print(f"memory: {runs} runs, t_end = 0.5 s, metrics only ({ok} runs ok)")
    print(f"  peak RSS           {kib / 1024:8.1f} MiB")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=10_000)
    parser.add_argument("--t-end", type=float, default=20.0)
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--bank-runs", type=int, default=10_000)
    parser.add_argument("--memory-runs", type=int, default=100_000)
    parser.add_argument("--skip-ensemble", action="store_true")
    parser.add_argument("--skip-memory", action="store_true")
    args = parser.parse_args()
    print(
        f"fxtc {fxtc.__version__}, Python {platform.python_version()}, "
        f"{platform.machine()}, {os.cpu_count()} cores, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}"
    )
    figure_bank(args.bank_runs, 200)
    figure_simulate(20.0, 5)
    if not args.skip_ensemble:
        figure_ensemble(args.runs, args.t_end, args.threads)
    if not args.skip_memory:
        figure_memory(args.memory_runs)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"max RSS of this process: {rss:.0f} MiB")


if __name__ == "__main__":
    main()
