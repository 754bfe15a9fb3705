"""A third-order plant of one's own, with its controller and reference read from TOML.

Run it from the repository root::

    python examples/own_plant.py                       # examples/own_plant.toml, 10 s
    python examples/own_plant.py --t-end 0.5 --plot own_plant.png
    python examples/own_plant.py --t-end 2 --runs 200     # and a spread of a3 over 200 runs
    FXTC_EXAMPLE_T_END=0.5 python examples/own_plant.py

The plant is written here in strict-feedback form with unit input gain (``docs/law.md`` §1);
its parameters, the controller configuration, the RBF grid and the reference come from the
TOML file. Before the run the start is checked with :func:`fxtc.admissibility`: when the law
refuses it (``|z_i(0)| >= kb_i``), the report says at which stage and by how much, and the run
starts from the nearby admissible state it suggests.

With ``--runs N`` the plant is also run ``N`` times with :func:`fxtc.simulate_many`, its
coefficient ``a3`` spread over ``[0.8, 1.2]`` times the file's value: the class declares
``per_run = ("a1", "a2", "a3")``, so each of these holds a number or one value per run, and
the engine gives every block of runs its own rows (``docs/own_plant.md``).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import fxtc
import numpy as np
from fxtc import presets
from fxtc.config import validate_config
from fxtc.references import from_spec

HERE = Path(__file__).resolve().parent


class ThirdOrderPlant:
    """``x1' = x2 + a1 sin x1``, ``x2' = x3 + a2 x1 x2``, ``x3' = u + a3 (x2^2 - x3)``.

    Parameters
    ----------
    a1, a2, a3 : float or array_like
        Coefficients of the unknown nonlinearities (the controller does not know them): one
        number, or one value per run of :func:`fxtc.simulate_many` (an ``(M,)`` array).
    state_bounds : sequence of float
        Constraints ``|x_i| < kc_i``, checked by the metrics.
    """

    order = 3
    state_names = ("x1", "x2", "x3")
    #: Attributes that may hold one value per run: simulate_many slices them for each block.
    per_run = ("a1", "a2", "a3")

    def __init__(self, a1: Any, a2: Any, a3: Any, state_bounds: Sequence[float]) -> None:
        self.a1, self.a2, self.a3 = _coefficient(a1), _coefficient(a2), _coefficient(a3)
        self.state_bounds = tuple(float(b) for b in state_bounds)

    def rhs(self, t: float, x: Sequence[float], u: float) -> tuple[float, float, float]:
        """Return ``dx/dt``.

        Parameters
        ----------
        t : float
            Time [s].
        x : sequence of float
            State.
        u : float
            Input.

        Returns
        -------
        tuple of float
            The derivative.
        """
        x1, x2, x3 = x
        return (
            x2 + self.a1 * math.sin(x1),
            x3 + self.a2 * x1 * x2,
            u + self.a3 * (x2 * x2 - x3),
        )

    def rhs_many(self, t: float, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """Return ``dX/dt`` of many runs at once (what :func:`fxtc.simulate_many` calls).

        Parameters
        ----------
        t : float
            Time [s].
        X : numpy.ndarray
            States, ``(M, 3)``.
        U : numpy.ndarray
            Inputs, ``(M,)``.

        Returns
        -------
        numpy.ndarray
            The derivatives, ``(M, 3)``.
        """
        x1, x2, x3 = X[:, 0], X[:, 1], X[:, 2]
        return np.stack(
            [x2 + self.a1 * np.sin(x1), x3 + self.a2 * x1 * x2, U + self.a3 * (x2 * x2 - x3)],
            axis=1,
        )


def _coefficient(value: Any) -> Any:
    """Return a coefficient as a float, or as a float64 array when it has one value per run."""
    return float(value) if np.ndim(value) == 0 else np.asarray(value, dtype=np.float64)


def spread(case: dict[str, Any], x0: Sequence[float], t_end: float, runs: int) -> None:
    """Run the plant ``runs`` times with ``a3`` spread over ``[0.8, 1.2]`` times its value.

    Parameters
    ----------
    case : dict
        The case of :func:`load`.
    x0 : sequence of float
        Initial state of every run.
    t_end : float
        Horizon [s].
    runs : int
        Number of runs.
    """
    plant = case["plant"]
    a3 = plant.a3 * np.linspace(0.8, 1.2, runs)
    many = ThirdOrderPlant(plant.a1, plant.a2, a3, plant.state_bounds)
    X0 = np.tile(np.asarray(x0, dtype=np.float64), (runs, 1))
    res = fxtc.simulate_many(many, case["config"], X0, t_end, case["dt"], case["reference"])
    table = res.metrics
    print(f"{runs} runs with a3 in [{a3[0]:.4g}, {a3[-1]:.4g}]: {int(res.ok.sum())} completed")
    print(f"  worst state margin: {table['state_margin_min'].min():.4g}")
    print(f"  worst max |z1| after 1 s: {table['max_abs_z1_1s_to_fault'].max():.4g}")


def load(path: Path) -> dict[str, Any]:
    """Read the case: plant, controller configuration, reference and simulation settings.

    Parameters
    ----------
    path : pathlib.Path
        The TOML file (layout of ``examples/own_plant.toml``).

    Returns
    -------
    dict
        ``plant``, ``config``, ``reference``, ``x0``, ``dt``, ``t_end``, ``name``.
    """
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    cfg = dict(doc["controller"])
    grid = doc["rbf"]
    cfg["rbf"] = [
        {
            "centers": presets.diagonal_centers(
                presets.rbf_input_dim(i), grid["low"], grid["high"], grid["nodes"]
            ),
            "width": grid["width"],
        }
        for i in range(1, int(cfg["order"]) + 1)
    ]
    sim = doc["simulation"]
    return {
        "name": doc.get("name", path.stem),
        "plant": ThirdOrderPlant(**doc["plant"]),
        "config": validate_config(cfg, source=str(path)),
        "reference": from_spec(doc["reference"]),
        "x0": [float(v) for v in sim["x0"]],
        "dt": float(sim["dt"]),
        "t_end": float(sim["t_end"]),
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Simulate the plant and controller of a TOML file and check the constraints.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments (default ``sys.argv[1:]``): ``--config FILE``, ``--t-end T``,
        ``--plot FILE``, ``--runs N``.

    Returns
    -------
    int
        0 if the run completed inside the constraints, 1 otherwise.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=HERE / "own_plant.toml")
    parser.add_argument(
        "--t-end", type=float, default=None, help="horizon [s] (default: the file's t_end)"
    )
    parser.add_argument("--plot", type=Path, default=None, help="write a figure to this file")
    parser.add_argument(
        "--runs", type=int, default=0, help="also run N runs with a3 spread (default 0)"
    )
    args = parser.parse_args(argv)

    case = load(args.config)
    env = os.environ.get("FXTC_EXAMPLE_T_END")
    t_end = args.t_end or (float(env) if env else case["t_end"])
    dt, ref, plant = case["dt"], case["reference"], case["plant"]
    ctrl = fxtc.Controller(case["config"])

    x0 = case["x0"]
    report = fxtc.admissibility(ctrl, x0, *ref(0.0), dt=dt)
    print(report)
    if not report.admissible:
        if report.suggestion is None:
            print("no admissible start nearby: move x1(0) closer to xd(0)")
            return 1
        x0 = list(report.suggestion)
        print(f"starting from the suggested admissible state {x0} instead")

    res = fxtc.simulate(plant, ctrl, x0, t_end, dt, ref, progress=False)
    m = res.metrics()
    print(f"{case['name']}: {len(res)} samples, completed = {res.completed}")
    print(f"  max |z1| after 1 s: {m['max_abs_z1_1s_to_fault']}")
    print(f"  u in [{m['u_min']:.4g}, {m['u_max']:.4g}]")
    print(f"  state margins kc_i - max|x_i|: {m['state_margin']}")
    print(f"  barrier margins min(kb_i - |z_i|): {m['barrier_margin']}")
    if args.runs > 0:
        spread(case, x0, t_end, args.runs)

    if args.plot is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(6.0, 6.0), layout="constrained")
        axes[0].plot(res.t, res.x[:, 0], label="$x_1$")
        axes[0].plot(res.t, res.xd[:, 0], "--", label="$x_d$")
        axes[0].legend()
        axes[1].plot(res.t, res.z)
        axes[1].set_ylabel("$z_i$")
        axes[2].plot(res.t, res.u)
        axes[2].set_ylabel("$u$")
        axes[2].set_xlabel("t [s]")
        fig.savefig(args.plot, dpi=120)
        print(f"wrote {args.plot}")
    return 0 if (res.completed and not m["violation"]) else 1


if __name__ == "__main__":
    sys.exit(main())
