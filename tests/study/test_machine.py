"""The step machine on its own: a pure function of (state, answer), no HTTP, no database."""

from __future__ import annotations

import copy

import pytest

from app.study.errors import ConflictError, InvalidError, StaleStepError
from app.study.machine import answer_step, current_step
from app.study.records import ConditionResultRecord, ResponseRecord, StepRecord
from tests.study.machine_helpers import CLOCK, NOW, Walker, reloaded, small_context


@pytest.fixture(scope="module")
def ctx():
    return small_context()


def test_a_session_walks_from_consent_to_done_with_a_step_record_per_answer(ctx):
    walker = Walker(ctx)
    assert walker.step().kind == "consent"
    walker.finish()
    assert walker.step().kind == "done"
    ids = [o.records[0].step_id for o in walker.outcomes]
    assert ids == list(range(1, len(walker.outcomes) + 1))
    assert all(isinstance(o.records[0], StepRecord) for o in walker.outcomes)
    results = [r for o in walker.outcomes for r in o.records
               if isinstance(r, ConditionResultRecord)]
    assert [r.condition for r in results] == list(walker.state["order"])
    assert walker.step().progress.done == walker.step().progress.total == len(ids)


def test_a_session_resumed_from_its_json_after_every_answer_goes_exactly_the_same_way(ctx):
    live, restarted = Walker(ctx), Walker(ctx, through_json=True)
    live.finish()
    restarted.finish()
    assert len(live.outcomes) == len(restarted.outcomes)
    for a, b in zip(live.outcomes, restarted.outcomes, strict=True):
        assert a.step == b.step
        assert a.records == b.records
    assert reloaded(live.state) == restarted.state


def test_the_same_answer_posted_twice_is_taken_once(ctx):
    walker = Walker(ctx)
    walker.until("practice")
    body = walker.body()
    first = walker.post(body)
    assert not first.duplicate and first.records
    state = copy.deepcopy(walker.state)
    again = answer_step(ctx, walker.state, first.records[0].step_id, body, NOW)
    assert again.duplicate and again.records == []
    assert again.step == first.step
    assert walker.state == state  # nothing changed
    # A retry may say other clocks (a later send), still one answer; clocks are checked.
    later = answer_step(ctx, walker.state, first.records[0].step_id,
                        {**body, "client_answered_ms": CLOCK}, NOW)
    assert later.duplicate
    with pytest.raises(InvalidError):
        answer_step(ctx, walker.state, first.records[0].step_id,
                    {**body, "client_answered_ms": 5.0}, NOW)


def test_a_changed_answer_to_an_answered_step_is_refused_with_the_current_step(ctx):
    walker = Walker(ctx)
    walker.post({"ack": True})  # consent
    with pytest.raises(StaleStepError) as info:
        answer_step(ctx, walker.state, 1, {"ack": True, "note": "changed"}, NOW)
    assert info.value.current_step_id == 2
    with pytest.raises(StaleStepError):
        answer_step(ctx, walker.state, 7, {"ack": True}, NOW)  # a step not reached yet


def test_a_bad_answer_changes_nothing_and_names_its_field(ctx):
    walker = Walker(ctx)
    walker.until("practice")
    state = copy.deepcopy(walker.state)
    step_id = walker.step().step_id
    for body, field in (({"approve": "yes"}, "approve"), ({"ack": True}, "ack"),
                        ("yes", "body"), ({"preferred": "up", "approve": True}, "preferred")):
        with pytest.raises(InvalidError) as info:
            answer_step(ctx, walker.state, step_id, body, NOW)
        assert field in {p.field for p in info.value.problems}
    assert walker.state == state


def test_the_clocks_of_an_answer_are_read_from_the_validated_body(ctx):
    walker = Walker(ctx)
    outcome = walker.post({"ack": True, "client_time_ms": 1200, "client_shown_ms": CLOCK,
                           "client_answered_ms": CLOCK + 1200})
    record = outcome.records[0]
    assert record.client_time_ms == 1200.0 and isinstance(record.client_time_ms, float)
    assert record.client_shown_at == "2026-01-01T00:00:00+00:00"
    assert record.client_answered_at == "2026-01-01T00:00:01.200000+00:00"


def test_a_finished_session_has_nothing_to_answer(ctx):
    walker = Walker(ctx)
    walker.finish()
    with pytest.raises(ConflictError):
        answer_step(ctx, walker.state, walker.step().step_id, {"ack": True}, NOW)


def test_a_skipped_query_stores_no_answer_and_no_labels(ctx):
    walker = Walker(ctx)
    walker.until("practice")
    outcome = walker.post({"skip": True})
    (response,) = [r for r in outcome.records if isinstance(r, ResponseRecord)]
    assert response.answer is None and response.labels == []
    fmt = walker.ctx.outline(walker.state["order"])[walker.state["stage"] - 1].format
    assert walker.state["practice_answers"][fmt] == [None]
    assert current_step(ctx, walker.state).kind == "feedback"


def test_a_learning_answer_reads_the_saved_learner_once(ctx, monkeypatch):
    from app.afs.learner_config import SavedLearner

    walker = Walker(ctx)
    walker.until("learning")
    left = len(walker.state["learners"][walker.stage().condition]["pending"]["queries"])
    assert left > 1  # the first answer of a round does not end it
    body, step_id = walker.body(), walker.step().step_id
    reads = []
    original = SavedLearner.from_state.__func__
    monkeypatch.setattr(SavedLearner, "from_state",
                        classmethod(lambda cls, saved: reads.append(1) or original(cls, saved)))
    state = reloaded(walker.state)  # the request loads the state from the database
    outcome = answer_step(ctx, state, step_id, body, NOW)  # validates, records, next step
    assert outcome.step.kind == "query" and not outcome.duplicate
    assert len(reads) == 1
