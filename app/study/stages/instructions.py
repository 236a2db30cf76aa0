"""An instruction page of the protocol (``instructions[index]``)."""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import Field

from app.study.stages.base import AcknowledgedStage
from app.study.steps import PictureView, StepBase


class InstructionsStep(StepBase):
    """An instruction page, or the tutorial of a feedback format (``format`` set)."""

    kind: Literal["instructions"] = "instructions"
    codebook: ClassVar[str] = "an instruction or tutorial page"
    title: str
    text: str
    format: str | None = None
    pictures: list[PictureView] = Field(default_factory=list,
                                        description="what the robot's clips look like: its "
                                                    "obstacles, and a collision")


class InstructionsStage(AcknowledgedStage):
    name = "instructions"
    step_model = InstructionsStep

    def view(self, ctx, state, stage, common):
        page = ctx.protocol.instructions[stage.index]
        pictures = [PictureView(url=p.url, caption=p.caption, duration_ms=p.duration_ms)
                    for p in ctx.clips.tutorial] if page.pictures else []
        return InstructionsStep(**common, title=page.title, text=page.text, pictures=pictures)
