"""AFS with the simulated human learns to avoid NSEs far better than the Naive agent."""

from __future__ import annotations

import numpy as np
import pytest

from app.afs.learner import LearnerConfig
from app.afs.nse_model import ModelCache
from app.afs.preferences import KINOVA_PREFERENCES, SIMULATION_PREFERENCES
from app.afs.simulation import run_trial


@pytest.mark.parametrize(("domain", "prefs"), [("push", SIMULATION_PREFERENCES),
                                               ("delivery", KINOVA_PREFERENCES)])
def test_afs_penalty_is_well_below_naive(domain, prefs, request):
    mdp = request.getfixturevalue(domain)
    cache = ModelCache()
    naive = run_trial("naive", mdp, prefs).evaluation.mean_penalty
    oracle = run_trial("oracle", mdp, prefs).evaluation.mean_penalty
    afs = [run_trial("afs", mdp, prefs, LearnerConfig(budget=300), seed=seed,
                     model_cache=cache).evaluation.mean_penalty for seed in range(3)]
    assert naive > 10 and oracle == 0
    assert np.mean(afs) < 0.3 * naive


def test_generalises_to_a_test_map(push):
    from app.afs.domains import load_domain

    test_map = load_domain("push", "test1")
    naive = run_trial("naive", push, SIMULATION_PREFERENCES, evaluate_on=test_map)
    afs = run_trial("afs", push, SIMULATION_PREFERENCES, LearnerConfig(budget=300), seed=0,
                    evaluate_on=test_map)
    assert afs.evaluation.mean_penalty < 0.3 * naive.evaluation.mean_penalty
