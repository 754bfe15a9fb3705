"""Chattering of the sampled law: explicit against implicit against DSC (``docs/law.md`` §8.1).

Example A, compensated mode, the abrupt fault of (75) at ``T0 = 10``, ``x(0) = [0.2, -0.3]``,
``x_d = 0.5 sin t``, 20 s, for several sampling periods. Per run: the total variation of ``u``
per second for ``t >= 1`` s, the share of samples (``t >= 1`` s) where ``du`` changes sign, and
the largest ``|x_1 - x_d|`` after ``T0``. Run from the repository root (prints a Markdown
table)::

    python scripts/chatter_study.py [dt ...]
"""

from __future__ import annotations

import sys
import time
from typing import Any

import fxtc
import numpy as np
from fxtc import faults, plants, presets
from fxtc.baselines import EXAMPLE_A_DSC_GAINS, DSCBaseline
from fxtc.references import Sine

T0, T_END, X0 = 10.0, 20.0, (0.2, -0.3)
DTS = (2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2)


def metrics(res: Any, t_from: float = 1.0) -> dict[str, float]:
    """TV of ``u`` per second and the sign-change share for ``t >= t_from``; error after T0."""
    t = np.asarray(res.t)
    u = np.asarray(res.u)
    n = min(len(t), len(u))
    t, u = t[:n], u[:n]
    keep = t >= t_from
    du = np.diff(u[keep])
    span = float(t[keep][-1] - t[keep][0])
    flips = np.count_nonzero(du[1:] * du[:-1] < 0.0)
    e = np.abs(np.asarray(res.x)[:n, 0] - np.asarray(res.xd)[:n, 0])
    return {
        "tv": float(np.abs(du).sum() / span),
        "flips": flips / max(len(du) - 1, 1),
        "err_after": float(e[t > T0].max()),
        "completed": float(res.violation is None),
    }


def controller(kind: str) -> Any:
    """Return the controller of one column."""
    if kind == "dsc":
        return DSCBaseline(EXAMPLE_A_DSC_GAINS["k"], EXAMPLE_A_DSC_GAINS["tau"])
    cfg = presets.example_a_config("compensated")
    cfg["discretisation"] = kind
    return fxtc.Controller.from_config(cfg)


def main(dts: tuple[float, ...]) -> None:
    """Print the table for the sampling periods `dts`."""
    print("| dt | explicit TV / flips / err | implicit TV / flips / err | DSC TV / flips / err |")
    print("|---|---|---|---|")
    for dt in dts:
        cells = []
        for kind in ("explicit", "implicit", "dsc"):
            plant = plants.ExampleA(faults.AdditiveFault(faults.Abrupt(T0)))
            t0 = time.perf_counter()
            res = fxtc.simulate(plant, controller(kind), X0, T_END, dt, Sine(0.5, 1.0))
            m = metrics(res)
            ok = "" if m["completed"] else " (stopped)"
            cells.append(
                f"{m['tv']:.3g} / {100 * m['flips']:.2f} % / {m['err_after']:.2g}{ok}"
                f" [{time.perf_counter() - t0:.0f} s]"
            )
        print(f"| {dt:g} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main(tuple(float(a) for a in sys.argv[1:]) or DTS)


def electromechanical(mode: str, kind: str, dt: float, t_end: float = 5.0) -> dict[str, float]:
    """TV of the voltage per second (``t >= 1`` s) and its sign-change share, ``Sine(1, 1)``."""
    cfg = presets.electromechanical_config(mode)
    cfg["discretisation"] = kind
    plant = plants.Electromechanical()
    res = fxtc.simulate(
        plant, fxtc.Controller.from_config(cfg), plant.x0, t_end, dt, Sine(1.0, 1.0)
    )
    t = np.asarray(res.t)
    v = np.asarray(res.v)[: len(t)]
    dv = np.diff(v[t[: len(v)] >= 1.0])
    return {
        "tv": float(np.abs(dv).sum() / (t_end - 1.0)),
        "flips": float(np.count_nonzero(dv[1:] * dv[:-1] < 0.0) / max(len(dv) - 1, 1)),
        "completed": float(res.violation is None),
    }
