"""One learning run serves every budget: a checkpoint equals a separate run with that budget."""

from __future__ import annotations

import pytest

from app.afs.domains import load_domain
from app.afs.learner import LearnerConfig
from app.afs.nse_model import ModelCache
from app.afs.preferences import KINOVA_PREFERENCES, SIMULATION_PREFERENCES
from app.afs.simulation import run_budgets, run_trial
from app.afs.strategies import StrategyOptions

BUDGETS = (30.0, 65.0, 120.0)


def _row(result):
    return {k: v for k, v in result.to_row().items() if k != "wall_time"}


@pytest.mark.parametrize(("domain", "method", "stopping"), [
    ("vase", "afs", "budget"), ("push", "afs_random_states", "budget"),
    ("delivery", "ri", "budget"), ("delivery", "afs", "kld"), ("navigation", "naive", "budget"),
    ("vase_unavoidable", "cost_sensitive", "budget")])
def test_each_budget_checkpoint_equals_a_separate_run_with_that_budget(domain, method,
                                                                       stopping):
    mdp = load_domain(domain)
    prefs = KINOVA_PREFERENCES if domain == "delivery" else SIMULATION_PREFERENCES
    maps = [load_domain(domain, "test1")] if domain != "delivery" else [mdp]
    config = LearnerConfig(stopping=stopping, delta=0.5)
    options = StrategyOptions(n_clusters=2)
    checkpoints = run_budgets(method, mdp, prefs, BUDGETS, config, options, seed=5,
                              n_episodes=20, evaluate_on=[*maps, mdp], model_cache=ModelCache())
    assert [r.budget for r in checkpoints] == list(BUDGETS)
    for budget, checkpoint in zip(BUDGETS, checkpoints, strict=True):
        alone = run_trial(method, mdp, prefs, LearnerConfig(budget=budget, stopping=stopping,
                                                            delta=0.5), options, seed=5,
                          n_episodes=20, evaluate_on=maps[0])
        assert _row(checkpoint) == _row(alone)
        if alone.learner is not None:
            assert checkpoint.stop_reason == alone.learner.stop_reason
            assert checkpoint.budget_used == alone.learner.budget_used
        assert checkpoint.evaluations[maps[0].instance] == alone.evaluation


def test_budgets_must_be_positive(tiny_vase):
    with pytest.raises(ValueError, match="positive"):
        run_budgets("afs", tiny_vase, SIMULATION_PREFERENCES, [10, 0])
