"""A questionnaire page: every item answered on its scale, one record per item."""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import Field

from app.study.bodies import QuestionnaireAnswers
from app.study.errors import InvalidError
from app.study.questionnaires import QuestionnaireError, get_questionnaire, validate_answers
from app.study.records import QuestionnaireRecord
from app.study.stages.base import StageKind, Turn
from app.study.steps import QuestionnaireView, RolloutView, StepBase


class QuestionnaireStep(StepBase):
    kind: Literal["questionnaire"] = "questionnaire"
    codebook: ClassVar[str] = "a questionnaire"
    questionnaire: QuestionnaireView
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
        # The closing comparison shows each condition's run again beside its ratings.
        rollouts = ({c: state["results"][c]["rollout"] for c in stage.context["conditions"]
                     if c in state["results"]} if stage.phase == "closing" else None)
        return QuestionnaireStep(**common, questionnaire=QuestionnaireView(
            **questionnaire_of(ctx, stage).to_dict()), rollouts=rollouts or None)

    def body_model(self, ctx, state, stage, body):
        return QuestionnaireAnswers

    def bot_answer(self, step, bot):
        return {"answers": {item.id: bot.scale_value(item) for item in step.questionnaire.items}}

    def answer(self, ctx, state, stage, body: QuestionnaireAnswers):
        questionnaire = questionnaire_of(ctx, stage)
        try:
            values = validate_answers(questionnaire, body.answers)
        except QuestionnaireError as exc:
            raise InvalidError.at(exc.field, exc.message) from None
        if stage.questionnaire == "format_ratings":
            state["ratings"][stage.format] = dict(values)
        return Turn([QuestionnaireRecord(
            phase=stage.phase, condition=stage.condition,
            order_position=stage.context.get("position"), format=stage.format,
            timing=stage.context.get("when"), questionnaire=questionnaire.id,
            instrument=questionnaire.instrument, item=item, value=float(value))
            for item, value in values.items()])
