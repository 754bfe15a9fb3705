"""A budget-fair benchmark of controller families, built on :func:`fxtc.tune.tune`.

Every family (:data:`FAMILIES`: the law in its two modes, ``paper`` and ``compensated``, and
the baselines ``dsc``, ``blf`` and ``integral``, the integral backstepping design) is searched
over its full default knob set (:func:`fxtc.tune.default_knobs` of its hand-tuned gains) with
the same budget, the same sampler and seed, the same training scenarios and the same
held-out scenarios; only the configuration differs. Each family's search starts at its
hand-tuned gains (its first trial, ``start_at_template`` of :func:`fxtc.tune.tune`), so
those gains, when they meet the requirements, are on the front or dominated by a point of
it; they are also scored beside the front on the same scenarios (``compare``).

The summary picks, per family and per stated bound on the input's total variation, the front
point with the smallest training worst-case error after the fault among those whose training
worst-case ``tv_u`` is within the bound, and reports that point's held-out figures: the mean
over the held-out scenarios with its bootstrap 95 % interval, and the held-out worst case.
The choice is made on the training scenarios only, so the held-out figures are not selected
on.

``fxtc benchmark SPEC.toml --out DIR`` runs it from a file (:mod:`fxtc.tune.benchmark_spec`).
"""

from __future__ import annotations

import functools
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from fxtc._atomic import output_name, write_text, write_with
from fxtc._checks import integer
from fxtc._figures import report_figure, save_report_figure
from fxtc.errors import ConfigError
from fxtc.tune.result import TuneResult
from fxtc.tune.scenarios import Scenario
from fxtc.tune.search import OBJECTIVES, SAMPLERS, tune
from fxtc.tune.spec import _template

__all__ = ["FAMILIES", "TV_BOUNDS", "BenchmarkResult", "benchmark", "family_template"]

#: The families of the benchmark: the law's two modes and the three baselines.
FAMILIES = ("paper", "compensated", "dsc", "blf", "integral")
#: Law families (a mode of the law), the others being baselines.
LAW_FAMILIES = ("paper", "compensated")
#: Default bounds on ``tv_u`` of the summary [1/s].
TV_BOUNDS = (2.0, 20.0, 200.0)


def family_template(family: str, plant: str = "example_a") -> dict[str, Any]:
    """Return the hand-tuned configuration a family's search starts from.

    Parameters
    ----------
    family : str
        One of :data:`FAMILIES`.
    plant : {"example_a", "electromechanical"}, optional
        The built-in plant (the baselines have gains for ``example_a`` only).

    Returns
    -------
    dict
        The law preset of the mode, or the baseline's configuration (``kind``, its gains
        and the barriers ``kb``).

    Raises
    ------
    ConfigError
        For an unknown family, or a baseline on another plant.
    """
    if family not in FAMILIES:
        raise ConfigError(f"families: expected one of {FAMILIES}, got {family!r}"[:190])
    if family not in LAW_FAMILIES and plant != "example_a":
        raise ConfigError(f"families: {family!r} has gains for example_a only, not {plant!r}"[:190])
    key = "preset" if family in LAW_FAMILIES else "family"
    return _template({key: family}, plant, Path("."))


def _check_families(families: Sequence[str] | Mapping[str, Mapping[str, Any]]) -> list[str]:
    if isinstance(families, str):
        raise ConfigError(f"families: expected a list of names, got {families!r}"[:190])
    names = list(families)
    if not names:
        raise ConfigError("families: expected at least one family")
    for i, name in enumerate(names):
        if not isinstance(name, str) or (
            not isinstance(families, Mapping) and name not in FAMILIES
        ):
            raise ConfigError(f"families[{i}] = {name!r}: expected one of {FAMILIES}"[:190])
        output_name(name, f"families[{i}]")
        if isinstance(families, Mapping) and not isinstance(families[name], Mapping):
            raise ConfigError(f"families.{name}: expected a configuration mapping"[:190])
        if names.index(name) != i:
            raise ConfigError(f"families[{i}] = {name!r}: given twice"[:190])
    return names


def _check_scenarios(train: Sequence[Scenario], test: Sequence[Scenario]) -> None:
    if not train:
        raise ConfigError("train: expected at least one scenario")
    if not test:
        raise ConfigError("test: expected at least one held-out scenario")
    seen = {sc: i for i, sc in enumerate(train)}
    for j, sc in enumerate(test):
        if sc in seen:
            raise ConfigError(
                f"test[{j}]: equals train[{seen[sc]}]; the held-out scenarios must differ "
                "from the training ones"
            )


def _check_bounds(tv_bounds: Sequence[float]) -> list[float]:
    if isinstance(tv_bounds, str) or not isinstance(tv_bounds, Sequence) or not tv_bounds:
        raise ConfigError(f"tv_bounds: expected a list of numbers, got {tv_bounds!r}"[:190])
    out = []
    for i, v in enumerate(tv_bounds):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < math.inf:
            raise ConfigError(f"tv_bounds[{i}] = {v!r}: must be a finite number > 0"[:190])
        out.append(float(v))
    return out


def _check_search(
    trials: int,
    batch: int,
    sampler: str,
    seed: int,
    objectives: Sequence[str],
    reqs: Mapping[str, float],
) -> None:
    integer(trials, "trials", minimum=1, maximum=10**6)
    integer(seed, "seed", minimum=0, maximum=2**32 - 1)
    integer(batch, "batch", minimum=1, maximum=4096)
    if sampler not in SAMPLERS:
        raise ConfigError(f"sampler: expected one of {SAMPLERS}, got {sampler!r}"[:190])
    if isinstance(objectives, str) or not objectives:
        raise ConfigError(f"objectives: expected a list of metrics, got {objectives!r}"[:190])
    if "error_after_fault" not in objectives or "tv_u" not in objectives:
        raise ConfigError(
            f"objectives: the benchmark needs error_after_fault and tv_u, got {objectives!r}"[:190]
        )
    for name in objectives:
        if name not in OBJECTIVES:
            raise ConfigError(f"objectives: expected one of {OBJECTIVES}, got {name!r}"[:190])
    for name, limit in reqs.items():
        if name not in OBJECTIVES:
            raise ConfigError(f"requirements: expected one of {OBJECTIVES}, got {name!r}"[:190])
        if isinstance(limit, bool) or not isinstance(limit, (int, float)) or math.isnan(limit):
            raise ConfigError(f"requirements.{name} = {limit!r}: must be a number"[:190])


def _csv(table: Any, path: Path) -> None:
    table.to_csv(path, index=False)


def _held_ok(test: Mapping[str, Any], reqs: Mapping[str, float]) -> bool:
    """Whether every held-out scenario met the constraints (from the held-out worst cases)."""
    return _feasible({m: v["worst"] for m, v in test.items()}, reqs)


def _feasible(train: Mapping[str, float | None], reqs: Mapping[str, float]) -> bool:
    """Whether training worst-case metrics meet the search's constraints."""
    if train["failed"] != 0.0 or train["margin"] is None or not train["margin"] > 0.0:
        return False
    for name, limit in reqs.items():
        v = train[name]
        if v is None or (v < limit if name == "margin" else v > limit):
            return False
    return True


@dataclass(eq=False)
class BenchmarkResult:
    """The fronts of every family, searched alike.

    Parameters
    ----------
    results : dict of str to TuneResult
        Per family (in the order searched) its search.
    train, test : list of Scenario
        The training and held-out scenarios every family was searched and reported on.
    tv_bounds : list of float
        The summary's bounds on ``tv_u``.
    setup : dict
        The common set-up: plant, budget, sampler, seed, batch, objectives, requirements,
        horizon, sampling period.
    """

    results: dict[str, TuneResult]
    train: list[Scenario]
    test: list[Scenario]
    tv_bounds: list[float]
    setup: dict[str, Any] = field(default_factory=dict)

    def best(self, family: str, tv_bound: float) -> dict[str, Any] | None:
        """Return a family's front point chosen at a bound on ``tv_u`` (on training data).

        Parameters
        ----------
        family : str
            A searched family.
        tv_bound : float
            The bound on the training worst-case ``tv_u``.

        Returns
        -------
        dict or None
            ``index`` (in the front) and the front entry with the smallest training
            worst-case ``error_after_fault`` among those within the bound, or ``None`` when
            no front point is.
        """
        front = self.results[family].front
        ok = [
            (e["train"]["error_after_fault"], i)
            for i, e in enumerate(front)
            if e["train"]["tv_u"] is not None
            and e["train"]["tv_u"] <= tv_bound
            and e["train"]["error_after_fault"] is not None
        ]
        if not ok:
            return None
        i = min(ok)[1]
        return {"index": i, **front[i]}

    def summary(self) -> list[dict[str, Any]]:
        """Return the chosen point of every family at every bound (see :meth:`best`).

        Returns
        -------
        list of dict
            ``family``, ``tv_bound``, ``index`` (``None`` without a point), the held-out
            ``error_after_fault``, ``tv_u``, ``peak_u`` and ``margin`` (mean, 95 % interval,
            worst case), ``held_out_ok`` (every constraint and requirement held on every
            held-out scenario), and the same figures of the family's hand-tuned gains.
        """
        rows = []
        keys = ("error_after_fault", "tv_u", "peak_u", "margin")
        for bound in self.tv_bounds:
            for family, res in self.results.items():
                b = self.best(family, bound)
                rows.append(
                    {
                        "family": family,
                        "tv_bound": bound,
                        "index": None if b is None else b["index"],
                        "test": None if b is None else {k: b["test"][k] for k in keys},
                        "held_out_ok": None if b is None else _held_ok(b["test"], res.requirements),
                        "hand_tuned": {k: res.compare["test"][k] for k in keys},
                    }
                )
        return rows

    def to_dict(self) -> dict[str, Any]:
        """Return the content of ``pareto.json``.

        Returns
        -------
        dict
            ``setup`` (common), ``scenarios`` (``train`` and ``test``, every field),
            ``families`` (per family :meth:`fxtc.tune.TuneResult.to_dict`: ``budget``,
            ``knobs`` with ranges, ``n_train``, ``n_test``, ``front`` with held-out
            ``test`` metrics and ``ci95``, ``compare``, ...) and ``summary``.
        """
        return {
            "setup": {**self.setup, "tv_bounds": self.tv_bounds},
            "scenarios": {
                "train": [asdict(s) for s in self.train],
                "test": [asdict(s) for s in self.test],
            },
            "families": {f: r.to_dict() for f, r in self.results.items()},
            "summary": self.summary(),
        }

    def to_markdown(self) -> str:
        """Return ``pareto.md``: the summary, then one front table per family.

        Returns
        -------
        str
            Markdown.
        """

        def fmt(v: float | None) -> str:
            return "-" if v is None else f"{v:.4g}"

        def cell(t: Mapping[str, Any]) -> str:
            return f"{fmt(t['mean'])} [{fmt(t['ci95'][0])}, {fmt(t['ci95'][1])}]"

        s = self.setup
        lines = [
            "# Benchmark of the controller families",
            "",
            f"Every family: budget {s.get('trials')} configurations, sampler "
            f"{s.get('sampler')} (seed {s.get('seed')}), its full default knob set, the same "
            f"{len(self.train)} training and {len(self.test)} held-out scenarios "
            f"(t_end {s.get('t_end')} s, dt {s.get('dt')} s), requirements "
            f"{s.get('requirements')} and every margin > 0 on every training scenario; each "
            "search starts at the family's hand-tuned gains.",
            "",
            "## Summary",
            "",
            "Per bound on the training worst-case `tv_u`, the front point with the smallest "
            "training worst-case error after the fault; its held-out figures are the mean "
            "over the held-out scenarios [bootstrap 95 % interval] and the worst case.",
            "",
            "| TV bound | family | point | error after fault, held-out mean [95 % CI] | "
            "worst | tv_u, held-out mean [95 % CI] | peak abs(u), worst | margin, worst | "
            "constraints held (held-out) |",
            "|---:|---|---:|---|---:|---|---:|---:|---|",
        ]
        for row in self.summary():
            t = row["test"]
            if t is None:
                lines.append(
                    f"| {fmt(row['tv_bound'])} | {row['family']} | none | - | - | - | - | - | - |"
                )
                continue
            e = t["error_after_fault"]
            lines.append(
                f"| {fmt(row['tv_bound'])} | {row['family']} | {row['index']} | {cell(e)} | "
                f"{fmt(e['worst'])} | {cell(t['tv_u'])} | {fmt(t['peak_u']['worst'])} | "
                f"{fmt(t['margin']['worst'])} | {'yes' if row['held_out_ok'] else 'no'} |"
            )
        lines += [
            "",
            "The hand-tuned gains of each family on the same held-out scenarios:",
            "",
            "| family | meets the requirements (training) | error after fault, held-out mean "
            "[95 % CI] | tv_u, held-out mean [95 % CI] | peak abs(u), worst | margin, worst |",
            "|---|---|---|---|---:|---:|",
        ]
        for family, res in self.results.items():
            c = res.compare["test"]
            ok = "yes" if _feasible(res.compare["train"], res.requirements) else "no"
            lines.append(
                f"| {family} | {ok} | {cell(c['error_after_fault'])} | {cell(c['tv_u'])} | "
                f"{fmt(c['peak_u']['worst'])} | {fmt(c['margin']['worst'])} |"
            )
        for family, res in self.results.items():
            knobs = ", ".join(f"{k.name} [{k.low:.3g}, {k.high:.3g}]" for k in res.knobs)
            wall = res.setup.get("wall_time", float("nan"))
            feasible = res.to_dict()["feasible"]
            lines += [
                "",
                f"## {family}",
                "",
                f"Knobs ({len(res.knobs)}): {knobs}. {feasible} of {res.budget} trials "
                f"feasible; {wall:.0f} s.",
                "",
                res.to_markdown(),
            ]
        return "\n".join(lines).rstrip("\n") + "\n"

    def figure(self) -> Any:
        """Draw every family's front, held-out mean error after the fault against ``tv_u``.

        Returns
        -------
        matplotlib.figure.Figure
            One marker series per family (log axes), its hand-tuned gains as a star of the
            same colour, and the bounds of the summary as dotted lines.
        """
        from matplotlib.ticker import NullFormatter

        fig = report_figure((6.4, 4.8), layout="constrained")
        ax = fig.subplots()
        for k, (family, res) in enumerate(self.results.items()):
            colour = f"C{k}"
            pts = sorted(
                (e["test"]["tv_u"]["mean"], e["test"]["error_after_fault"]["mean"])
                for e in res.front
                if e["test"]["tv_u"]["mean"] and e["test"]["error_after_fault"]["mean"]
            )
            if pts:
                xs, ys = zip(*pts, strict=True)
                ax.plot(xs, ys, "o-", color=colour, markersize=4, label=family)
            c = res.compare["test"]
            if c["tv_u"]["mean"] and c["error_after_fault"]["mean"]:
                x, y = c["tv_u"]["mean"], c["error_after_fault"]["mean"]
                ax.plot([x], [y], "*", color=colour, markersize=11, markeredgecolor="k")
        for j, bound in enumerate(self.tv_bounds):
            label = "TV bounds (on the training worst case)" if j == 0 else None
            ax.axvline(bound, color="0.5", linestyle=":", linewidth=1, label=label)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("tv_u, held-out mean [1/s]")
        ax.set_ylabel("error after the fault, held-out mean")
        ax.set_title("Fronts (circles) and hand-tuned gains (stars)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        return fig

    def write(self, out: str | Path) -> list[Path]:
        """Write ``pareto.json``, ``pareto.md``, ``pareto.png`` and ``trials_<family>.csv``.

        Parameters
        ----------
        out : str or pathlib.Path
            The output directory (created if missing); every file is written atomically.

        Returns
        -------
        list of pathlib.Path
            The files written.
        """
        d = Path(out)
        d.mkdir(parents=True, exist_ok=True)
        paths = [
            write_text(d / "pareto.json", json.dumps(self.to_dict(), indent=1) + "\n"),
            write_text(d / "pareto.md", self.to_markdown()),
            save_report_figure(self.figure(), d / "pareto.png"),
        ]
        for family, res in self.results.items():
            name = output_name(f"trials_{family}.csv", "families")
            paths.append(write_with(d / name, functools.partial(_csv, res.trials)))
        return paths


def benchmark(
    plant: Any,
    families: Sequence[str] | Mapping[str, Mapping[str, Any]],
    train: Sequence[Scenario],
    test: Sequence[Scenario],
    *,
    plant_name: str = "example_a",
    objectives: Sequence[str] = ("error_after_fault", "tv_u"),
    requirements: Mapping[str, float] | None = None,
    trials: int = 500,
    batch: int = 16,
    t_end: float = 20.0,
    dt: float = 1e-3,
    t_from: float = 1.0,
    sampler: str = "tpe",
    seed: int = 0,
    threads: int | None = None,
    tv_bounds: Sequence[float] = TV_BOUNDS,
    on_family: Callable[[BenchmarkResult], object] | None = None,
) -> BenchmarkResult:
    """Search every family alike and report the fronts on held-out scenarios.

    Parameters
    ----------
    plant : object
        The plant without a fault.
    families : sequence of str or mapping of str to mapping
        Family names of :data:`FAMILIES` (their templates from :func:`family_template`),
        or per name the template to search (a user plant's configurations).
    train : sequence of Scenario
        The training scenarios, the same for every family.
    test : sequence of Scenario
        The held-out scenarios, none equal to a training one.
    plant_name : str, optional
        The built-in plant the family names take their gains from.
    objectives : sequence of str, optional
        The objectives; ``error_after_fault`` and ``tv_u`` are required.
    requirements : mapping of str to float, optional
        Limits as constraints, as for :func:`fxtc.tune.tune`.
    trials : int, optional
        The budget of every family.
    batch : int, optional
        Configurations per :func:`fxtc.simulate_many` call.
    t_end, dt, t_from : float, optional
        Horizon, sampling period and start of the input windows [s].
    sampler : {"tpe", "nsga2", "random"}, optional
        The Optuna sampler of every family.
    seed : int, optional
        The sampler's seed, the same for every family.
    threads : int, optional
        Threads of the closed loops.
    tv_bounds : sequence of float, optional
        The summary's bounds on ``tv_u`` (see :meth:`BenchmarkResult.best`).
    on_family : callable, optional
        Called with the result so far after each family (to write partial files).

    Returns
    -------
    BenchmarkResult
        The fronts and the summary.

    Raises
    ------
    ConfigError
        For an unknown or repeated family, a bad budget, batch, sampler, seed, objective,
        requirement or bound, no scenarios, or a held-out scenario equal to a training
        one; everything is checked before the first search.
    """
    names = _check_families(families)
    reqs = dict(requirements or {})
    _check_search(trials, batch, sampler, seed, objectives, reqs)
    _check_scenarios(train, test)
    bounds = _check_bounds(tv_bounds)
    templates = (
        {n: dict(families[n]) for n in names}
        if isinstance(families, Mapping)
        else {n: family_template(n, plant_name) for n in names}
    )
    setup = {
        "plant": plant_name if not isinstance(families, Mapping) else type(plant).__name__,
        "trials": trials,
        "batch": batch,
        "sampler": sampler,
        "seed": seed,
        "objectives": list(objectives),
        "requirements": reqs,
        "t_end": t_end,
        "dt": dt,
        "t_from": t_from,
        "start_at_template": True,
        "n_train": len(train),
        "n_test": len(test),
    }
    result = BenchmarkResult({}, list(train), list(test), bounds, setup)
    start = time.perf_counter()
    for name in names:
        result.results[name] = tune(
            plant,
            templates[name],
            list(train),
            test=list(test),
            objectives=objectives,
            requirements=reqs,
            trials=trials,
            batch=batch,
            t_end=t_end,
            dt=dt,
            t_from=t_from,
            sampler=sampler,
            seed=seed,
            threads=threads,
            start_at_template=True,
        )
        result.setup["wall_time"] = time.perf_counter() - start
        if on_family is not None:
            on_family(result)
    return result
