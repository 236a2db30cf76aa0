"""RI: Boltzmann rationality fitted by maximum likelihood, information gain, Bayes updates."""

from __future__ import annotations

import numpy as np

from app.afs.formats import get_format
from app.afs.human import SimulatedHuman
from app.afs.planning import plan
from app.afs.preferences import KINOVA_PREFERENCES
from app.afs.ri import RIFormatSelector, fit_rationality


def _calibration(mdp, fmt, n, rng, noise=0.0):
    """``n`` queries of ``fmt`` in NSE-relevant states, answered by an oracle erring w.p. noise."""
    human = SimulatedHuman(mdp, KINOVA_PREFERENCES, rng)
    policy = plan(mdp, None).policy
    risky = np.flatnonzero((mdp.true_labels > 0).any(axis=1) & ~mdp.goal)
    queries = get_format(fmt).make_queries(rng.choice(risky, n), mdp, policy, rng)
    pairs = []
    for q in queries:
        answer = human.answer(q)
        if rng.random() < noise:
            answer = {"preferred": mdp.action_names[int(rng.choice(q.options))]}
        pairs.append((q, answer))
    return pairs


def test_a_consistent_human_gets_a_higher_beta_than_a_noisy_one(delivery):
    rng = np.random.default_rng(0)
    careful = fit_rationality(delivery, _calibration(delivery, "ranking", 30, rng))
    sloppy = fit_rationality(delivery, _calibration(delivery, "ranking", 30, rng, noise=0.5))
    assert careful["ranking"] > 2 * sloppy["ranking"]


def test_formats_without_calibration_get_the_default(delivery):
    betas = fit_rationality(delivery, [], formats=("approval", "dam"), default=1.5)
    assert betas == {"approval": 1.5, "dam": 1.5}


def test_posterior_moves_towards_the_truth_and_information_gain_is_positive(delivery):
    rng = np.random.default_rng(1)
    selector = RIFormatSelector(betas={"dam": 3.0}, n_hypotheses=64)
    selector.setup(delivery, KINOVA_PREFERENCES)
    pairs = _calibration(delivery, "dam", 20, rng)
    queries = [q for q, _ in pairs]
    assert selector.expected_information_gain(queries, rng) > 0
    # Plant the true penalty function as hypothesis 1: it must end up the most probable.
    truth = np.zeros(selector.hypotheses_.shape[1], dtype=int)
    truth[selector.row_of_.ravel()] = delivery.true_labels.ravel()
    selector.hypotheses_[1] = truth
    selector.update(queries, [a for _, a in pairs], delivery)
    assert int(np.argmax(selector.log_weights_)) == 1


def test_selector_state_round_trips(delivery):
    selector = RIFormatSelector(n_hypotheses=16)
    selector.setup(delivery, KINOVA_PREFERENCES)
    selector.log_weights_[3] = 2.0
    twin = RIFormatSelector(**selector.params())
    twin.setup(delivery, KINOVA_PREFERENCES)
    twin.set_state(selector.get_state())
    np.testing.assert_array_equal(twin.log_weights_, selector.log_weights_)
    np.testing.assert_array_equal(twin.hypotheses_, selector.hypotheses_)
