"""The end of the session: nothing to answer; the protocol's completion code and link, if any."""

from __future__ import annotations

from app.study.errors import ConflictError
from app.study.stages.base import StageKind
from app.study.steps import DoneStep


class DoneStage(StageKind):
    name = "done"
    step_kind = "done"

    def view(self, ctx, state, stage, common):
        completion = ctx.protocol.completion
        redirect = (completion.redirect_after_seconds
                    if completion.url and completion.redirect_after_seconds > 0 else None)
        return DoneStep(**common, completion_url=completion.url, completion_code=completion.code,
                        redirect_after_seconds=redirect)

    def body_model(self, ctx, state, stage, body):
        raise ConflictError("the session is complete; there is nothing to answer")
