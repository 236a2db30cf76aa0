"""The simulated human answers from the true labels, responds with probability psi, is seeded."""

from __future__ import annotations

import numpy as np

from app.afs.formats import FORMAT_NAMES, ApprovalAnswer, Query, RankingAnswer, get_format
from app.afs.human import SimulatedHuman
from app.afs.labels import Label
from app.afs.planning import plan
from app.afs.preferences import SIMULATION_PREFERENCES, PreferenceModel


def test_answers_agree_with_the_true_labels(delivery):
    human = SimulatedHuman(delivery, SIMULATION_PREFERENCES, np.random.default_rng(0))
    policy = plan(delivery, None).policy
    states = np.flatnonzero((delivery.true_labels > 0).any(axis=1))[:15]
    for name in FORMAT_NAMES:
        fmt = get_format(name)
        for q in fmt.make_queries(states, delivery, policy, np.random.default_rng(1)):
            answer = human.answer(q)
            for s, a, label in fmt.labels(q, answer, delivery):
                truth = delivery.true_labels[s, a]
                if label == Label.SAFE:
                    # Every action a human calls acceptable is safe whenever a safe one exists.
                    assert truth == Label.SAFE or delivery.true_labels[s, q.options].min() > 0
                elif name in ("annotated_approval",):
                    assert label == truth


def test_demonstrations_are_safe_and_annotations_exact(delivery):
    human = SimulatedHuman(delivery, SIMULATION_PREFERENCES, np.random.default_rng(2))
    s = int(np.flatnonzero((delivery.true_labels == Label.SEVERE).any(axis=1))[0])
    bad = int(np.flatnonzero(delivery.true_labels[s] == Label.SEVERE)[0])
    options = tuple(int(a) for a in np.flatnonzero(delivery.valid_actions[s]))
    demo = human.answer(Query("dam", s, bad, options)).demonstration
    assert delivery.true_labels[s, demo] == Label.SAFE
    answer = human.answer(Query("annotated_correction", s, bad, options))
    assert answer.severity == Label.SEVERE
    assert human.answer(Query("approval", s, bad, options)) == ApprovalAnswer(False)


def test_response_rate_follows_psi(tiny_vase):
    prefs = PreferenceModel(("approval",), {"approval": 0.3}, {"approval": 1.0})
    human = SimulatedHuman(tiny_vase, prefs, np.random.default_rng(3))
    query = Query("approval", 0, 0, (0, 1, 2, 3))
    rate = np.mean([human.respond([query]) is not None for _ in range(2000)])
    assert abs(rate - 0.3) < 0.04


def test_same_seed_same_answers(delivery):
    policy = plan(delivery, None).policy
    queries = get_format("ranking").make_queries(range(40), delivery, policy,
                                                 np.random.default_rng(0))

    def answers(seed):
        human = SimulatedHuman(delivery, SIMULATION_PREFERENCES, np.random.default_rng(seed))
        return [human.respond(queries) for _ in range(5)]

    assert answers(4) == answers(4)
    assert answers(4) != answers(5)


def test_the_human_can_answer_about_the_same(tiny_vase):
    s = int(np.flatnonzero(tiny_vase.state_features[:, 0] == 1)[0])  # a vase: every action NSE
    safe = int(np.flatnonzero((tiny_vase.true_labels == 0).all(axis=1) & ~tiny_vase.goal)[0])
    tie_human = SimulatedHuman(tiny_vase, SIMULATION_PREFERENCES, np.random.default_rng(0),
                               ties=True)
    paper_human = SimulatedHuman(tiny_vase, SIMULATION_PREFERENCES, np.random.default_rng(0))
    for state in (s, safe):
        query = Query("ranking", state, None, (1, 3))
        # Both options have the same label: a tie, or (the paper's) a coin flip.
        assert tie_human.answer(query) == RankingAnswer(None, tie=True)
        assert not paper_human.answer(query).tie and paper_human.answer(query).resolved


def test_a_least_harmful_answer_is_flagged_only_where_every_option_has_an_nse(tiny_vase):
    vase = int(np.flatnonzero(tiny_vase.state_features[:, 0] == 1)[0])
    human = SimulatedHuman(tiny_vase, SIMULATION_PREFERENCES, np.random.default_rng(0),
                           flag_least_harmful=True)
    options = tuple(int(a) for a in np.flatnonzero(tiny_vase.valid_actions[vase]))
    assert human.answer(Query("dam", vase, options[0], options)).least_harmful is True
    assert human.answer(Query("correction", vase, options[0], options)).least_harmful
    safe = tiny_vase.start_state
    answer = human.answer(Query("dam", safe, 3, (1, 3)))
    assert not answer.least_harmful and "least_harmful" not in answer.to_json(tiny_vase)


def test_a_colder_human_picks_the_best_safe_action_more_often(delivery):
    policy = plan(delivery, None).policy
    states = np.flatnonzero(~delivery.goal)
    queries = get_format("dam").make_queries(states, delivery, policy, np.random.default_rng(0))
    q = plan(delivery, delivery.true_penalty).q_values

    def best_share(temperature):
        human = SimulatedHuman(delivery, SIMULATION_PREFERENCES, np.random.default_rng(1),
                               temperature=temperature)
        hits = []
        for query in queries:
            chosen = human.answer(query).demonstration
            hits.append(q[query.state, chosen] <= q[query.state, list(query.options)].min())
        return np.mean(hits)

    assert best_share(0.1) > best_share(1.0)
