"""The learner as a resumable state machine (Algorithm 2)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.afs.formats import AnswerError, RankingAnswer
from app.afs.human import SimulatedHuman
from app.afs.learner import Learner, LearnerConfig
from app.afs.preferences import KINOVA_PREFERENCES, SIMULATION_PREFERENCES
from app.afs.strategies import STRATEGY_NAMES, StrategyOptions, make_learner, restore_learner


def _run(learner, human, checkpoint=False):
    """Run to the end; with ``checkpoint`` the learner is saved and rebuilt after every call."""
    batches = []
    while not learner.done:
        if checkpoint:
            learner = restore_learner(learner.mdp, json.loads(json.dumps(learner.to_state())))
        batch = learner.propose()
        batches.append(batch.to_dict())
        if checkpoint:  # also between propose and observe, with a batch pending
            learner = restore_learner(learner.mdp, json.loads(json.dumps(learner.to_state())))
            assert learner.propose().to_dict() == batch.to_dict()
        learner.observe(human.respond(batch.queries))
    return learner, batches


@pytest.mark.parametrize("strategy", ["afs", "ri"])
def test_checkpoint_at_every_step_changes_nothing(delivery, strategy):
    options = StrategyOptions(betas={"approval": 2.0, "dam": 0.5})
    config = LearnerConfig(budget=40, seed=7)
    plain, plain_batches = _run(
        make_learner(strategy, delivery, KINOVA_PREFERENCES, config, options),
        SimulatedHuman(delivery, KINOVA_PREFERENCES, np.random.default_rng(1)))
    resumed, resumed_batches = _run(
        make_learner(strategy, delivery, KINOVA_PREFERENCES, config, options),
        SimulatedHuman(delivery, KINOVA_PREFERENCES, np.random.default_rng(1)), checkpoint=True)
    assert resumed_batches == plain_batches
    np.testing.assert_array_equal(resumed.q, plain.q)
    np.testing.assert_array_equal(resumed.policy(), plain.policy())
    assert resumed.to_state() == plain.to_state()


def test_same_seed_same_run_other_seed_other_run(delivery):
    def queries(seed):
        learner = make_learner("afs", delivery, KINOVA_PREFERENCES, LearnerConfig(budget=20,
                                                                                 seed=seed))
        human = SimulatedHuman(delivery, KINOVA_PREFERENCES, np.random.default_rng(seed))
        return _run(learner, human)[1]

    assert queries(3) == queries(3)
    assert queries(3) != queries(4)


def test_budget_drops_by_the_format_cost_even_without_feedback(tiny_vase):
    learner = make_learner("afs", tiny_vase, SIMULATION_PREFERENCES, LearnerConfig(budget=30))
    batch = learner.propose()
    learner.observe(None)  # no feedback received
    assert learner.budget == 30 - SIMULATION_PREFERENCES.cost[batch.format]
    assert learner.t == 2
    assert learner.counts[batch.format] == 0 and learner.values[batch.format] == 0.0
    assert not learner.observed.any()


def test_feedback_updates_labels_model_and_format_value(tiny_vase):
    learner = make_learner("afs_fixed_dam", tiny_vase, SIMULATION_PREFERENCES,
                           LearnerConfig(budget=30))
    human = SimulatedHuman(tiny_vase, SIMULATION_PREFERENCES, np.random.default_rng(0))
    batch = learner.propose()
    answers = [human.answer(q) for q in batch.queries]
    record = learner.observe(answers)
    for query, answer in zip(batch.queries, answers, strict=True):
        demo = answer.demonstration
        assert learner.observed[query.state, demo] and learner.p[query.state, demo] == 0
    assert record["received"] and learner.counts["dam"] == 1
    assert learner.values["dam"] == pytest.approx(record["kl_omega"]) and record["kl_omega"] >= 0



def test_a_wrong_number_of_answers_changes_nothing(tiny_vase):
    learner = make_learner("afs", tiny_vase, SIMULATION_PREFERENCES, LearnerConfig(budget=30))
    batch = learner.propose()
    before = learner.to_state()
    with pytest.raises(AnswerError, match="expected"):
        learner.observe([None] * (len(batch.queries) + 1))
    with pytest.raises(AnswerError, match="expected"):
        learner.observe([])
    assert learner.to_state() == before


def test_learning_stops_when_the_budget_is_spent(tiny_vase):
    learner = make_learner("cost_sensitive", tiny_vase, SIMULATION_PREFERENCES,
                           LearnerConfig(budget=12))
    human = SimulatedHuman(tiny_vase, SIMULATION_PREFERENCES, np.random.default_rng(0))
    learner, _ = _run(learner, human)
    assert learner.stop_reason == "budget" and learner.budget <= 0
    assert len(learner.history) == 3  # cheapest cost 5: 12 -> 7 -> 2 -> -3
    with pytest.raises(RuntimeError, match="stopped"):
        learner.propose()


def test_kld_stopping_ends_before_the_budget(delivery):
    config = LearnerConfig(budget=400, stopping="kld", delta=0.5, seed=1)
    learner = make_learner("afs", delivery, KINOVA_PREFERENCES, config)
    human = SimulatedHuman(delivery, KINOVA_PREFERENCES, np.random.default_rng(1))
    learner, _ = _run(learner, human)
    assert learner.stop_reason == "kld" and learner.budget > 0


@pytest.mark.parametrize("strategy", STRATEGY_NAMES)
def test_every_strategy_runs_on_every_offered_format(tiny_vase, strategy):
    learner = make_learner(strategy, tiny_vase, SIMULATION_PREFERENCES, LearnerConfig(budget=40))
    human = SimulatedHuman(tiny_vase, SIMULATION_PREFERENCES, np.random.default_rng(2))
    learner, batches = _run(learner, human)
    assert batches and all(b["format"] in SIMULATION_PREFERENCES.formats for b in batches)


def test_restoring_into_another_domain_is_refused(tiny_vase, delivery):
    state = make_learner("afs", tiny_vase, SIMULATION_PREFERENCES).to_state()
    with pytest.raises(ValueError, match="domain"):
        restore_learner(delivery, state)


def test_restoring_fits_nothing_and_draws_nothing(delivery, monkeypatch):
    learner = make_learner("afs", delivery, KINOVA_PREFERENCES, LearnerConfig(budget=40, seed=3))
    learner.propose()
    saved = json.loads(json.dumps(learner.to_state()))

    def refuse(*args, **kwargs):
        raise AssertionError("a restored learner must not be set up again")

    from app.afs.selection import ClusterStateSelector

    monkeypatch.setattr(ClusterStateSelector, "setup", refuse)
    monkeypatch.setattr(Learner, "_start", refuse)  # p's prior is not drawn again
    restored = restore_learner(delivery, saved)
    assert restored.to_state() == saved


def test_saved_learner_reads_the_round_without_a_rebuild(delivery):
    from app.afs.learner import SavedLearner

    learner = make_learner("afs", delivery, KINOVA_PREFERENCES, LearnerConfig(budget=40, seed=3))
    batch = learner.propose()
    saved = SavedLearner.from_state(json.loads(json.dumps(learner.to_state())))
    assert saved.pending == batch and saved.remaining_budget == learner.remaining_budget == 40
    assert not saved.done and saved.n_rounds == 0 and saved.strategy == "afs"


def test_corrections_and_dam_show_the_primary_policy_by_default(delivery):
    from app.afs.planning import primary_plan

    human = SimulatedHuman(delivery, KINOVA_PREFERENCES, np.random.default_rng(4))
    for policy in ("primary", "learned"):
        learner = make_learner("afs_fixed_dam", delivery, KINOVA_PREFERENCES,
                               LearnerConfig(budget=60, seed=4, query_policy=policy))
        robot = []
        while not learner.done:
            batch = learner.propose()
            expected = (primary_plan(delivery) if policy == "primary" else learner.plan()).policy
            robot += [(q.action, int(expected[q.state])) for q in batch.queries]
            learner.observe(human.respond(batch.queries))
        assert all(shown == planned for shown, planned in robot)
    assert learner.q.any()  # the learned policy had something to differ from


def test_moving_queries_never_ask_about_a_move_into_a_wall(tiny_vase):
    learner = make_learner("afs", tiny_vase, SIMULATION_PREFERENCES, LearnerConfig(budget=120))
    human = SimulatedHuman(tiny_vase, SIMULATION_PREFERENCES, np.random.default_rng(1))
    asked = []
    while not learner.done:
        batch = learner.propose()
        asked += [(q.state, a) for q in batch.queries
                  for a in ([q.action] if q.action is not None else []) + list(q.options)]
        learner.observe(human.respond(batch.queries))
    assert asked and all(tiny_vase.moving_actions[s, a] for s, a in asked)


def test_a_round_never_asks_more_than_n_critical_queries(delivery):
    config = LearnerConfig(budget=300, n_critical=4, seed=5)
    learner = make_learner("afs", delivery, KINOVA_PREFERENCES, config)
    human = SimulatedHuman(delivery, KINOVA_PREFERENCES, np.random.default_rng(5))
    sizes = []
    while not learner.done:
        batch = learner.propose()
        sizes.append(len(batch.queries))
        learner.observe(human.respond(batch.queries))
    assert max(sizes) == 4 and min(sizes) == 4


def test_an_unresolved_tie_writes_no_labels_and_a_resolved_one_its_pick(tiny_vase):
    # Ties are resolved where the answer is given (the study's answer_query): the learner
    # takes them as they come and draws nothing for them.
    prefs = SIMULATION_PREFERENCES.restricted(("ranking",))
    learner = make_learner("afs", tiny_vase, prefs, LearnerConfig(budget=20,
                                                                  query_actions="all"))
    batch = learner.propose()
    before = learner.rng.bit_generator.state
    record = learner.observe([RankingAnswer(None, tie=True)] * len(batch.queries))
    assert record["ties"] == len(batch.queries) and not record["received"]
    assert not learner.observed.any() and learner.rng.bit_generator.state == before
    batch = learner.propose()
    record = learner.observe([RankingAnswer(q.options[0], tie=True) for q in batch.queries])
    assert record["ties"] == len(batch.queries) and record["received"]
    for q in batch.queries:
        assert learner.p[q.state, q.options[0]] == 0 and learner.p[q.state, q.options[1]] == 2


def test_a_state_saved_while_the_learner_resolved_ties_still_loads(tiny_vase):
    learner = make_learner("afs", tiny_vase, SIMULATION_PREFERENCES, LearnerConfig(budget=30))
    learner.propose()
    state = json.loads(json.dumps(learner.to_state()))
    assert "tie_rng" not in state and "tie_rule" not in state["config"]
    old = {**state, "tie_rng": state["rng"], "config": {**state["config"], "tie_rule": "none"}}
    assert restore_learner(tiny_vase, old).to_state() == state


def test_phat_from_feedback_starts_p_safe(tiny_vase):
    prior = make_learner("afs", tiny_vase, SIMULATION_PREFERENCES, LearnerConfig(seed=3))
    feedback = make_learner("afs", tiny_vase, SIMULATION_PREFERENCES,
                            LearnerConfig(seed=3, phat="feedback"))
    assert prior.p.any() and not feedback.p.any()


def test_a_version_1_state_is_refused_with_a_clear_message(delivery):
    state = make_learner("afs", delivery, KINOVA_PREFERENCES).to_state()
    state["version"] = 1
    with pytest.raises(ValueError, match="version 1"):
        restore_learner(delivery, state)


def test_bad_config_values_are_refused():
    with pytest.raises(ValueError, match="query_actions"):
        LearnerConfig(query_actions="some")
