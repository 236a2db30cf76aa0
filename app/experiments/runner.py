"""Running an experiment: trials grouped into joblib tasks, one NSE model cache per task.

A task is (domain, a chunk of trials): it runs every (method, setting) of the spec on those
trials with one ``ModelCache``, created inside the task, so that identical training sets are
fitted once (the cache never changes a result). Each learning run serves every budget
(``app.afs.simulation.run_budgets``). Results do not depend on how trials are chunked or on
the number of jobs: every trial's seed comes from (seed, domain, trial) alone.

Tasks go through ``joblib.Parallel``; to use a Dask or Ray cluster, wrap the call in joblib's
``parallel_config(backend="dask")`` (or ``"ray"``, after ``ray.util.joblib.register_ray()``), see
the README.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from joblib import Parallel, delayed
from joblib.parallel import get_active_backend
from tqdm.auto import tqdm

from app.afs.domains import load_domain
from app.afs.formats import FORMAT_NAMES
from app.afs.nse_model import ModelCache
from app.afs.planning import PolicyEvaluation
from app.afs.simulation import TrialResult, run_budgets
from app.experiments.spec import ExperimentSpec

#: Columns of results.csv that are measured times (they differ between identical runs).
TIME_COLUMNS = ("wall_time",)
#: Relative cost of a trial per domain, to start the longest tasks first.
_DOMAIN_WEIGHT = {"delivery": 4.0, "push": 1.5}
#: The run whose format utilities are traced for the plot: (method, variant, trial).
TRACED_RUN = ("afs", "main", 0)
_METRICS = ("penalty", "mild", "severe", "cost", "goal_rate")


@dataclass(frozen=True)
class Task:
    """One joblib task: every run of the spec on some trials of one domain."""

    spec: ExperimentSpec
    domain: str
    trials: tuple[int, ...]

    @property
    def weight(self) -> float:
        return _DOMAIN_WEIGHT.get(self.domain, 1.0) * len(self.trials)

    @property
    def n_runs(self) -> int:
        return len(self.trials) * len(self.spec.runs())


@dataclass
class TaskOutput:
    rows: list[dict[str, Any]]
    traces: list[dict[str, Any]]
    cache_hits: int = 0
    cache_misses: int = 0
    seconds: float = 0.0


@dataclass
class ExperimentOutput:
    """Everything a run produced, before it is written."""

    rows: list[dict[str, Any]]
    traces: list[dict[str, Any]]
    wall_time: float
    stats: dict[str, Any] = field(default_factory=dict)


def make_tasks(spec: ExperimentSpec) -> list[Task]:
    """The tasks, longest first (joblib starts them in this order)."""
    per_task = spec.trials_per_task or _default_trials_per_task(spec)
    tasks = [Task(spec, d, tuple(range(start, min(start + per_task, spec.trials))))
             for d in spec.domains for start in range(0, spec.trials, per_task)]
    return sorted(tasks, key=lambda t: -t.weight)


def _default_trials_per_task(spec: ExperimentSpec) -> int:
    """About eight tasks per worker for balance, at most 25 trials per shared cache."""
    workers = max(1, spec.jobs if spec.jobs > 0 else 8)
    chunks = max(1, math.ceil(8 * workers / len(spec.domains)))
    return max(1, min(25, math.ceil(spec.trials / chunks)))


def run_experiment(spec: ExperimentSpec, progress: bool = True) -> ExperimentOutput:
    """Run every task of ``spec`` through joblib; rows come back in a fixed order."""
    start = time.perf_counter()
    tasks = make_tasks(spec)
    outputs: list[TaskOutput] = []
    with tqdm(total=sum(t.n_runs for t in tasks), unit="trial", disable=not progress,
              desc="simulate", dynamic_ncols=True) as bar:
        for output, task in _parallel(tasks, spec.jobs):
            outputs.append(output)
            bar.update(task.n_runs)
    rows = sorted((r for o in outputs for r in o.rows), key=_row_order(spec))
    traces = sorted((t for o in outputs for t in o.traces),
                    key=lambda t: (spec.domains.index(t["domain"]), t["iteration"]))
    stats = {"tasks": len(tasks), "task_seconds": round(sum(o.seconds for o in outputs), 3),
             "model_cache_hits": sum(o.cache_hits for o in outputs),
             "model_cache_misses": sum(o.cache_misses for o in outputs)}
    return ExperimentOutput(rows, traces, time.perf_counter() - start, stats)


def _parallel(tasks: list[Task], jobs: int) -> Iterable[tuple[TaskOutput, Task]]:
    """(output, task) as tasks finish; in-process when ``jobs == 1``.

    Runs on joblib's active backend (loky by default, or what ``parallel_config`` selects);
    backends that cannot return results as they come (e.g. Ray's) return them all at the end.
    """
    if jobs == 1:
        return ((run_task(t), t) for t in tasks)
    backend, _ = get_active_backend()
    return_as = "generator_unordered" if backend.supports_return_generator else "list"
    parallel = Parallel(n_jobs=jobs, return_as=return_as)
    return parallel(delayed(_run_task_pair)(t) for t in tasks)


def _run_task_pair(task: Task) -> tuple[TaskOutput, Task]:
    return run_task(task), task


def run_task(task: Task) -> TaskOutput:
    """Every (method, setting) of the spec on the task's trials, sharing one model cache."""
    start = time.perf_counter()
    spec, domain = task.spec, task.domain
    mdp = load_domain(domain)
    report_maps = spec.evaluation_maps(domain)
    maps = [load_domain(domain, i) for i in dict.fromkeys((*report_maps, "train"))]
    cache = ModelCache(maxsize=4096)
    plans: dict = {}  # policies planned for evaluation, shared by the task's trials
    main = spec.main
    rows, traces = [], []
    for trial in task.trials:
        seed = spec.trial_seed(domain, trial)
        preferences = spec.preferences_for(domain, seed)
        for method, setting in spec.runs():
            config = setting.learner_config(max(spec.budgets), spec.delta, seed)
            results = run_budgets(method, mdp, preferences, spec.budgets, config,
                                  setting.options(), seed=seed, n_episodes=spec.episodes,
                                  evaluate_on=maps, model_cache=cache, plan_cache=plans,
                                  human_spec=setting.human())
            variant = setting.label(main)
            base = {"domain": domain, "method": method, "variant": variant,
                    **setting.columns(), "delta": spec.delta, "trial": trial, "seed": seed}
            rows.extend(_row(base, r, report_maps) for r in results)
            if (method, variant, trial) == TRACED_RUN and results[-1].learner is not None:
                traces.extend(_trace(domain, results[-1]))
    info = cache.info()
    return TaskOutput(rows, traces, info.hits, info.misses, time.perf_counter() - start)


def _row(base: dict[str, Any], result: TrialResult, report_maps: tuple[str, ...]
         ) -> dict[str, Any]:
    """One results.csv row: metrics averaged over the report maps, and on the train map."""
    reported = _mean_evaluation([result.evaluations[m] for m in report_maps])
    train = result.evaluations["train"]
    queries = {f"queries_{f}": result.queries_per_format.get(f, 0) for f in FORMAT_NAMES}
    return {**base, "budget": result.budget, "eval_maps": "+".join(report_maps),
            **reported, **{f"train_{k}": _metric(train, k) for k in _METRICS},
            "queries_total": sum(queries.values()), **queries,
            "budget_used": result.budget_used, "effort": result.effort,
            "iterations": result.iterations,
            "model_fit": result.model_fit,
            "stop_reason": result.stop_reason or "", "wall_time": round(result.wall_time, 4)}


def _mean_evaluation(evaluations: list[PolicyEvaluation]) -> dict[str, float]:
    """Mean of each metric over maps (each map scored with the same number of rollouts)."""
    return {k: float(sum(_metric(e, k) for e in evaluations) / len(evaluations))
            for k in _METRICS}


def _metric(evaluation: PolicyEvaluation, name: str) -> float:
    return evaluation.goal_rate if name == "goal_rate" else getattr(evaluation, f"mean_{name}")


def _trace(domain: str, result: TrialResult) -> list[dict[str, Any]]:
    """The utility of each format at each iteration of one run (paper, Fig. format utility)."""
    assert result.learner is not None
    out = []
    for record in result.learner.history:
        for fmt, utility in record["utilities"].items():
            out.append({"domain": domain, "iteration": record["t"], "format": fmt,
                        "utility": utility, "chosen": fmt == record["format"],
                        "received": bool(record["received"]) and fmt == record["format"],
                        "n_states": len(record["states"])})
    return out


def _row_order(spec: ExperimentSpec) -> Callable[[dict[str, Any]], tuple]:
    variants = [s.label(spec.main) for s in spec.settings]
    return lambda r: (spec.domains.index(r["domain"]), variants.index(r["variant"]),
                      spec.methods.index(r["method"]), r["budget"], r["trial"])
