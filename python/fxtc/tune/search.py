"""The search: Optuna proposes configurations, :func:`evaluate` scores them in batches.

Per configuration, each objective and requirement is aggregated over the training
scenarios by its worst case (``max``, ``min`` for ``margin``): a configuration meets a
requirement only if every scenario meets it. The constraints given to the sampler are, each
``<= 0`` when met: ``failed`` runs, ``-margin`` (every state and barrier margin ``> 0``)
and ``value - limit`` per requirement. The front is Optuna's best trials (non-dominated
among the feasible ones); each front point is then run on the held-out scenarios and
reported with bootstrap 95 % intervals of the mean over those scenarios
(:func:`scipy.stats.bootstrap`).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from fxtc._checks import integer
from fxtc.errors import ConfigError
from fxtc.tune.knobs import Knob, default_knobs
from fxtc.tune.result import TuneResult, front_entry
from fxtc.tune.scenarios import METRICS, Scenario, evaluate

__all__ = ["OBJECTIVES", "SAMPLERS", "tune"]

FloatArray = npt.NDArray[np.float64]

#: Metrics that may be objectives or requirements (all minimised but ``margin``).
OBJECTIVES = tuple(m for m in METRICS if m != "failed")
#: Optuna samplers by name.
SAMPLERS = ("tpe", "nsga2", "random")


def _worst(name: str, values: FloatArray) -> FloatArray:
    out: FloatArray = values.min(axis=1) if name == "margin" else values.max(axis=1)
    return out


def _sampler(name: str, seed: int) -> Any:
    import optuna

    if name == "tpe":
        return optuna.samplers.TPESampler(seed=seed, multivariate=True)
    if name == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed)
    return optuna.samplers.RandomSampler(seed=seed)


def _overrides(
    template: Mapping[str, Any], knobs: Sequence[Knob], params: Sequence[Mapping[str, float]]
) -> dict[str, FloatArray]:
    out: dict[str, FloatArray] = {}
    P = len(params)
    for knob in knobs:
        if knob.field not in out:
            base = template.get(knob.field)
            if base is None:
                raise ConfigError(f"knobs.{knob.name}: the configuration has no {knob.field}")
            if knob.index is None:
                out[knob.field] = np.full(P, float(base), dtype=np.float64)
            else:
                out[knob.field] = np.tile(np.asarray(base, dtype=np.float64), (P, 1))
        col = np.asarray([p[knob.name] for p in params], dtype=np.float64)
        if knob.index is None:
            out[knob.field][:] = col
        else:
            out[knob.field][:, knob.index] = col
    return out


def _template_params(template: Mapping[str, Any], knobs: Sequence[Knob]) -> dict[str, float]:
    """Return the template's values of the knobs that lie inside their ranges."""
    out = {}
    for knob in knobs:
        base = template.get(knob.field)
        if base is None:
            continue
        v = float(base if knob.index is None else base[knob.index])
        if knob.low <= v <= knob.high:
            out[knob.name] = v
    return out


def _check_names(names: Sequence[str], what: str) -> None:
    for name in names:
        if name not in OBJECTIVES:
            raise ConfigError(f"{what}: expected one of {OBJECTIVES}, got {name!r}"[:190])


def tune(
    plant: Any,
    template: Mapping[str, Any],
    train: Sequence[Scenario],
    *,
    test: Sequence[Scenario] = (),
    knobs: Sequence[Knob] | None = None,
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
    compare: Mapping[str, Any] | None = None,
    start_at_template: bool = False,
) -> TuneResult:
    """Search a configuration's gains for the Pareto front of the objectives.

    Parameters
    ----------
    plant : object
        The plant without a fault (built-in or a user plant).
    template : mapping
        The configuration to tune: a law configuration or a baseline
        (``{"kind": "dsc" | "blf" | "integral", ...}``); entries not searched keep its value.
    train : sequence of Scenario
        The scenarios the search scores on.
    test : sequence of Scenario, optional
        Held-out scenarios each front point is reported on.
    knobs : sequence of Knob, optional
        What to search (default :func:`fxtc.tune.default_knobs`: every gain).
    objectives : sequence of str, optional
        Metrics to minimise (``margin`` is maximised), worst case over `train`.
    requirements : mapping of str to float, optional
        Limits ``worst value <= limit`` (``margin >= limit``), as constraints.
    trials : int, optional
        The budget: configurations evaluated.
    batch : int, optional
        Configurations per :func:`fxtc.simulate_many` call (Optuna's ask-and-tell).
    t_end, dt, t_from : float, optional
        Horizon, sampling period and start of the input windows [s].
    sampler : {"tpe", "nsga2", "random"}, optional
        The Optuna sampler (multi-objective, constraint-aware but ``random``).
    seed : int, optional
        The sampler's seed.
    threads : int, optional
        Threads of the closed loops.
    compare : mapping, optional
        A configuration reported beside the front on the same scenarios (default the
        template), so that the front can be read against a known design.
    start_at_template : bool, optional
        Make the first trial the template's own values of the knobs (those inside their
        ranges; the sampler draws the others), so that the front is never worse than the
        template where the template is feasible.

    Returns
    -------
    TuneResult
        The front, every trial and the set-up.

    Raises
    ------
    ConfigError
        For an unknown objective, requirement or sampler, or no scenarios.
    ImportError
        Without Optuna (``pip install "fxtc[tune]"``).
    """
    import optuna

    trials = integer(trials, "trials", minimum=1, maximum=10**6)
    batch = integer(batch, "batch", minimum=1, maximum=4096)
    _check_names(objectives, "objectives")
    reqs = dict(requirements or {})
    _check_names(list(reqs), "requirements")
    if sampler not in SAMPLERS:
        raise ConfigError(f"sampler: expected one of {SAMPLERS}, got {sampler!r}"[:190])
    if not objectives:
        raise ConfigError("objectives: expected at least one objective")
    if not train:
        raise ConfigError("train: expected at least one scenario")
    knob_list = list(knobs) if knobs is not None else default_knobs(template)
    directions: list[Literal["minimize", "maximize"]] = [
        "maximize" if o == "margin" else "minimize" for o in objectives
    ]
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        study = optuna.create_study(directions=directions, sampler=_sampler(sampler, seed))
        if start_at_template:
            study.enqueue_trial(_template_params(template, knob_list))
        done = 0
        while done < trials:
            asked = [study.ask() for _ in range(min(batch, trials - done))]
            params = [
                {k.name: t.suggest_float(k.name, k.low, k.high, log=k.log) for k in knob_list}
                for t in asked
            ]
            ovr = _overrides(template, knob_list, params)
            scores = evaluate(
                plant, template, ovr, train, t_end=t_end, dt=dt, t_from=t_from, threads=threads
            )
            worst = {name: _worst(name, scores[name]) for name in METRICS}
            for i, trial in enumerate(asked):
                cons = {"failed": float(worst["failed"][i]), "margin": float(-worst["margin"][i])}
                for name, limit in reqs.items():
                    v = float(worst[name][i])
                    cons[f"require_{name}"] = limit - v if name == "margin" else v - limit
                cons = {k: (c if math.isfinite(c) else 1e300) for k, c in cons.items()}
                for key, c in cons.items():
                    trial.set_constraint(key, c)
                trial.set_user_attr("constraints", list(cons.values()))
                for name in METRICS:
                    trial.set_user_attr(name, float(worst[name][i]))
                values = [float(worst[o][i]) for o in objectives]
                values = [
                    v if math.isfinite(v) else (1e300 if d == "minimize" else -1e300)
                    for v, d in zip(values, directions, strict=True)
                ]
                study.tell(trial, values)
            done += len(asked)
        best = [t for t in study.best_trials if all(c <= 0 for c in t.user_attrs["constraints"])]
    best.sort(key=lambda t: t.values[0] * (1 if directions[0] == "minimize" else -1))
    front = []
    if best:
        params = [{k.name: t.params[k.name] for k in knob_list} for t in best]
        held = None
        if test:
            ovr = _overrides(template, knob_list, params)
            held = evaluate(
                plant, template, ovr, test, t_end=t_end, dt=dt, t_from=t_from, threads=threads
            )
        for i, t in enumerate(best):
            front.append(front_entry(template, knob_list, params[i], t.user_attrs, held, i, seed))
    ref = dict(compare) if compare is not None else dict(template)
    ref_train = evaluate(plant, ref, {}, train, t_end=t_end, dt=dt, t_from=t_from, threads=threads)
    ref_test = (
        evaluate(plant, ref, {}, test, t_end=t_end, dt=dt, t_from=t_from, threads=threads)
        if test
        else None
    )
    ref_worst = {name: float(_worst(name, ref_train[name])[0]) for name in METRICS}
    return TuneResult(
        front=front,
        compare=front_entry(ref, [], {}, ref_worst, ref_test, 0, seed),
        trials=study.trials_dataframe(attrs=("number", "values", "params", "user_attrs")),
        knobs=knob_list,
        objectives=list(objectives),
        requirements=reqs,
        budget=trials,
        n_train=len(train),
        n_test=len(test),
        setup={
            "t_end": t_end,
            "dt": dt,
            "t_from": t_from,
            "sampler": sampler,
            "seed": seed,
            "batch": batch,
            "start_at_template": bool(start_at_template),
            "wall_time": time.perf_counter() - start,
        },
    )
