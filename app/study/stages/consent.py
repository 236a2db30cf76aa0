"""The consent page: the protocol's consent text, confirmed by the participant."""

from __future__ import annotations

from typing import ClassVar, Literal

from app.study.stages.base import AcknowledgedStage
from app.study.steps import StepBase


class ConsentStep(StepBase):
    kind: Literal["consent"] = "consent"
    codebook: ClassVar[str] = "the consent page"
    title: str
    text: str


class ConsentStage(AcknowledgedStage):
    name = "consent"
    step_model = ConsentStep

    def view(self, ctx, state, stage, common):
        return ConsentStep(**common, title=ctx.protocol.title, text=ctx.protocol.consent)
