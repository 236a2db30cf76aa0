"""One simulated trial: a strategy learns from the simulated human, then its policy is evaluated.

Used by the ``afs-study demo`` command, the simulated experiments and the end-to-end tests.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from app.afs.domains.base import TabularMDP
from app.afs.formats import get_format
from app.afs.human import SimulatedHuman
from app.afs.labels import PENALTY
from app.afs.learner import Learner, LearnerConfig
from app.afs.nse_model import ModelCache
from app.afs.planning import PolicyEvaluation, evaluate_policy, plan
from app.afs.preferences import PreferenceModel
from app.afs.ri import fit_rationality
from app.afs.strategies import (
    REFERENCE_AGENTS,
    StrategyOptions,
    make_learner,
    reference_labels,
)


@dataclass
class TrialResult:
    """What one trial learned and how its policy performs on the true NSEs."""

    method: str
    evaluation: PolicyEvaluation
    learner: Learner | None = None
    queries_per_format: dict[str, int] = field(default_factory=dict)
    iterations: int = 0
    budget_used: float = 0.0
    wall_time: float = 0.0
    #: Every evaluated map by instance name (``evaluation`` is the first); set by ``run_budgets``.
    evaluations: dict[str, PolicyEvaluation] = field(default_factory=dict)
    budget: float | None = None
    stop_reason: str | None = None

    def to_row(self) -> dict[str, Any]:
        return {"method": self.method, **self.evaluation.to_dict(),
                "iterations": self.iterations, "budget_used": self.budget_used,
                "wall_time": self.wall_time,
                **{f"queries_{f}": n for f, n in sorted(self.queries_per_format.items())}}


def calibration_answers(mdp: TabularMDP, human: SimulatedHuman, formats: tuple[str, ...],
                        n_per_format: int, rng: np.random.Generator) -> list:
    """A training phase: ``n_per_format`` random queries per format, all answered."""
    policy = plan(mdp, np.zeros((mdp.n_states, mdp.n_actions))).policy
    states = np.flatnonzero(~mdp.goal)
    pairs = []
    for fmt in formats:
        chosen = rng.choice(states, size=min(n_per_format, len(states)), replace=False)
        for query in get_format(fmt).make_queries(chosen, mdp, policy, rng):
            pairs.append((query, human.answer(query)))
    return pairs


def run_learner(learner: Learner, human: SimulatedHuman) -> Learner:
    """Alg. 2's loop: propose, ask the human, observe, until the budget or delta stops it."""
    while not learner.done:
        batch = learner.propose()
        learner.observe(human.respond(batch.queries))
    return learner


def run_trial(method: str, mdp: TabularMDP, preferences: PreferenceModel,
              config: LearnerConfig = LearnerConfig(),
              options: StrategyOptions = StrategyOptions(), seed: int = 0,
              n_episodes: int = 100, evaluate_on: TabularMDP | None = None,
              model_cache: ModelCache | None = None) -> TrialResult:
    """Learn with ``method`` on ``mdp`` and evaluate the learned policy on ``evaluate_on``.

    ``evaluate_on`` defaults to ``mdp``; pass a test map to measure generalisation (the learned
    classifier labels the test map's (s, a) from their features). Trials on one domain may share
    a ``model_cache``: it only saves time, never changes a result.
    """
    start = time.perf_counter()
    human_seed, calib_seed, eval_seed = np.random.SeedSequence(seed).spawn(3)
    target = evaluate_on or mdp
    learner = None
    if method in REFERENCE_AGENTS:
        labels = reference_labels(method, target)
    else:
        human = SimulatedHuman(mdp, preferences, np.random.default_rng(human_seed))
        if method == "ri":
            calib = calibration_answers(mdp, human, preferences.formats, 4,
                                        np.random.default_rng(calib_seed))
            options = replace(options, betas=fit_rationality(mdp, calib, preferences.formats))
        learner = run_learner(make_learner(method, mdp, preferences,
                                           replace(config, seed=seed), options, model_cache),
                              human)
        labels = learner.predict_labels(target)
    policy = plan(target, PENALTY[labels], theta1=config.theta1, theta2=config.theta2).policy
    evaluation = evaluate_policy(target, policy, np.random.default_rng(eval_seed), n_episodes)
    return TrialResult(
        method=method, evaluation=evaluation, learner=learner,
        queries_per_format=_queries_per_format(learner.history if learner else [],
                                               preferences.formats),
        iterations=len(learner.history) if learner else 0,
        budget_used=learner.budget_used if learner else 0.0,
        wall_time=time.perf_counter() - start)


def _queries_per_format(history: Sequence[Mapping[str, Any]],
                        formats: Sequence[str]) -> dict[str, int]:
    """Queries asked in each format (one per critical state of a round), answered or not."""
    counts: Counter[str] = Counter()
    for record in history:
        counts[record["format"]] += len(record["states"])
    return {f: counts.get(f, 0) for f in formats}


def run_budgets(method: str, mdp: TabularMDP, preferences: PreferenceModel,
                budgets: Sequence[float], config: LearnerConfig = LearnerConfig(),
                options: StrategyOptions = StrategyOptions(), seed: int = 0,
                n_episodes: int = 100, evaluate_on: Sequence[TabularMDP] = (),
                model_cache: ModelCache | None = None,
                plan_cache: dict[Any, Any] | None = None) -> list[TrialResult]:
    """``run_trial`` for several budgets at once: one learning run, evaluated at each budget.

    Neither Eq. 4 nor Alg. 1 reads the budget, so a run with budget B goes through exactly the
    states of the runs with smaller budgets and the same seed; a run with budget b stops at the
    first iteration after which its remaining budget b - sum C(f*) is <= 0 (Alg. 2 l.3), or
    earlier, when the KLD rule or the iteration limit stops it (neither depends on b). So one
    run with the largest budget is enough: at each budget's stopping point the learned labels
    are evaluated, and the result equals what ``run_trial`` with ``config.budget = b`` and
    ``evaluate_on`` the first map gives (``tests/experiments`` checks it). Every budget and map
    is evaluated with the same rollout seed (common random numbers).

    Parameters
    ----------
    budgets : sequence of float
        Positive budgets; ``config.budget`` is ignored.
    evaluate_on : sequence of TabularMDP
        Maps to evaluate the learned policy on; ``(mdp,)`` when empty. Each result's
        ``evaluations`` holds all of them by instance name, ``evaluation`` the first.
    model_cache : ModelCache, optional
        Shared memo of fitted NSE models (see ``run_trial``).
    plan_cache : dict, optional
        Shared memo of the policies planned for evaluation, per (map, labels); trials may share
        it (planning is deterministic, so it only saves time).

    Returns
    -------
    list of TrialResult
        One per budget, in the order of ``budgets``; ``learner`` is the learner after the
        largest budget (the same object in every result).
    """
    budgets = [float(b) for b in budgets]
    if not budgets or min(budgets) <= 0:
        raise ValueError(f"budgets must be positive, got {budgets}")
    start = time.perf_counter()
    human_seed, calib_seed, eval_seed = np.random.SeedSequence(seed).spawn(3)
    targets = tuple(evaluate_on) or (mdp,)
    evaluate = _Evaluator(targets, config, eval_seed, n_episodes,
                          {} if plan_cache is None else plan_cache)
    if method in REFERENCE_AGENTS:
        evaluations = evaluate(lambda target: reference_labels(method, target))
        return [TrialResult(method=method, evaluation=evaluations[targets[0].instance],
                            evaluations=evaluations, wall_time=time.perf_counter() - start,
                            budget=b, queries_per_format={f: 0 for f in preferences.formats})
                for b in budgets]
    human = SimulatedHuman(mdp, preferences, np.random.default_rng(human_seed))
    if method == "ri":
        calib = calibration_answers(mdp, human, preferences.formats, 4,
                                    np.random.default_rng(calib_seed))
        options = replace(options, betas=fit_rationality(mdp, calib, preferences.formats))
    learner = make_learner(method, mdp, preferences,
                           replace(config, budget=max(budgets), seed=seed), options, model_cache)
    remaining = list(budgets)  # what a learner with each budget would have left (Alg. 2 l.13)
    results: list[TrialResult | None] = [None] * len(budgets)
    while True:
        for i, b in enumerate(budgets):
            if results[i] is None and (remaining[i] <= 0 or learner.done):
                reason = "budget" if remaining[i] <= 0 else learner.stop_reason
                evaluations = evaluate(learner.predict_labels)
                results[i] = TrialResult(
                    method=method, evaluation=evaluations[targets[0].instance],
                    evaluations=evaluations, learner=learner, budget=b, stop_reason=reason,
                    queries_per_format=_queries_per_format(learner.history,
                                                           preferences.formats),
                    iterations=len(learner.history), budget_used=b - remaining[i],
                    wall_time=time.perf_counter() - start)
        if learner.done:
            return [r for r in results if r is not None]
        batch = learner.propose()
        learner.observe(human.respond(batch.queries))
        cost = float(preferences.cost[batch.format])
        remaining = [r - cost for r in remaining]


class _Evaluator:
    """Plans for a label table on each map and scores the policy with the trial's rollouts.

    Policies are memoised in ``plans`` by (map, labels, theta), which may outlive the trial
    (the map is stored with its policy, so its ``id`` stays unique); scores within the trial.
    """

    def __init__(self, targets: Sequence[TabularMDP], config: LearnerConfig,
                 eval_seed: np.random.SeedSequence, n_episodes: int,
                 plans: dict[Any, Any]) -> None:
        self.targets, self.config = targets, config
        self.eval_seed, self.n_episodes = eval_seed, n_episodes
        self._plans = plans
        self._scores: dict[tuple[int, bytes], PolicyEvaluation] = {}

    def __call__(self, labels_of: Callable[[TabularMDP], np.ndarray]
                 ) -> dict[str, PolicyEvaluation]:
        theta = (self.config.theta1, self.config.theta2)
        out = {}
        for target in self.targets:
            labels = np.ascontiguousarray(labels_of(target))
            key = (id(target), labels.tobytes(), theta)
            if key not in self._plans:
                policy = plan(target, PENALTY[labels], theta1=theta[0], theta2=theta[1]).policy
                self._plans[key] = (target, policy)
            policy = self._plans[key][1]
            score_key = (id(target), policy.tobytes())
            if score_key not in self._scores:
                self._scores[score_key] = evaluate_policy(
                    target, policy, np.random.default_rng(self.eval_seed), self.n_episodes)
            out[target.instance] = self._scores[score_key]
        return out
