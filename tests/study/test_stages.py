"""Each stage kind on its own, and the tables derived from the stage registry."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from pydantic import TypeAdapter

from app.analysis.codebook import codebook_rows
from app.study.errors import ConflictError, InvalidError
from app.study.machine import answer_step
from app.study.records import (
    ConditionResultRecord,
    IterationRecord,
    QuestionnaireRecord,
    ResponseRecord,
)
from app.study.stages import (
    ANSWER_MODELS,
    RENDERERS,
    STAGE_OF_STEP,
    STAGES,
    STEP_DESCRIPTIONS,
    STEP_KINDS,
    Step,
)
from tests.study.machine_helpers import NOW, Walker, small_context

PARTICIPANT_JS = Path(__file__).parents[2] / "frontend" / "static" / "js" / "participant.js"


@pytest.fixture(scope="module")
def ctx():
    return small_context()


# -- the registry -------------------------------------------------------------------------------


def test_every_table_of_step_kinds_is_read_off_the_stages():
    declared = {stage.step_kind for stage in STAGES.values()}
    assert set(STEP_KINDS) == declared == set(STEP_DESCRIPTIONS) == set(STAGE_OF_STEP)
    assert all(STEP_DESCRIPTIONS.values())
    assert {m for s in STAGES.values() for m in s.answer_models} == set(ANSWER_MODELS)
    schema = TypeAdapter(Step).json_schema()
    assert set(schema["discriminator"]["mapping"]) == set(STEP_KINDS)


def test_the_page_script_has_a_renderer_for_every_step_kind_and_no_other():
    text = PARTICIPANT_JS.read_text(encoding="utf-8")
    table = re.search(r"const RENDERERS = \{(.*?)\};", text, re.S)
    assert table is not None
    assert set(re.findall(r"^\s*(\w+):", table.group(1), re.M)) == set(RENDERERS)


def test_the_codebook_describes_every_step_kind(ctx):
    rows = codebook_rows(ctx.protocol)
    kinds = {r["code"]: r["description"] for r in rows
             if r["table"] == "steps" and r["column"] == "kind" and r["code"]}
    assert kinds == STEP_DESCRIPTIONS
    assert "feedback" in kinds


def test_the_outline_uses_only_registered_stage_kinds(ctx):
    order = list(ctx.protocol.condition_orders()[0])
    assert {stage.kind for stage in ctx.outline(order)} <= set(STAGES)


# -- each stage kind's answer -------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["consent", "instructions", "tutorial", "feedback", "rollout"])
def test_a_page_to_confirm_takes_an_ack_and_moves_on(ctx, kind):
    walker = Walker(ctx)
    walker.until(kind)
    stage = walker.state["stage"]
    assert walker.step().kind == STAGES[kind].step_kind
    with pytest.raises(InvalidError):
        walker.post({"approve": True})
    outcome = walker.post({"ack": True})
    assert [r.kind for r in outcome.records[:1]] == [STAGES[kind].step_kind]
    assert walker.state["stage"] == stage + 1


def test_a_practice_answer_is_stored_typed_with_its_labels_and_verdict(ctx):
    walker = Walker(ctx)
    walker.until("practice")
    step = walker.step()
    assert step.query.format == "approval"
    outcome = walker.post({"approve": False})
    (response,) = [r for r in outcome.records if isinstance(r, ResponseRecord)]
    assert response.answer == {"approve": False}
    assert response.labels == [[step.query.state.id, step.query.action, 2]]
    assert response.matches_rules is not None
    assert walker.state["practice_answers"]["approval"] == [{"approve": False}]


def test_a_query_answer_must_name_one_of_its_options(ctx):
    walker = Walker(ctx)
    walker.until("practice")
    walker.post(walker.body())
    walker.until("practice")  # the ranking practice query
    step = walker.step()
    other = next(a for a in ctx.mdp.action_names if a not in step.query.actions)
    with pytest.raises(InvalidError) as info:
        walker.post({"preferred": other})
    assert [p.field for p in info.value.problems] == ["preferred"]
    assert "is not one of the options" in info.value.problems[0].msg


def test_a_tie_is_resolved_once_the_same_way_for_the_same_participant_and_step(ctx):
    stored = []
    for _ in range(2):
        walker = Walker(ctx)
        walker.until("practice")
        walker.post(walker.body())
        walker.until("practice")
        outcome = walker.post({"tie": True})
        (response,) = [r for r in outcome.records if isinstance(r, ResponseRecord)]
        assert response.answer["tie"] is True and response.answer["tie_break"] in (
            walker.step().query.actions)
        assert len(response.labels) == 2  # resolved by the paper's rule: both actions labelled
        stored.append(response.answer)
    assert stored[0] == stored[1]


def test_a_tie_is_refused_where_the_study_does_not_offer_it():
    ctx = small_context(queries={"about_the_same": False})
    walker = Walker(ctx)
    walker.until("practice")
    walker.post(walker.body())
    walker.until("practice")
    with pytest.raises(InvalidError) as info:
        walker.post({"tie": True})
    assert [p.field for p in info.value.problems] == ["tie"]


def test_a_questionnaire_writes_one_record_per_item_and_the_ratings(ctx):
    walker = Walker(ctx)
    walker.until("questionnaire")
    step = walker.step()
    items = [item.id for item in step.questionnaire.items]
    with pytest.raises(InvalidError):
        walker.post({"answers": {items[0]: step.questionnaire.items[0].min}})  # not all items
    outcome = walker.post(walker.body())
    answers = [r for r in outcome.records if isinstance(r, QuestionnaireRecord)]
    assert [r.item for r in answers] == items
    assert set(walker.state["ratings"]["approval"]) == set(items)


def test_a_learning_stage_asks_rounds_until_its_learner_stops(ctx):
    walker = Walker(ctx)
    walker.until("learning")
    condition = walker.stage().condition
    records = []
    while walker.stage().kind == "learning":
        assert walker.step().query.iteration is not None
        records += walker.post(walker.body()).records
    iterations = [r for r in records if isinstance(r, IterationRecord)]
    (result,) = [r for r in records if isinstance(r, ConditionResultRecord)]
    assert iterations and {r.condition for r in iterations} == {condition}
    assert result.condition == condition and result.iterations == len(iterations)
    assert walker.state["results"][condition]["rollout"]["states"]
    assert sum(isinstance(r, ResponseRecord) for r in records) == result.queries


def test_the_done_step_refuses_any_answer(ctx):
    walker = Walker(ctx)
    walker.finish()
    with pytest.raises(ConflictError):
        answer_step(ctx, walker.state, walker.step().step_id, {"ack": True}, NOW)
    with pytest.raises(ValueError):
        walker.body()
