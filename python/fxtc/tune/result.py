"""The result of :func:`fxtc.tune.tune`: the front, every trial, and their files.

``pareto.json`` holds the budget, the knobs searched (name, range, scale), the objectives,
the requirements, the training and held-out scenario counts, and per front point its
configuration, its training metrics (worst case over the training scenarios) and, with
held-out scenarios, per metric the held-out mean with its bootstrap 95 % interval and the
held-out worst case.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from fxtc._atomic import write_text, write_with
from fxtc.tune.knobs import Knob
from fxtc.tune.scenarios import METRICS

__all__ = ["TuneResult", "front_entry"]

FloatArray = npt.NDArray[np.float64]

#: Bootstrap resamples of the held-out intervals.
RESAMPLES = 2000


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def _interval(values: FloatArray, seed: int) -> list[float | None]:
    """Bootstrap 95 % interval of the mean (percentile method, fixed seed)."""
    from scipy.stats import bootstrap  # type: ignore[import-untyped]

    v = values[np.isfinite(values)]
    if v.size < values.size or v.size < 2 or np.ptp(v) == 0.0:
        m = _num(float(np.mean(values))) if values.size else None
        return [m, m]
    res = bootstrap(
        (v,),
        np.mean,
        confidence_level=0.95,
        n_resamples=RESAMPLES,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    ci = res.confidence_interval
    return [_num(float(ci.low)), _num(float(ci.high))]


def front_entry(
    template: Mapping[str, Any],
    knobs: Sequence[Knob],
    params: Mapping[str, float],
    train: Mapping[str, Any],
    held: Mapping[str, FloatArray] | None,
    i: int,
    seed: int,
) -> dict[str, Any]:
    """Describe one front point.

    Parameters
    ----------
    template : mapping
        The tuned configuration's template.
    knobs : sequence of Knob
        The knobs searched.
    params : mapping
        The point's knob values.
    train : mapping
        Its training metrics (worst case), by metric name.
    held : mapping or None
        Per metric the ``(P, S_test)`` held-out values of every front point, or ``None``.
    i : int
        The point's row in `held`.
    seed : int
        Seed of the bootstrap.

    Returns
    -------
    dict
        ``params``, ``config``, ``train`` and (with `held`) ``test``: per metric ``mean``,
        ``ci95`` and ``worst``.
    """
    cfg = {k: (list(v) if isinstance(v, (list, tuple)) else v) for k, v in template.items()}
    for knob in knobs:
        if knob.index is None:
            cfg[knob.field] = float(params[knob.name])
        else:
            cfg[knob.field][knob.index] = float(params[knob.name])
    entry: dict[str, Any] = {
        "params": {k: float(v) for k, v in params.items()},
        "config": cfg,
        "train": {m: _num(float(train[m])) for m in METRICS},
    }
    if held is not None:
        test: dict[str, Any] = {}
        for m in METRICS:
            row = np.asarray(held[m][i], dtype=np.float64)
            worst = float(row.min() if m == "margin" else row.max())
            test[m] = {
                "mean": _num(float(row.mean())),
                "ci95": _interval(row, seed),
                "worst": _num(worst),
            }
        entry["test"] = test
    return entry


@dataclass(eq=False)
class TuneResult:
    """What a search found.

    Parameters
    ----------
    front : list of dict
        The Pareto front of the feasible trials, sorted by the first objective (entries as
        :func:`front_entry` returns).
    trials : pandas.DataFrame
        Every trial: its number, objective values, knob values and worst-case metrics.
    knobs : list of Knob
        The knobs searched.
    objectives : list of str
        The objectives.
    requirements : dict
        The requirements (limits) as constraints.
    budget : int
        Configurations evaluated.
    n_train, n_test : int
        Training and held-out scenario counts.
    compare : dict
        The compared configuration (default the template) on the same scenarios, as a
        front entry.
    setup : dict
        Horizon, sampling period, sampler, seed, batch and wall time.
    """

    front: list[dict[str, Any]]
    compare: dict[str, Any]
    trials: Any
    knobs: list[Knob]
    objectives: list[str]
    requirements: dict[str, float]
    budget: int
    n_train: int
    n_test: int
    setup: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Return the content of ``pareto.json``.

        Returns
        -------
        dict
            JSON-ready: ``budget``, ``knobs``, ``objectives``, ``requirements``,
            ``n_train``, ``n_test``, ``setup``, ``feasible`` (count), ``compare`` and
            ``front``.
        """
        feasible = 0
        if len(self.trials):
            cols = [c for c in self.trials.columns if c == "user_attrs_constraints"]
            if cols:
                feasible = int(sum(all(c <= 0 for c in v) for v in self.trials[cols[0]]))
        return {
            "budget": self.budget,
            "knobs": [
                {
                    "name": k.name,
                    "low": k.low,
                    "high": k.high,
                    "scale": "log" if k.log else "linear",
                }
                for k in self.knobs
            ],
            "objectives": self.objectives,
            "requirements": self.requirements,
            "n_train": self.n_train,
            "n_test": self.n_test,
            "setup": self.setup,
            "feasible": feasible,
            "compare": self.compare,
            "front": self.front,
        }

    def to_markdown(self) -> str:
        """Return the front as a Markdown table (``pareto.md``).

        Returns
        -------
        str
            One row per front point, and a last row ``compared`` (the compared
            configuration): the training worst case of each objective and, with held-out
            scenarios, the held-out mean with its 95 % interval.
        """
        head = ["#"] + [f"{o} (train)" for o in self.objectives]
        if self.n_test:
            head += [f"{o} (held-out mean [95 % CI])" for o in self.objectives]
        lines = [
            f"Budget {self.budget}, {self.n_train} training and {self.n_test} held-out "
            f"scenarios, {len(self.front)} front points.",
            "",
            "| " + " | ".join(head) + " |",
            "|" + "---|" * len(head),
        ]

        def fmt(v: float | None) -> str:
            return "-" if v is None else f"{v:.4g}"

        rows = [(str(i), e) for i, e in enumerate(self.front)]
        for label, e in [*rows, ("compared", self.compare)]:
            row = [label] + [fmt(e["train"][o]) for o in self.objectives]
            if self.n_test:
                for o in self.objectives:
                    t = e["test"][o]
                    row.append(f"{fmt(t['mean'])} [{fmt(t['ci95'][0])}, {fmt(t['ci95'][1])}]")
            lines.append("| " + " | ".join(row) + " |")
        return "\n".join(lines) + "\n"

    def plot(self, ax: Any = None) -> Any:
        """Plot the front in the first two objectives (training, held-out if any).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw on (default a new figure's).

        Returns
        -------
        matplotlib.axes.Axes
            The axes.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(5, 4))
        xo = self.objectives[0]
        yo = self.objectives[1] if len(self.objectives) > 1 else self.objectives[0]
        xs = [e["train"][xo] for e in self.front]
        ys = [e["train"][yo] for e in self.front]
        ax.plot(xs, ys, "o-", label="training (worst case)")
        if self.n_test:
            xt = [e["test"][xo]["mean"] for e in self.front]
            yt = [e["test"][yo]["mean"] for e in self.front]
            ax.plot(xt, yt, "s--", label="held-out (mean)")
        c = self.compare["train"]
        ax.plot([c[xo]], [c[yo]], "k*", markersize=10, label="compared (training)")
        ax.set_xlabel(xo)
        ax.set_ylabel(yo)
        ax.legend()
        return ax

    def write(self, out: str | Path) -> list[Path]:
        """Write ``pareto.json``, ``pareto.md``, ``pareto.png`` and ``trials.csv`` to `out`.

        Parameters
        ----------
        out : str or pathlib.Path
            The output directory (created if missing).

        Returns
        -------
        list of pathlib.Path
            The files written.
        """
        import matplotlib.pyplot as plt

        d = Path(out)
        d.mkdir(parents=True, exist_ok=True)
        paths = [d / "pareto.json", d / "pareto.md", d / "pareto.png", d / "trials.csv"]
        # each file is written whole or not at all (a temporary file renamed into place)
        write_text(paths[0], json.dumps(self.to_dict(), indent=1) + "\n")
        write_text(paths[1], self.to_markdown())
        ax = self.plot()
        try:
            write_with(paths[2], lambda p: ax.figure.savefig(p, dpi=120, bbox_inches="tight"))
        finally:
            plt.close(ax.figure)
        write_with(paths[3], lambda p: self.trials.to_csv(p, index=False))
        return paths
