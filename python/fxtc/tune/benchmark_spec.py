"""``fxtc benchmark SPEC.toml``: the benchmark of :mod:`fxtc.tune.benchmark` from a file.

``fxtc benchmark SPEC.toml --out DIR`` reads the file (:func:`load_benchmark`, the
format below; unknown keys are refused) and writes ``pareto.json``, ``pareto.md``,
``pareto.png`` and ``trials_<family>.csv`` into ``DIR``, after every family (a run cut short
leaves the families done so far)::

    [plant]
    name = "example_a"            # the built-in plant whose gains the families start from
    [benchmark]
    families = ["paper", "compensated", "dsc", "blf", "integral"]   # default: all
    tv_bounds = [2.0, 20.0, 200.0]   # the summary's bounds on tv_u [1/s]
    [search]                      # as fxtc tune's, without knobs (every family's full set)
    trials = 500
    batch = 25
    sampler = "tpe"
    seed = 0
    objectives = ["error_after_fault", "tv_u"]
    requirements = { peak_u = 30.0 }
    [scenarios]                   # as fxtc tune's (test_seed defaults to seed + 1)
    train = 20
    test = 20
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from fxtc.errors import ConfigError
from fxtc.tune.benchmark import FAMILIES, LAW_FAMILIES, BenchmarkResult, benchmark
from fxtc.tune.spec import _plant, scenario_sets

__all__ = ["add_subparser", "load_benchmark", "run"]

_TABLES = {
    "plant": {"name"},
    "benchmark": {"families", "tv_bounds"},
    "search": {"trials", "batch", "sampler", "seed", "objectives", "requirements"},
    "scenarios": {"train", "test", "seed", "test_seed", "x0", "T0", "t_end", "dt"},
}


def _table(doc: Mapping[str, Any], name: str) -> dict[str, Any]:
    value = doc.get(name, {})
    if not isinstance(value, Mapping):
        raise ConfigError(f"{name}: expected a table, got {type(value).__name__}")
    extra = sorted(set(value) - _TABLES[name])
    if extra:
        hint = " (the benchmark searches every family's full knob set)"
        raise ConfigError(
            f"{name}.{extra[0]}: unknown key (expected one of {sorted(_TABLES[name])})"
            + (hint if extra[0] == "knobs" else "")
        )
    return dict(value)


def load_benchmark(path: str | Path) -> dict[str, Any]:
    """Read a benchmark file into the arguments of :func:`benchmark`.

    Parameters
    ----------
    path : str or pathlib.Path
        The TOML file (the format is this module's docstring).

    Returns
    -------
    dict
        ``plant``, ``families``, ``train``, ``test`` and the keyword arguments.

    Raises
    ------
    ConfigError
        For an unknown table or key, or a bad value, naming it (before any search).
    """
    try:
        doc = tomllib.loads(Path(path).read_text(encoding="utf-8-sig"))
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: not TOML: {err}"[:190]) from None
    extra = sorted(set(doc) - set(_TABLES))
    if extra:
        raise ConfigError(f"{extra[0]}: unknown table (expected one of {sorted(_TABLES)})")
    plant, name = _plant(_table(doc, "plant"), False)
    bench = _table(doc, "benchmark")
    fams = bench.get("families", list(FAMILIES))
    if not isinstance(fams, list):
        raise ConfigError(f"benchmark.families: expected a list of names, got {fams!r}"[:190])
    for i, f in enumerate(fams):
        if f not in FAMILIES:
            raise ConfigError(f"benchmark.families[{i}] = {f!r}: expected one of {FAMILIES}"[:190])
        if f not in LAW_FAMILIES and name != "example_a":
            raise ConfigError(
                f"benchmark.families[{i}] = {f!r}: has gains for example_a only"[:190]
            )
    search = _table(doc, "search")
    sets = scenario_sets(_table(doc, "scenarios"), name)
    kwargs: dict[str, Any] = dict(search)
    if "tv_bounds" in bench:
        kwargs["tv_bounds"] = bench["tv_bounds"]
    return {
        "plant": plant,
        "families": fams,
        "plant_name": name,
        **sets,
        **kwargs,
    }


def add_subparser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``benchmark`` command to an :mod:`argparse` sub-parser set.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The object returned by ``parser.add_subparsers()``.

    Returns
    -------
    argparse.ArgumentParser
        The new sub-parser.
    """
    p: argparse.ArgumentParser = subparsers.add_parser(
        "benchmark",
        help="search every controller family alike (Optuna): writes pareto.json/.md/.png",
        description="Search every family over its full knob set with one budget, sampler "
        "and scenario set; report the fronts on held-out scenarios.",
    )
    p.add_argument("spec", help="the benchmark file (TOML)")
    p.add_argument("--out", default="out/benchmark", help="output directory")
    p.add_argument("--trials", type=int, default=None, help="override search.trials")
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``fxtc benchmark``.

    Parameters
    ----------
    args : argparse.Namespace
        ``spec``, ``out`` and ``trials``.

    Returns
    -------
    int
        0 when every family has a front, 1 when one has no configuration meeting the
        requirements.
    """
    kwargs = load_benchmark(args.spec)
    if args.trials is not None:
        kwargs["trials"] = args.trials
    out = Path(args.out)

    def progress(res: BenchmarkResult) -> None:
        last = next(reversed(res.results))
        res.write(out)
        print(
            f"fxtc: {last}: {len(res.results[last].front)} front points, "
            f"{res.setup['wall_time']:.0f} s so far",
            file=sys.stderr,
        )

    result = benchmark(**kwargs, on_family=progress)
    text = result.to_markdown()
    print(text[: text.find("\n## ", text.find("## Summary"))], end="\n")
    print(f"fxtc: wrote {out / 'pareto.json'}, pareto.md, pareto.png", file=sys.stderr)
    return 0 if all(r.front for r in result.results.values()) else 1
