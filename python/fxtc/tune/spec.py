"""``fxtc tune SPEC.toml``: a search described by a file, and its command.

The file's tables (unknown keys are refused, naming the key)::

    [plant]
    name = "example_a"            # or "electromechanical"; or class = "module:Class"
                                  # (a user plant, only with --allow-code)
    [controller]
    preset = "compensated"        # a law preset of the plant ("paper", "compensated"),
                                  # or family = "dsc" | "blf" | "integral" (Example A gains),
                                  # or config = "law.toml" (a configuration file, relative
                                  # to this file; the one way for a user plant)
    start = { c1 = [0.5, 1.0] }   # entries replaced before the search (a starting point);
                                  # the configuration without them is reported beside the
                                  # front as "compared"
    [search]
    trials = 500                  # the budget
    batch = 16
    sampler = "tpe"               # "tpe", "nsga2", "random"
    seed = 0
    objectives = ["error_after_fault", "tv_u"]
    requirements = { peak_u = 30.0 }
    knobs = { c1_1 = [0.4, 10.0] }   # default: every gain
    [scenarios]
    train = 20                    # drawn by fxtc.tune.sample_scenarios
    test = 20
    seed = 1
    test_seed = 2                 # the held-out set (default seed + 1, never seed)
    x0 = [0.2, -0.3]              # the nominal start (default the plant's paper start)
    T0 = [5.0, 12.0]
    t_end = 20.0
    dt = 1e-3

The command writes ``pareto.json``, ``pareto.md``, ``pareto.png`` and ``trials.csv`` into
``--out``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from fxtc import plants, presets
from fxtc.claims.controllers import default_gains
from fxtc.config import load_config
from fxtc.errors import ConfigError
from fxtc.tune.knobs import knobs_from_ranges
from fxtc.tune.scenarios import sample_scenarios
from fxtc.tune.search import tune

__all__ = ["add_subparser", "load_spec", "run", "scenario_sets"]

_TABLES = {
    "plant": {"name", "class"},
    "controller": {"preset", "family", "config", "start"},
    "search": {"trials", "batch", "sampler", "seed", "objectives", "requirements", "knobs"},
    "scenarios": {"train", "test", "seed", "test_seed", "x0", "T0", "t_end", "dt"},
}
#: Nominal starts and sampling of the built-in plants.
_PLANTS: dict[str, dict[str, Any]] = {
    "example_a": {"x0": [0.2, -0.3], "t_end": 20.0, "dt": 1e-3},
    "electromechanical": {"x0": [0.1, 0.0, 0.0], "t_end": 5.0, "dt": 1e-4},
}


def _table(doc: Mapping[str, Any], name: str) -> dict[str, Any]:
    value = doc.get(name, {})
    if not isinstance(value, Mapping):
        raise ConfigError(f"{name}: expected a table, got {type(value).__name__}")
    extra = sorted(set(value) - _TABLES[name])
    if extra:
        raise ConfigError(
            f"{name}.{extra[0]}: unknown key (expected one of {sorted(_TABLES[name])})"
        )
    return dict(value)


def _plant(table: Mapping[str, Any], allow_code: bool) -> tuple[Any, str | None]:
    if "class" in table:
        path = table["class"]
        if not allow_code:
            raise ConfigError("plant.class: names code to import; pass --allow-code to run it")
        if not isinstance(path, str) or path.count(":") != 1:
            raise ConfigError(f"plant.class: expected 'module:Class', got {path!r}"[:190])
        mod, _, attr = path.partition(":")
        return getattr(importlib.import_module(mod), attr)(), None
    name = table.get("name", "example_a")
    if name == "example_a":
        return plants.ExampleA(), name
    if name == "electromechanical":
        return plants.Electromechanical(), name
    raise ConfigError(
        f"plant.name: expected 'example_a' or 'electromechanical', got {name!r}"[:190]
    )


def _template(table: Mapping[str, Any], plant_name: str | None, here: Path) -> dict[str, Any]:
    table = {k: v for k, v in table.items() if k != "start"}
    if len(table) > 1:
        raise ConfigError(
            f"controller: expected one of preset, family, config, got {sorted(table)}"
        )
    if "config" in table:
        cfg_path = table["config"]
        if not isinstance(cfg_path, str) or not cfg_path:
            raise ConfigError(f"controller.config: expected a file name, got {cfg_path!r}"[:190])
        return load_config(here / cfg_path)
    if plant_name is None:
        raise ConfigError("controller.config: required for a user plant (plant.class)")
    if "family" in table:
        family = table["family"]
        if family not in ("dsc", "blf", "integral") or plant_name != "example_a":
            raise ConfigError(f"controller.family: {family!r} has gains for example_a only"[:190])
        cfg: dict[str, Any] = {"kind": family, **default_gains(family)}
        cfg.setdefault("kb", [0.6, 1.0])
        return cfg
    mode = table.get("preset", "compensated")
    if mode not in ("paper", "compensated"):
        raise ConfigError(
            f"controller.preset: expected 'paper' or 'compensated', got {mode!r}"[:190]
        )
    if plant_name == "electromechanical":
        return presets.electromechanical_config(mode)
    return presets.example_a_config(mode)


def _start(compare: Mapping[str, Any], start: object) -> dict[str, Any]:
    if not isinstance(start, Mapping):
        raise ConfigError(f"controller.start: expected a table, got {start!r}"[:190])
    template = dict(compare)
    for key, value in start.items():
        if key not in template or key == "kind":
            raise ConfigError(f"controller.start.{key}: not a field of this configuration"[:190])
        old = template[key]
        if isinstance(old, list) != isinstance(value, list) or (
            isinstance(old, list) and len(old) != len(value)
        ):
            raise ConfigError(f"controller.start.{key}: expected the shape of {old!r}"[:190])
        template[key] = value
    return template


def scenario_sets(sc: Mapping[str, Any], plant_name: str | None) -> dict[str, Any]:
    """Draw the training and held-out scenarios of a ``[scenarios]`` table.

    Parameters
    ----------
    sc : mapping
        The table: ``train``, ``test``, ``seed``, ``test_seed`` (default ``seed + 1``),
        ``x0``, ``T0``, ``t_end`` and ``dt``, each optional for a built-in plant.
    plant_name : str or None
        The built-in plant (its nominal start and sampling are the defaults), ``None`` for a
        user plant.

    Returns
    -------
    dict
        ``train`` and ``test`` (lists of :class:`~fxtc.tune.Scenario`), ``t_end`` and ``dt``.

    Raises
    ------
    ConfigError
        For a bad value, naming the key, or ``test_seed`` equal to ``seed`` (the held-out
        scenarios would be the training ones).
    """
    base = _PLANTS.get(plant_name or "", {})
    x0 = sc.get("x0", base.get("x0"))
    if x0 is None:
        raise ConfigError("scenarios.x0: required for a user plant")
    T0 = sc.get("T0", [5.0, 12.0])
    if not (
        isinstance(T0, list)
        and len(T0) == 2
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in T0)
        and 0.0 <= T0[0] <= T0[1]
    ):
        raise ConfigError(
            f"scenarios.T0: expected [low, high] with 0 <= low <= high, got {T0!r}"[:190]
        )
    if not (isinstance(x0, list) and x0 and all(isinstance(v, (int, float)) for v in x0)):
        raise ConfigError(f"scenarios.x0: expected a list of numbers, got {x0!r}"[:190])
    seed = sc.get("seed", 1)
    test_seed = sc.get("test_seed", seed + 1 if isinstance(seed, int) else seed)
    for key in ("train", "test", "seed", "test_seed"):
        v = {"seed": seed, "test_seed": test_seed}.get(key, sc.get(key, 20))
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 10**6:
            raise ConfigError(f"scenarios.{key}: expected an integer in [0, 1e6], got {v!r}"[:190])
    train = sample_scenarios(sc.get("train", 20), x0, seed=seed, T0=(T0[0], T0[1]))
    if test_seed == seed:
        raise ConfigError(
            f"scenarios.test_seed = {test_seed}: equals scenarios.seed; the held-out "
            "scenarios must differ from the training ones"
        )
    test = sample_scenarios(sc.get("test", 20), x0, seed=test_seed, T0=(T0[0], T0[1]))
    return {
        "train": train,
        "test": test,
        "t_end": sc.get("t_end", base.get("t_end", 20.0)),
        "dt": sc.get("dt", base.get("dt", 1e-3)),
    }


def load_spec(path: str | Path, *, allow_code: bool = False) -> dict[str, Any]:
    """Read a search file into the arguments of :func:`fxtc.tune.tune`.

    Parameters
    ----------
    path : str or pathlib.Path
        The TOML file.
    allow_code : bool, optional
        Allow ``plant.class`` to import and call code (default ``False``: refused before
        any import).

    Returns
    -------
    dict
        ``plant``, ``template``, ``train``, ``test`` and the keyword arguments of
        :func:`fxtc.tune.tune`.

    Raises
    ------
    ConfigError
        For an unknown key or a bad value, naming it.
    """
    try:
        doc = tomllib.loads(Path(path).read_text(encoding="utf-8-sig"))
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: not TOML: {err}"[:190]) from None
    extra = sorted(set(doc) - set(_TABLES))
    if extra:
        raise ConfigError(f"{extra[0]}: unknown table (expected one of {sorted(_TABLES)})")
    plant, name = _plant(_table(doc, "plant"), allow_code)
    controller = _table(doc, "controller")
    compare = _template(controller, name, Path(path).parent)
    template = _start(compare, controller.get("start", {}))
    search = _table(doc, "search")
    sc = _table(doc, "scenarios")
    sets = scenario_sets(sc, name)
    train, test = sets["train"], sets["test"]
    keys = ("trials", "batch", "sampler", "seed", "objectives", "requirements")
    kwargs: dict[str, Any] = {k: search[k] for k in keys if k in search}
    if "knobs" in search:
        kwargs["knobs"] = knobs_from_ranges(template, search["knobs"])
    kwargs["t_end"], kwargs["dt"] = sets["t_end"], sets["dt"]
    kwargs["compare"] = compare
    return {"plant": plant, "template": template, "train": train, "test": test, **kwargs}


def add_subparser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``tune`` command to an :mod:`argparse` sub-parser set.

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
        "tune",
        help="search gains from requirements (Optuna): writes pareto.json/.md/.png",
        description="Search a configuration's gains on training scenarios; report the front "
        "on held-out scenarios.",
    )
    p.add_argument("spec", help="the search file (TOML)")
    p.add_argument("--out", default="out/tune", help="output directory (default: out/tune)")
    p.add_argument("--allow-code", action="store_true", help="allow plant.class to import code")
    p.add_argument("--trials", type=int, default=None, help="override search.trials")
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``fxtc tune``.

    Parameters
    ----------
    args : argparse.Namespace
        ``spec``, ``out``, ``allow_code`` and ``trials``.

    Returns
    -------
    int
        0 when the front is not empty, 1 when no configuration met the requirements.
    """
    kwargs = load_spec(args.spec, allow_code=bool(args.allow_code))
    if args.trials is not None:
        kwargs["trials"] = args.trials
    result = tune(**kwargs)
    paths = result.write(args.out)
    print(result.to_markdown(), end="")
    print(f"fxtc: wrote {', '.join(str(p) for p in paths)}", file=sys.stderr)
    return 0 if result.front else 1
