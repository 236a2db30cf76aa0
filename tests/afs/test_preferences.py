"""Varied simulated participants: D drawn from the stated distribution, from a seed."""

from __future__ import annotations

import numpy as np

from app.afs.domains import load_domain
from app.afs.learner import LearnerConfig
from app.afs.preferences import COST_RANGE, PSI_RANGE, SIMULATION_PREFERENCES, draw_preferences
from app.afs.simulation import run_budgets
from app.afs.strategies import make_learner

FORMATS = SIMULATION_PREFERENCES.formats


def test_a_drawn_participant_is_a_function_of_the_seed_within_the_stated_ranges() -> None:
    models = [draw_preferences(seed, FORMATS) for seed in range(200)]
    assert draw_preferences(7, FORMATS) == models[7]
    assert models[7] != models[8]
    psi = np.array([[m.psi[f] for f in FORMATS] for m in models])
    cost = np.array([[m.cost[f] for f in FORMATS] for m in models])
    assert PSI_RANGE[0] <= psi.min() and psi.max() <= PSI_RANGE[1]
    assert COST_RANGE[0] <= cost.min() and cost.max() <= COST_RANGE[1]
    # uniform: means near the middle, and some participants rarely correct / find ranking dear
    assert abs(psi.mean() - sum(PSI_RANGE) / 2) < 0.03
    assert abs(cost.mean() - sum(COST_RANGE) / 2) < 0.4
    assert (psi[:, FORMATS.index("correction")] <= 0.3).any()
    assert (cost[:, FORMATS.index("ranking")] >= 9).any()
    assert np.all(np.round(psi * 20) == psi * 20) and np.all(np.round(cost * 2) == cost * 2)


def test_random_format_baseline_asks_in_every_format_and_correction_only_in_one() -> None:
    mdp = load_domain("vase")
    asked = {}
    for name in ("random_format", "correction_only"):
        learner = make_learner(name, mdp, SIMULATION_PREFERENCES, LearnerConfig(budget=150))
        formats = set()
        while not learner.done:
            formats.add(learner.propose().format)
            learner.observe(None)
        asked[name] = formats
    assert asked["correction_only"] == {"correction"}
    assert len(asked["random_format"]) >= 4


def test_effort_sums_the_participants_cost_over_answered_rounds_only() -> None:
    mdp = load_domain("vase")
    prefs = draw_preferences(3, FORMATS)
    (result,) = run_budgets("afs", mdp, prefs, [120.0], LearnerConfig(), seed=3, n_episodes=5)
    history = result.learner.history
    answered = sum(prefs.cost[r["format"]] for r in history if r["n_answered"])
    assert result.effort == answered
    assert 0 < result.effort < result.budget_used  # some rounds went unanswered (psi < 1)
