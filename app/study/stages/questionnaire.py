"""A questionnaire page: every item answered as its type asks, one record per item answered.

An attention check's failure is recorded with its answer and counted in the state
(``attention_failures``); ``screening.screen_out_after`` failures end the session as
``screened_out``.
"""

from __future__ import annotations

import json
from typing import ClassVar, Literal

from pydantic import Field

from app.study.bodies import QuestionnaireAnswers
from app.study.errors import InvalidError
from app.study.i18n import gettext_for
from app.study.items import Item, QuestionnaireError, Value, validate_answers
from app.study.questionnaires import get_questionnaire
from app.study.records import QuestionnaireRecord
from app.study.stages.base import StageKind, Turn
from app.study.steps import QuestionnaireView, RolloutView, StepBase


class QuestionnaireStep(StepBase):
    kind: Literal["questionnaire"] = "questionnaire"
    codebook: ClassVar[str] = "a questionnaire"
    questionnaire: QuestionnaireView
    after_consent: bool = Field(default=False, description="asked right after consent "
                                "(questionnaires.after_consent), before the instructions")
    rollouts: dict[str, RolloutView] | None = Field(
        default=None, description="the closing comparison: each condition's run again, by "
                                  "condition name")


def questionnaire_of(ctx, stage):
    return get_questionnaire(stage.questionnaire, ctx.protocol, stage.context)


class QuestionnaireStage(StageKind):
    name = "questionnaire"
    step_model = QuestionnaireStep
    answer_models = (QuestionnaireAnswers,)

    def view(self, ctx, state, stage, common):
        # The closing comparison shows each condition's run again beside its ratings (items
        # "<condition>_..."); a closing questionnaire without such items shows no run.
        questionnaire = questionnaire_of(ctx, stage).to_dict()
        ids = [item["id"] for item in questionnaire["items"]]
        rollouts = ({c: state["results"][c]["rollout"] for c in stage.context["conditions"]
                     if c in state["results"] and any(i.startswith(f"{c}_") for i in ids)}
                    if stage.phase == "closing" else None)
        return QuestionnaireStep(**common, questionnaire=QuestionnaireView(
            **questionnaire), rollouts=rollouts or None,
            after_consent=stage.context.get("when") == "after_consent")

    def body_model(self, ctx, state, stage, body):
        return QuestionnaireAnswers

    def bot_answer(self, step, bot):
        return {"answers": {item.id: bot.item_value(item) for item in step.questionnaire.items
                            if item.required or item.type != "text"}}

    def answer(self, ctx, state, stage, body: QuestionnaireAnswers):
        questionnaire = questionnaire_of(ctx, stage)
        try:
            values = validate_answers(questionnaire, body.answers,
                                      gettext_for(ctx.protocol.language))
        except QuestionnaireError as exc:
            raise InvalidError.at(exc.field, exc.message) from None
        if stage.questionnaire == "format_ratings":
            state["ratings"][stage.format] = dict(values)
        items = {item.id: item for item in questionnaire.items}
        records = [QuestionnaireRecord(
            phase=stage.phase, condition=stage.condition,
            order_position=stage.context.get("position"), format=stage.format,
            timing=stage.context.get("when"), questionnaire=questionnaire.id,
            instrument=questionnaire.instrument, item=item_id, **stored(items[item_id], value))
            for item_id, value in values.items()]
        failed = sum(1 for r in records if r.attention_failed)
        if not failed:
            return Turn(records)
        state["attention_failures"] = state.get("attention_failures", 0) + failed
        limit = ctx.protocol.screening.screen_out_after
        return Turn(records, end="screened_out" if limit is not None and
                    state["attention_failures"] >= limit else None)


def stored(item: Item, value: Value) -> dict[str, object]:
    """The record's ``value``, ``text`` and ``attention_failed`` of one checked answer."""
    attention = None if item.attention is None else item.failed_attention(value)
    if isinstance(value, float):
        return {"value": value, "attention_failed": attention}
    if isinstance(value, list):
        return {"value": float(len(value)),
                "text": json.dumps([item.key_of(v) for v in value], ensure_ascii=False)}
    if item.type == "choice":
        return {"value": float(item.options.index(value) + 1), "text": item.key_of(value),
                "attention_failed": attention}
    return {"value": None, "text": value}
