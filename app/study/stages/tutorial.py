"""The tutorial of a feedback format, shown before its practice queries."""

from __future__ import annotations

from app.study.stages.base import AcknowledgedStage
from app.study.stages.instructions import InstructionsStep
from app.study.wording import TITLES


class TutorialStage(AcknowledgedStage):
    name = "tutorial"
    step_model = InstructionsStep

    def view(self, ctx, state, stage, common):
        _ = ctx.gettext
        title = _("Practice: {title}").format(title=_(TITLES[stage.format]))
        return InstructionsStep(**common, title=title,
                                format=stage.format,
                                text=ctx.protocol.training.tutorial.get(stage.format, ""))
