"""The consent page: the protocol's consent text, agreed to (``{"ack": true}``) or declined
(``{"decline": true}``: the session ends as ``no_consent``, nothing but the decline kept)."""

from __future__ import annotations

from typing import ClassVar, Literal

from app.study.bodies import Ack, Decline
from app.study.stages.base import AcknowledgedStage, Turn
from app.study.steps import StepBase


class ConsentStep(StepBase):
    kind: Literal["consent"] = "consent"
    codebook: ClassVar[str] = "the consent page"
    title: str
    text: str


class ConsentStage(AcknowledgedStage):
    name = "consent"
    step_model = ConsentStep
    answer_models = (Ack, Decline)

    def body_model(self, ctx, state, stage, body):
        return Decline if "decline" in body else Ack

    def answer(self, ctx, state, stage, body):
        return Turn(end="no_consent") if isinstance(body, Decline) else Turn()

    def view(self, ctx, state, stage, common):
        return ConsentStep(**common, title=ctx.protocol.title, text=ctx.protocol.consent)
