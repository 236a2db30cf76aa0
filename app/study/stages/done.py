"""The end of the session: nothing to answer; how it ended, and that outcome's code and link."""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import Field

from app.study.errors import ConflictError
from app.study.stages.base import StageKind
from app.study.steps import StepBase
from app.study.wording import OUTCOMES

NOTHING_TO_ANSWER = "the session is complete; there is nothing to answer"


class DoneStep(StepBase):
    """The end; on a recruitment platform its completion code and where to send the person."""

    kind: Literal["done"] = "done"
    codebook: ClassVar[str] = "the end"
    outcome: Literal["completed", "no_consent", "screened_out", "timed_out"] = Field(
        default="completed", description="how the session ended")
    message: str = Field(default="", description="what the page says of the outcome")
    completion_url: str | None
    completion_code: str | None = Field(default=None, description="the code the participant "
                                        "submits on the recruitment platform")
    redirect_after_seconds: float | None = Field(
        default=None, description="send the participant to completion_url after this long "
        "(None: no automatic redirect)")


class DoneStage(StageKind):
    name = "done"
    step_model = DoneStep

    def view(self, ctx, state, stage, common):
        completion = ctx.protocol.completion
        outcome = state.get("outcome") or "completed"
        code, url = completion.of(outcome)
        redirect = (completion.redirect_after_seconds
                    if url and completion.redirect_after_seconds > 0 else None)
        return DoneStep(**common, outcome=outcome, message=ctx.gettext(OUTCOMES[outcome]),
                        completion_url=url, completion_code=code,
                        redirect_after_seconds=redirect)

    def body_model(self, ctx, state, stage, body):
        raise ConflictError(NOTHING_TO_ANSWER)

    def bot_answer(self, step, bot):
        raise ValueError(NOTHING_TO_ANSWER)
