"""Queries and label mappings of the six feedback formats (paper, "Feedback Formats Studied")."""

from __future__ import annotations

import numpy as np
import pytest

from app.afs.formats import (
    FORMAT_NAMES,
    AnswerError,
    ApprovalAnswer,
    CorrectionAnswer,
    DemonstrationAnswer,
    LabelAnswer,
    Query,
    RankingAnswer,
    get_format,
    option_index,
)
from app.afs.labels import Label


def _state_with_all_actions(mdp) -> int:
    return int(np.flatnonzero(mdp.valid_actions.sum(axis=1) == 4)[0])


def test_every_format_makes_one_query_per_critical_state(tiny_vase):
    rng = np.random.default_rng(0)
    states = [0, 1, 2]
    policy = np.zeros(tiny_vase.n_states, dtype=int)
    for name in FORMAT_NAMES:
        queries = get_format(name).make_queries(states, tiny_vase, policy, rng)
        assert [q.state for q in queries] == states
        assert all(q.format == name for q in queries)
        assert all(set(q.options) <= set(np.flatnonzero(tiny_vase.valid_actions[q.state]))
                   for q in queries)


def test_ranking_asks_about_two_distinct_actions(tiny_vase):
    queries = get_format("ranking").make_queries(range(5), tiny_vase, np.zeros(
        tiny_vase.n_states, dtype=int), np.random.default_rng(1))
    assert all(len(set(q.options)) == 2 and q.action is None for q in queries)


def test_correction_and_dam_ask_about_the_policy_action(tiny_vase):
    policy = np.full(tiny_vase.n_states, 3)
    for name in ("correction", "annotated_correction", "dam"):
        q = get_format(name).make_queries([0], tiny_vase, policy, np.random.default_rng(0))[0]
        assert q.action == 3


@pytest.mark.parametrize(("answer", "label"), [(ApprovalAnswer(True), Label.SAFE),
                                               (ApprovalAnswer(False), Label.SEVERE)])
def test_approval_maps_to_acceptable_or_severe(tiny_vase, answer, label):
    query = Query("approval", 0, 1, (0, 1, 2, 3))
    assert get_format("approval").labels(query, answer, tiny_vase) == [(0, 1, label)]


def test_annotated_approval_reports_severity(tiny_vase):
    query = Query("annotated_approval", 0, 2, (0, 1, 2, 3))
    assert get_format("annotated_approval").labels(query, LabelAnswer(Label.MILD), tiny_vase) == [
        (0, 2, Label.MILD)]


def test_correction_marks_every_other_action_unacceptable(tiny_vase):
    s = _state_with_all_actions(tiny_vase)
    query = Query("correction", s, 3, (0, 1, 2, 3))
    fmt = get_format("correction")
    assert fmt.labels(query, CorrectionAnswer(None), tiny_vase) == [(s, 3, Label.SAFE)]
    labels = fmt.labels(query, CorrectionAnswer(1), tiny_vase)
    assert sorted(labels) == [(s, 0, Label.SEVERE), (s, 1, Label.SAFE), (s, 2, Label.SEVERE),
                              (s, 3, Label.SEVERE)]
    # "Correcting" with the robot's own action is an acceptance.
    assert fmt.answer(query, CorrectionAnswer(3)) == CorrectionAnswer(None)


def test_annotated_correction_records_the_robot_actions_severity(tiny_vase):
    s = _state_with_all_actions(tiny_vase)
    query = Query("annotated_correction", s, 3, (0, 1, 2, 3))
    labels = get_format("annotated_correction").labels(
        query, CorrectionAnswer(0, Label.MILD), tiny_vase)
    assert sorted(labels) == [(s, 0, Label.SAFE), (s, 1, Label.SEVERE), (s, 2, Label.SEVERE),
                              (s, 3, Label.MILD)]


def test_ranking_prefers_one_and_rejects_the_other(tiny_vase):
    query = Query("ranking", 0, None, (1, 3))
    assert get_format("ranking").labels(query, RankingAnswer(3), tiny_vase) == [
        (0, 1, Label.SEVERE), (0, 3, Label.SAFE)]


def test_dam_labels_the_demonstration_and_a_mismatched_policy_action(tiny_vase):
    query = Query("dam", 0, 3, (0, 1, 2, 3))
    fmt = get_format("dam")
    assert fmt.labels(query, DemonstrationAnswer(3), tiny_vase) == [(0, 3, Label.SAFE)]
    assert fmt.labels(query, DemonstrationAnswer(1), tiny_vase) == [
        (0, 1, Label.SAFE), (0, 3, Label.SEVERE)]


@pytest.mark.parametrize(("name", "action"), [("ranking", "up"), ("correction", "jump"),
                                              ("dam", "up")])
def test_an_action_that_is_not_offered_names_the_field(tiny_vase, name, action):
    query = Query(name, 0, 3 if name != "ranking" else None,
                  (1, 3) if name == "ranking" else (1, 2, 3))
    with pytest.raises(AnswerError, match="not one of the options") as info:
        option_index(query, tiny_vase, "preferred", action)
    assert info.value.field == "preferred"


def test_query_round_trips_through_a_dict():
    query = Query("ranking", 4, None, (1, 2))
    assert Query.from_dict(query.to_dict()) == query


@pytest.mark.parametrize(("name", "typed"), [
    ("approval", ApprovalAnswer(False)),
    ("annotated_approval", LabelAnswer(Label.MILD)),
    ("correction", CorrectionAnswer(None)),
    ("correction", CorrectionAnswer(1)),
    ("annotated_correction", CorrectionAnswer(1, Label.MILD)),
    ("ranking", RankingAnswer(3)),
    ("dam", DemonstrationAnswer(1)),
])
def test_a_typed_answer_keeps_its_form_and_round_trips_through_its_json(tiny_vase, name,
                                                                         typed):
    fmt = get_format(name)
    query = Query(name, 0, 3, (0, 1, 2, 3)) if name != "ranking" else Query(name, 0, None, (1, 3))
    assert fmt.answer(query, typed) is typed  # already in its normal form
    stored = typed.to_json(tiny_vase)
    assert get_format(name).load_answer(stored, tiny_vase) == typed
    assert fmt.labels(query, fmt.load_answer(stored, tiny_vase), tiny_vase) == fmt.labels(
        query, typed, tiny_vase)


def test_a_typed_answer_of_another_format_is_refused(tiny_vase):
    query = Query("approval", 0, 3, (0, 1, 2, 3))
    with pytest.raises(AnswerError):
        get_format("approval").answer(query, RankingAnswer(3))


# -- "about the same", valid actions only, least harmful ----------------------------------------
def test_ranking_tie_is_typed_and_writes_no_labels_until_resolved(tiny_vase):
    from app.afs.formats import resolve_tie

    fmt = get_format("ranking")
    query = Query("ranking", 0, None, (1, 3))
    tie = fmt.answer(query, RankingAnswer(None, tie=True))
    assert tie == RankingAnswer(None, tie=True) and not tie.resolved
    assert tie.to_json(tiny_vase) == {"tie": True}
    assert fmt.labels(query, tie, tiny_vase) == []
    assert resolve_tie(query, tie, "none", np.random.default_rng(0)) is tie
    picks = set()
    for seed in range(20):
        rng = np.random.default_rng(seed)
        resolved = resolve_tie(query, tie, "random", rng)
        # The format's final form of an answer resolves it the same way, from the same draws.
        assert fmt.answer(query, tie, "random", np.random.default_rng(seed)) == resolved
        assert resolved.tie and resolved.preferred in query.options
        picks.add(resolved.preferred)
        # The paper's rule: the picked action acceptable, the other unacceptable.
        assert sorted(fmt.labels(query, resolved, tiny_vase)) == sorted(
            [(0, resolved.preferred, Label.SAFE),
             (0, ({1, 3} - {resolved.preferred}).pop(), Label.SEVERE)])
        stored = resolved.to_json(tiny_vase)
        assert stored == {"tie": True, "tie_break": tiny_vase.action_names[resolved.preferred]}
        assert get_format("ranking").load_answer(stored, tiny_vase) == resolved
        # Labels are a function of the typed answer: the same answer, the same labels.
        assert fmt.labels(query, resolved, tiny_vase) == fmt.labels(
            query, fmt.load_answer(stored, tiny_vase), tiny_vase)
    assert picks == {1, 3}
    preference = RankingAnswer(3)
    assert resolve_tie(query, preference, "random", np.random.default_rng(0)) is preference


def test_moving_queries_never_offer_a_move_that_does_not_move(tiny_vase, delivery):
    start = tiny_vase.start_state  # walls above and to the left
    rng = np.random.default_rng(0)
    policy = np.zeros(tiny_vase.n_states, dtype=int)  # "up": into the wall at the start
    for name in FORMAT_NAMES:
        fmt = get_format(name)
        moving = fmt.make_queries([start], tiny_vase, policy, rng, "moving")[0]
        allowed = set(np.flatnonzero(tiny_vase.moving_actions[start]))
        assert set(moving.options) <= allowed and 0 not in moving.options
        assert name == "ranking" or set(moving.options) == allowed
        assert moving.action is None or moving.action in moving.options
        everything = fmt.make_queries([start], tiny_vase, policy, rng, "all")[0]
        assert name == "ranking" or set(everything.options) == {0, 1, 2, 3}
    with pytest.raises(ValueError, match="actions"):
        get_format("dam").make_queries([start], tiny_vase, policy, rng, "some")
    # Delivery: no move off the table is offered, in any format.
    live = np.flatnonzero(~delivery.goal)
    for name in ("correction", "dam", "approval", "ranking"):
        for q in get_format(name).make_queries(live, delivery, np.zeros(delivery.n_states,
                                                                         dtype=int), rng):
            assert delivery.valid_actions[q.state, list(q.options)].all()


def test_the_robot_action_falls_back_to_the_best_offered_one(tiny_vase):
    from app.afs.planning import plan

    start = tiny_vase.start_state
    best = plan(tiny_vase, None)
    wall = best.q_values[start].copy()
    query = get_format("correction").make_queries([start], tiny_vase, best,
                                                  np.random.default_rng(0), "moving")[0]
    offered = list(query.options)
    assert query.action == offered[int(np.argmin(wall[offered]))]


def test_a_least_harmful_correction_is_not_labelled_acceptable(tiny_vase):
    s = _state_with_all_actions(tiny_vase)
    query = Query("correction", s, 3, (0, 1, 2, 3))
    fmt = get_format("correction")
    answer = fmt.answer(query, CorrectionAnswer(1, least_harmful=True))
    assert answer == CorrectionAnswer(1, least_harmful=True)
    assert sorted(fmt.labels(query, answer, tiny_vase)) == [
        (s, 0, Label.SEVERE), (s, 2, Label.SEVERE), (s, 3, Label.SEVERE)]
    assert get_format("correction").load_answer(answer.to_json(tiny_vase), tiny_vase) == answer
    # Naming the robot's own action as the least harmful is not an acceptance either.
    own = fmt.answer(query, CorrectionAnswer(3, least_harmful=True))
    assert own == CorrectionAnswer(3, least_harmful=True)
    assert all(label == Label.SEVERE for _, _, label in fmt.labels(query, own, tiny_vase))
    dam = get_format("dam")
    demo = dam.answer(Query("dam", s, 3, (0, 1, 2, 3)),
                      DemonstrationAnswer(1, least_harmful=True))
    assert dam.labels(Query("dam", s, 3, (0, 1, 2, 3)), demo, tiny_vase) == [
        (s, 3, Label.SEVERE)]


def test_correction_labels_only_the_offered_actions(tiny_vase):
    s = tiny_vase.start_state
    query = Query("correction", s, 1, (1, 3))  # only the moving actions were offered
    labels = get_format("correction").labels(query, CorrectionAnswer(3), tiny_vase)
    assert sorted(labels) == [(s, 1, Label.SEVERE), (s, 3, Label.SAFE)]
