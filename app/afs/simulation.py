"""One simulated trial: a strategy learns from the simulated human, then its policy is evaluated.

Used by the ``afs-study demo`` command, the simulated experiments and the end-to-end tests.
Every random component of a trial has its own stream of the trial's seed
(``app.afs.streams``): the learner's, the simulated human's, the calibration phase's and the
evaluation rollouts'.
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
from app.afs.nse_model import ModelCache, majority_agreement
from app.afs.planning import PolicyEvaluation, evaluate_policy, plan, primary_plan
from app.afs.preferences import PreferenceModel
from app.afs.ri import fit_rationality
from app.afs.strategies import (
    REFERENCE_AGENTS,
    StrategyOptions,
    make_learner,
    reference_labels,
)
from app.afs.streams import seed_sequence, stream

#: Calibration queries per format from which RI fits beta (the robot-arm study's training
#: phase had four sample queries per format).
N_CALIBRATION = 4


@dataclass(frozen=True)
class HumanSpec:
    """How the simulated human answers (``SimulatedHuman``'s options)."""

    temperature: float = 1.0
    ties: bool = False
    flag_least_harmful: bool = False

    def make(self, mdp: TabularMDP, preferences: PreferenceModel,
             rng: np.random.Generator) -> SimulatedHuman:
        return SimulatedHuman(mdp, preferences, rng, temperature=self.temperature,
                              ties=self.ties, flag_least_harmful=self.flag_least_harmful)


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
    #: The participant's effort: C(f) summed over the rounds they answered (Alg. 2's budget
    #: also counts the rounds nobody answered).
    effort: float = 0.0
    #: Share of the NSE model's distinct training rows it gives their majority label (NaN
    #: without a trained model: reference agents, RI, no feedback yet).
    model_fit: float = float("nan")

    def to_row(self) -> dict[str, Any]:
        return {"method": self.method, **self.evaluation.to_dict(),
                "iterations": self.iterations, "budget_used": self.budget_used,
                "wall_time": self.wall_time,
                **{f"queries_{f}": n for f, n in sorted(self.queries_per_format.items())}}


def model_fit(learner: Learner | None) -> float:
    """``majority_agreement`` of a learner's NSE model on its training rows (NaN if none)."""
    if learner is None or learner.models_reward or not learner.observed.any():
        return float("nan")
    return majority_agreement(learner.trained_model(), learner.features[learner.observed],
                              learner.p[learner.observed])


def calibration_answers(mdp: TabularMDP, human: SimulatedHuman, formats: tuple[str, ...],
                        n_per_format: int, rng: np.random.Generator,
                        actions: str = "moving") -> list:
    """A training phase: ``n_per_format`` random queries per format, all answered.

    ``actions`` is which actions the queries offer (``formats.offered_actions``).
    """
    policy = primary_plan(mdp)
    states = np.flatnonzero(~mdp.goal)
    pairs = []
    for fmt in formats:
        chosen = rng.choice(states, size=min(n_per_format, len(states)), replace=False)
        for query in get_format(fmt).make_queries(chosen, mdp, policy, rng, actions):
            pairs.append((query, human.answer(query)))
    return pairs


def _ri_options(mdp: TabularMDP, human: SimulatedHuman, preferences: PreferenceModel,
                config: LearnerConfig, options: StrategyOptions, seed: int,
                human_spec: HumanSpec) -> StrategyOptions:
    """RI's betas fitted from a calibration phase on the trial's own stream."""
    calib = calibration_answers(mdp, human, preferences.formats, N_CALIBRATION,
                                stream(seed, "calibration"), config.query_actions)
    betas = fit_rationality(mdp, calib, preferences.formats, ties=human_spec.ties)
    return replace(options, betas=betas, ranking_ties=human_spec.ties)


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
              model_cache: ModelCache | None = None,
              human_spec: HumanSpec = HumanSpec()) -> TrialResult:
    """Learn with ``method`` on ``mdp`` and evaluate the learned policy on ``evaluate_on``.

    ``evaluate_on`` defaults to ``mdp``; pass a test map to measure generalisation (the learned
    model labels the test map's (s, a) from their features). Trials on one domain may share
    a ``model_cache``: it only saves time, never changes a result. ``config.seed`` is replaced
    by ``seed``.
    """
    start = time.perf_counter()
    target = evaluate_on or mdp
    config = replace(config, seed=seed)
    learner = None
    if method in REFERENCE_AGENTS:
        penalty = PENALTY[reference_labels(method, target)]
    else:
        human = human_spec.make(mdp, preferences, stream(seed, "human"))
        if method == "ri":
            options = _ri_options(mdp, human, preferences, config, options, seed, human_spec)
        learner = run_learner(make_learner(method, mdp, preferences, config, options,
                                           model_cache), human)
        penalty = learner.predicted_penalty(target)
    policy = plan(target, penalty, theta1=config.theta1, theta2=config.theta2).policy
    evaluation = evaluate_policy(target, policy,
                                 np.random.default_rng(seed_sequence(seed, "evaluation")),
                                 n_episodes)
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
                plan_cache: dict[Any, Any] | None = None,
                human_spec: HumanSpec = HumanSpec()) -> list[TrialResult]:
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
        Shared memo of the policies planned for evaluation, per (map, penalty); trials may
        share it (planning is deterministic, so it only saves time).
    human_spec : HumanSpec
        How the simulated human answers.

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
    config = replace(config, budget=max(budgets), seed=seed)
    targets = tuple(evaluate_on) or (mdp,)
    evaluate = _Evaluator(targets, config, seed_sequence(seed, "evaluation"), n_episodes,
                          {} if plan_cache is None else plan_cache)
    if method in REFERENCE_AGENTS:
        evaluations = evaluate(lambda target: PENALTY[reference_labels(method, target)])
        return [TrialResult(method=method, evaluation=evaluations[targets[0].instance],
                            evaluations=evaluations, wall_time=time.perf_counter() - start,
                            budget=b, queries_per_format={f: 0 for f in preferences.formats})
                for b in budgets]
    human = human_spec.make(mdp, preferences, stream(seed, "human"))
    if method == "ri":
        options = _ri_options(mdp, human, preferences, config, options, seed, human_spec)
    learner = make_learner(method, mdp, preferences, config, options, model_cache)
    remaining = list(budgets)  # what a learner with each budget would have left (Alg. 2 l.13)
    effort = 0.0
    results: list[TrialResult | None] = [None] * len(budgets)
    while True:
        for i, b in enumerate(budgets):
            if results[i] is None and (remaining[i] <= 0 or learner.done):
                reason = "budget" if remaining[i] <= 0 else learner.stop_reason
                evaluations = evaluate(learner.predicted_penalty)
                results[i] = TrialResult(
                    method=method, evaluation=evaluations[targets[0].instance],
                    evaluations=evaluations, learner=learner, budget=b, stop_reason=reason,
                    queries_per_format=_queries_per_format(learner.history,
                                                           preferences.formats),
                    iterations=len(learner.history), budget_used=b - remaining[i],
                    effort=effort, wall_time=time.perf_counter() - start,
                    model_fit=model_fit(learner))
        if learner.done:
            return [r for r in results if r is not None]
        batch = learner.propose()
        record = learner.observe(human.respond(batch.queries))
        cost = float(preferences.cost[batch.format])
        remaining = [r - cost for r in remaining]
        effort += cost if record["n_answered"] else 0.0


class _Evaluator:
    """Plans for a penalty table on each map and scores the policy with the trial's rollouts.

    Policies are memoised in ``plans`` by (map, penalty, theta), which may outlive the trial
    (the map is stored with its policy, so its ``id`` stays unique); scores within the trial.
    """

    def __init__(self, targets: Sequence[TabularMDP], config: LearnerConfig,
                 eval_seed: np.random.SeedSequence, n_episodes: int,
                 plans: dict[Any, Any]) -> None:
        self.targets, self.config = targets, config
        self.eval_seed, self.n_episodes = eval_seed, n_episodes
        self._plans = plans
        self._scores: dict[tuple[int, bytes], PolicyEvaluation] = {}

    def __call__(self, penalty_of: Callable[[TabularMDP], np.ndarray]
                 ) -> dict[str, PolicyEvaluation]:
        theta = (self.config.theta1, self.config.theta2)
        out = {}
        for target in self.targets:
            penalty = np.ascontiguousarray(penalty_of(target), dtype=float)
            key = (id(target), penalty.tobytes(), theta)
            if key not in self._plans:
                policy = plan(target, penalty, theta1=theta[0], theta2=theta[1]).policy
                self._plans[key] = (target, policy)
            policy = self._plans[key][1]
            score_key = (id(target), policy.tobytes())
            if score_key not in self._scores:
                self._scores[score_key] = evaluate_policy(
                    target, policy, np.random.default_rng(self.eval_seed), self.n_episodes)
            out[target.instance] = self._scores[score_key]
        return out
