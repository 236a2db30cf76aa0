"""One simulated trial: a strategy learns from the simulated human, then its policy is evaluated.

Used by the ``afs-study demo`` command, the simulated experiments and the end-to-end tests.
"""

from __future__ import annotations

import time
from collections import Counter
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
    counts: Counter[str] = Counter()
    for record in (learner.history if learner else []):
        counts[record["format"]] += len(record["states"])
    return TrialResult(
        method=method, evaluation=evaluation, learner=learner,
        queries_per_format={f: counts.get(f, 0) for f in preferences.formats},
        iterations=len(learner.history) if learner else 0,
        budget_used=learner.budget_used if learner else 0.0,
        wall_time=time.perf_counter() - start)
