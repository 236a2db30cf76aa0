"""RI: Boltzmann rationality fitted with a prior, a posterior over linear penalties, planning."""

from __future__ import annotations

import numpy as np
import pytest

from app.afs.domains.grid import build_grid_domain
from app.afs.formats import Query, RankingAnswer, get_format
from app.afs.human import SimulatedHuman
from app.afs.learner import LearnerConfig
from app.afs.planning import evaluate_policy, plan, primary_plan
from app.afs.preferences import KINOVA_PREFERENCES, SIMULATION_PREFERENCES
from app.afs.rationality import (
    BETA_BOUNDS,
    answer_index,
    fast_logsumexp,
    fit_rationality,
    log_choice_probs,
)
from app.afs.ri import RIFormatSelector, labels_of_penalty
from app.afs.strategies import StrategyOptions, make_learner

ROOM = """\
########
#A  V  #
#  $$  #
#      #
#   G  #
########
"""


def _calibration(mdp, fmt, n, rng, noise=0.0):
    """``n`` queries of ``fmt`` in NSE-relevant states, answered by an oracle erring w.p. noise."""
    human = SimulatedHuman(mdp, KINOVA_PREFERENCES, rng)
    risky = np.flatnonzero((mdp.true_labels > 0).any(axis=1) & ~mdp.goal)
    queries = get_format(fmt).make_queries(rng.choice(risky, n), mdp, primary_plan(mdp), rng)
    pairs = []
    for q in queries:
        answer = human.answer(q)
        if rng.random() < noise:
            answer = RankingAnswer(int(rng.choice(q.options)))
        pairs.append((q, answer))
    return pairs


def test_a_consistent_human_gets_a_higher_beta_than_a_noisy_one(delivery):
    rng = np.random.default_rng(0)
    careful = fit_rationality(delivery, _calibration(delivery, "ranking", 30, rng))
    sloppy = fit_rationality(delivery, _calibration(delivery, "ranking", 30, rng, noise=0.5))
    assert careful["ranking"] > 2 * sloppy["ranking"]


def test_the_prior_keeps_beta_within_its_bounds(delivery):
    rng = np.random.default_rng(1)
    # A perfect human maximises the likelihood at beta -> infinity; the prior and the bounds
    # keep the estimate finite, and few answers leave it near the prior's median of 1.
    many = fit_rationality(delivery, _calibration(delivery, "approval", 40, rng))
    few = fit_rationality(delivery, _calibration(delivery, "approval", 2, rng))
    assert BETA_BOUNDS[0] <= few["approval"] < many["approval"] <= BETA_BOUNDS[1]
    assert 0.3 < few["approval"] < 3.0


def test_formats_without_calibration_get_the_default(delivery):
    betas = fit_rationality(delivery, [], formats=("approval", "dam"), default=1.5)
    assert betas == {"approval": 1.5, "dam": 1.5}


def test_hypotheses_are_linear_penalties_over_the_papers_features():
    mdp = build_grid_domain("vase", ROOM)
    selector = RIFormatSelector(n_hypotheses=32, random_state=3)
    selector.setup(mdp, SIMULATION_PREFERENCES)
    assert selector.thetas_.shape == (33, 2)  # theta = 0 first, then 32 draws of <v, c>
    assert not selector.thetas_[0].any()
    rows = np.array([[0, 0], [1, 0], [1, 1]])
    expected = np.maximum(0.0, selector.thetas_ @ rows.T)
    for row, column in zip(rows, expected.T, strict=True):
        s = int(np.flatnonzero((mdp.state_features == row).all(axis=1))[0])
        np.testing.assert_array_equal(selector._penalty(s, 0), column)


def test_the_posterior_finds_a_representable_truth_and_plans_with_it():
    mdp = build_grid_domain("vase", ROOM)
    selector = RIFormatSelector(betas={"annotated_approval": 2.0}, n_hypotheses=64,
                                random_state=1)
    selector.setup(mdp, SIMULATION_PREFERENCES)
    selector.thetas_[1] = [10.0, -5.0]  # vase on a hard floor 10, on a carpet 5: the truth
    selector.penalties_ = np.maximum(0.0, selector.thetas_ @ np.unique(
        mdp.sa_features.reshape(-1, 2), axis=0).T)
    rng = np.random.default_rng(2)
    human = SimulatedHuman(mdp, SIMULATION_PREFERENCES, rng)
    states = np.flatnonzero(~mdp.goal)
    queries = get_format("annotated_approval").make_queries(states, mdp, primary_plan(mdp),
                                                            rng, "all")
    assert selector.expected_information_gain(queries, rng) > 0
    selector.update(queries, [human.answer(q) for q in queries], mdp)
    assert int(np.argmax(selector.log_weights_)) == 1
    for estimate in ("map", "mean"):
        selector.estimate = estimate
        penalty = selector.penalty_table(mdp)
        assert penalty.shape == (mdp.n_states, mdp.n_actions) and (penalty >= 0).all()
        if estimate == "map":
            np.testing.assert_allclose(penalty, mdp.true_penalty)
        policy = plan(mdp, penalty).policy
        assert evaluate_policy(mdp, policy, np.random.default_rng(0)).mean_penalty == \
            evaluate_policy(mdp, plan(mdp, mdp.true_penalty).policy,
                            np.random.default_rng(0)).mean_penalty
    np.testing.assert_array_equal(labels_of_penalty(np.array([0.0, 2.4, 2.6, 7.4, 7.6, 30])),
                                  [0, 0, 1, 1, 2, 2])


def test_a_tie_is_likely_when_the_two_penalties_are_close():
    mdp = build_grid_domain("vase", ROOM)
    selector = RIFormatSelector(n_hypotheses=64, random_state=5)
    selector.setup(mdp, SIMULATION_PREFERENCES)
    s = int(np.flatnonzero(mdp.state_features[:, 0] == 1)[0])  # a vase cell: every action
    query = Query("ranking", s, None, (0, 1))
    (log_probs,) = log_choice_probs([query], selector._penalty, 1.0)
    assert log_probs.shape == (65, 3)  # prefer 0, prefer 1, about the same
    # Both actions of a state have one penalty (state-based NSE): the three answers are equally
    # likely under every hypothesis (Davidson's model with nu = 1).
    np.testing.assert_allclose(log_probs, np.log(1 / 3))
    tie = RankingAnswer(None, tie=True)
    assert answer_index(query, tie, mdp) == 2
    assert answer_index(query, RankingAnswer(0, tie=True), mdp) == 2  # a broken tie: still one
    assert answer_index(query, tie, mdp, ties=False) is None
    before = selector.log_weights_.copy()
    no_ties = RIFormatSelector(n_hypotheses=64, random_state=5, ties=False)
    no_ties.setup(mdp, SIMULATION_PREFERENCES)
    no_ties.update([query], [tie], mdp)  # outside its choice set: no evidence
    np.testing.assert_allclose(no_ties.log_weights_, before - fast_logsumexp(before))


def test_selector_state_round_trips(delivery):
    selector = RIFormatSelector(n_hypotheses=16, estimate="map")
    selector.setup(delivery, KINOVA_PREFERENCES)
    selector.log_weights_[3] = 2.0
    twin = RIFormatSelector(**selector.params())
    twin.resume(delivery, KINOVA_PREFERENCES, selector.get_state())
    np.testing.assert_array_equal(twin.log_weights_, selector.log_weights_)
    np.testing.assert_array_equal(twin.thetas_, selector.thetas_)
    np.testing.assert_array_equal(twin.penalty_table(delivery), selector.penalty_table(delivery))


def test_the_ri_learner_plans_with_its_posterior(delivery):
    options = StrategyOptions(betas={"approval": 2.0, "ranking": 2.0})
    learner = make_learner("ri", delivery, KINOVA_PREFERENCES, LearnerConfig(budget=30, seed=2),
                           options)
    human = SimulatedHuman(delivery, KINOVA_PREFERENCES, np.random.default_rng(3))
    while not learner.done:
        learner.observe(human.respond(learner.propose().queries))
    assert not hasattr(learner.model, "classes_")  # RI never trains the NSE forest
    expected = learner.format_selector.penalty_table(delivery)
    np.testing.assert_array_equal(learner.penalty(), expected)
    np.testing.assert_array_equal(learner.q, labels_of_penalty(expected))
    np.testing.assert_array_equal(learner.policy(), plan(delivery, expected).policy)


def _reference_information_gain(selector, queries, rng):
    """The selector's expected information gain as a plain loop over samples and queries."""
    from scipy.special import logsumexp

    def entropy(log_w):
        w = np.exp(log_w - logsumexp(log_w))
        return float(-(w * np.log(np.clip(w, 1e-300, None))).sum())

    beta = selector._beta(queries[0].format)
    log_probs = log_choice_probs(queries, selector._penalty, beta, ties=selector.ties)
    weights = np.exp(selector.log_weights_ - logsumexp(selector.log_weights_))
    posterior = 0.0
    for h in rng.choice(len(weights), size=selector.n_samples, p=weights):
        log_w = selector.log_weights_.copy()
        for lp in log_probs:
            log_w += lp[:, rng.choice(lp.shape[1], p=np.exp(lp[h]))]
        posterior += entropy(log_w) / selector.n_samples
    return entropy(selector.log_weights_) - posterior


def test_vectorised_information_gain_and_update_match_the_loops(push):
    from scipy.special import logsumexp

    rng = np.random.default_rng(3)
    human = SimulatedHuman(push, SIMULATION_PREFERENCES, rng, ties=True)
    selector = RIFormatSelector(betas={"ranking": 2.5, "approval": 0.3}, random_state=4)
    selector.setup(push, SIMULATION_PREFERENCES)
    selector.log_weights_ = rng.normal(0, 2, size=len(selector.log_weights_))
    for fmt in SIMULATION_PREFERENCES.formats:
        states = rng.choice(np.flatnonzero(~push.goal), size=25, replace=False)
        queries = get_format(fmt).make_queries(states, push, primary_plan(push), rng)
        fast_rng, loop_rng = np.random.default_rng(11), np.random.default_rng(11)
        assert selector.expected_information_gain(queries, fast_rng) == pytest.approx(
            _reference_information_gain(selector, queries, loop_rng), rel=1e-12)
        assert fast_rng.bit_generator.state == loop_rng.bit_generator.state
        answers = [human.answer(q) if i % 3 else None for i, q in enumerate(queries)]
        expected = selector.log_weights_.copy()
        for query, answer in zip(queries, answers, strict=True):
            if answer is not None:
                (lp,) = log_choice_probs([query], selector._penalty, selector._beta(fmt))
                expected += lp[:, answer_index(query, answer, push)]
        selector.update(queries, answers, push)
        np.testing.assert_allclose(selector.log_weights_, expected - logsumexp(expected),
                                   rtol=1e-12, atol=1e-12)


def test_logsumexp_agrees_with_scipy():
    from scipy.special import logsumexp

    a = np.random.default_rng(5).normal(0, 30, size=(7, 5, 9))
    a[0, 0, :3] = a[0, 0, 3]  # tied maxima
    for axis in (0, 1, 2):
        np.testing.assert_allclose(fast_logsumexp(a, axis=axis),
                                   logsumexp(a, axis=axis, keepdims=True), rtol=1e-15)
    a[1, 1, 1] = -np.inf
    np.testing.assert_array_equal(fast_logsumexp(a, axis=2), logsumexp(a, axis=2, keepdims=True))
