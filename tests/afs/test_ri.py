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


def _reference_information_gain(selector, queries, rng):
    """The selector's expected information gain as a plain loop over samples and queries."""
    from scipy.special import logsumexp

    from app.afs.ri import _log_choice_probs

    def entropy(log_w):
        w = np.exp(log_w - logsumexp(log_w))
        return float(-(w * np.log(np.clip(w, 1e-300, None))).sum())

    beta = selector._beta(queries[0].format)
    log_probs = [_log_choice_probs(q, selector._penalty, beta) for q in queries]
    weights = np.exp(selector.log_weights_ - logsumexp(selector.log_weights_))
    posterior = 0.0
    for h in rng.choice(selector.n_hypotheses, size=selector.n_samples, p=weights):
        log_w = selector.log_weights_.copy()
        for lp in log_probs:
            log_w += lp[:, rng.choice(lp.shape[1], p=np.exp(lp[h]))]
        posterior += entropy(log_w) / selector.n_samples
    return entropy(selector.log_weights_) - posterior


def test_vectorised_information_gain_and_update_match_the_loops(push):
    from scipy.special import logsumexp

    from app.afs.preferences import SIMULATION_PREFERENCES
    from app.afs.ri import _answer_index, _log_choice_probs

    rng = np.random.default_rng(3)
    human = SimulatedHuman(push, SIMULATION_PREFERENCES, rng)
    policy = plan(push, None).policy
    selector = RIFormatSelector(betas={"ranking": 2.5, "approval": 0.3}, random_state=4)
    selector.setup(push, SIMULATION_PREFERENCES)
    selector.log_weights_ = rng.normal(0, 2, size=selector.n_hypotheses)
    for fmt in SIMULATION_PREFERENCES.formats:
        states = rng.choice(np.flatnonzero(~push.goal), size=25, replace=False)
        queries = get_format(fmt).make_queries(states, push, policy, rng)
        fast_rng, loop_rng = np.random.default_rng(11), np.random.default_rng(11)
        assert selector.expected_information_gain(queries, fast_rng) == \
            _reference_information_gain(selector, queries, loop_rng)
        assert fast_rng.bit_generator.state == loop_rng.bit_generator.state
        answers = [human.answer(q) if i % 3 else None for i, q in enumerate(queries)]
        expected = selector.log_weights_.copy()
        for query, answer in zip(queries, answers, strict=True):
            if answer is not None:
                lp = _log_choice_probs(query, selector._penalty, selector._beta(fmt))
                expected += lp[:, _answer_index(query, answer, push)]
        selector.update(queries, answers, push)
        np.testing.assert_array_equal(selector.log_weights_, expected - logsumexp(expected))


def test_logsumexp_agrees_with_scipy():
    from scipy.special import logsumexp

    from app.afs.ri import _logsumexp

    a = np.random.default_rng(5).normal(0, 30, size=(7, 5, 9))
    a[0, 0, :3] = a[0, 0, 3]  # tied maxima
    for axis in (0, 1, 2):
        np.testing.assert_allclose(_logsumexp(a, axis=axis),
                                   logsumexp(a, axis=axis, keepdims=True), rtol=1e-15)
    a[1, 1, 1] = -np.inf
    np.testing.assert_array_equal(_logsumexp(a, axis=2), logsumexp(a, axis=2, keepdims=True))
