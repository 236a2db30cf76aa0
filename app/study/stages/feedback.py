"""After a practice answer (when the protocol asks for it): whether the answer matched the
rules, and why. Nothing is learned from it; the verdict is stored with the practice answer."""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import Field

from app.study.explain import judge
from app.study.stages.base import AcknowledgedStage
from app.study.stages.practice import practice_query
from app.study.stages.query import query_view, stored_answer
from app.study.steps import QueryView, StepBase


class FeedbackStep(StepBase):
    """After a practice answer: whether it matched the rules, and why."""

    kind: Literal["feedback"] = "feedback"
    codebook: ClassVar[str] = "after a practice answer: whether it matched the rules, and why"
    title: str
    query: QueryView
    answer: dict[str, object] | None = Field(description="what was answered (null: skipped)")
    matches: bool | None = Field(description="whether the answer matches the rules (null: "
                                             "skipped)")
    explanation: str = Field(description="what each move shown does, by the rules")
    expected: str = Field(description="what the rules say one would answer")


class FeedbackStage(AcknowledgedStage):
    name = "feedback"
    step_model = FeedbackStep

    def view(self, ctx, state, stage, common):
        query = practice_query(state, stage)
        given = state["practice_answers"][stage.format][stage.index]
        _ = ctx.gettext
        verdict = judge(ctx.mdp, query, stored_answer(ctx, query, given),
                        ctx.protocol.queries.about_the_same, _)
        title = (_("Skipped") if verdict.matches is None else
                 _("Your answer matches the rules") if verdict.matches else
                 _("Your answer differs from the rules"))
        return FeedbackStep(**common, title=title,
                            query=query_view(ctx, query, skippable=False),
                            answer=given, matches=verdict.matches,
                            explanation=verdict.explanation,
                            expected=verdict.expected)
