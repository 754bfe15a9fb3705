"""Gains for a third-order plant of one's own, searched with :func:`fxtc.tune.tune`.

Run it from the repository root (Optuna needed: ``pip install "fxtc[tune]"``)::

    python examples/tune_own_plant.py                      # 200 trials, 20 + 20 scenarios
    python examples/tune_own_plant.py --trials 16 --scenarios 4 --t-end 4 --out out/tune3

The plant, its constraints and the starting configuration come from
``examples/own_plant.toml`` (:mod:`own_plant`). The search minimises the worst error after
the fault and the worst total variation of ``u`` over the training scenarios, with every
run inside its state and barrier constraints and ``max |u| <= 150`` as requirements; each
front point is then run on held-out scenarios. The script prints, per front point, whether it
keeps every constraint and the requirement on every training and every held-out scenario,
and exits 0 when at least one point does.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from fxtc import tune
from own_plant import HERE, load

#: The requirement on the worst ``max |u|`` of a training run.
PEAK_U = 150.0


def main(argv: Sequence[str] | None = None) -> int:
    """Search the gains of the plant of ``own_plant.toml`` and check the front's constraints.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments (default ``sys.argv[1:]``): ``--trials N``, ``--scenarios N``
        (training and held-out each), ``--t-end T``, ``--out DIR``.

    Returns
    -------
    int
        0 if a front point keeps every constraint on every scenario, 1 otherwise.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--scenarios", type=int, default=20)
    parser.add_argument("--t-end", type=float, default=10.0)
    parser.add_argument("--out", type=Path, default=None, help="write pareto.* and trials.csv")
    args = parser.parse_args(argv)

    case = load(HERE / "own_plant.toml")
    t_end = float(args.t_end)
    onsets = (0.3 * t_end, 0.7 * t_end)
    # The training runs use two references, the slowest and the fastest of the held-out range
    # at its largest amplitude (one simulate_many call per fault kind and reference); the
    # held-out runs draw theirs, so the front is checked on references it was not tuned on.
    half = max(args.scenarios // 2, 1)
    train = [
        *tune.sample_scenarios(
            half, case["x0"], seed=1, T0=onsets, amplitude=(0.5, 0.5), omega=(0.5, 0.5)
        ),
        *tune.sample_scenarios(
            args.scenarios - half,
            case["x0"],
            seed=3,
            T0=onsets,
            amplitude=(0.5, 0.5),
            omega=(1.5, 1.5),
        ),
    ]
    test = tune.sample_scenarios(args.scenarios, case["x0"], seed=2, T0=onsets)
    res = tune.tune(
        case["plant"],
        case["config"],
        train,
        test=test,
        requirements={"peak_u": PEAK_U},
        trials=args.trials,
        batch=16,
        t_end=t_end,
        dt=case["dt"],
    )
    ok = 0
    for i, point in enumerate(res.front):
        tr, te = point["train"], point["test"]
        held = (
            tr["failed"] == 0
            and tr["margin"] is not None
            and tr["margin"] > 0
            and tr["peak_u"] <= PEAK_U
            and te["failed"]["worst"] == 0
            and te["margin"]["worst"] is not None
            and te["margin"]["worst"] > 0
            and te["peak_u"]["worst"] <= PEAK_U
        )
        ok += held
        verdict = "every constraint held" if held else "NOT held"
        print(
            f"point {i}: train worst error {tr['error_after_fault']:.4g}, tv {tr['tv_u']:.4g}, "
            f"margin {tr['margin']:.3g}; held-out worst margin {te['margin']['worst']:.3g}, "
            f"peak |u| {te['peak_u']['worst']:.3g}, failed {te['failed']['worst']:.0f}: {verdict}"
        )
    print(
        f"{ok} of {len(res.front)} front points keep every constraint on {len(train)} training "
        f"and {len(test)} held-out scenarios ({res.setup['wall_time']:.0f} s)"
    )
    if args.out is not None:
        for path in res.write(args.out):
            print(f"wrote {path}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
