"""The stage kinds of a session, one module each, and every table derived from them.

Each module declares its kind (``app.study.stages.base.StageKind``): the step model it shows,
the answer models it accepts, what its step shows and what its answer does. ``STAGES`` maps
the outline's stage kinds (``app.study.plan``) to them; the step union (``Step``), the bodies
the step endpoint documents (``ANSWER_MODELS``), the page renderers (``RENDERERS``: a step's
``kind`` names its renderer in ``participant.js``), the codebook's step kinds and the simulated
participant's answers (``app.study.bot``) are all read off ``STAGES``. A new kind of stage is a
new module here plus its line in ``_KINDS``.
"""

from __future__ import annotations

from typing import Annotated, Union

from pydantic import Field

from app.study.bodies import ClientTiming
from app.study.stages.base import StageKind, Turn, step_kind_of
from app.study.stages.consent import ConsentStage
from app.study.stages.done import DoneStage
from app.study.stages.feedback import FeedbackStage
from app.study.stages.instructions import InstructionsStage
from app.study.stages.learning import LearningStage
from app.study.stages.practice import PracticeStage
from app.study.stages.questionnaire import QuestionnaireStage
from app.study.stages.rollout import RolloutStage
from app.study.stages.tutorial import TutorialStage
from app.study.steps import StepBase

_KINDS: tuple[type[StageKind], ...] = (
    ConsentStage, InstructionsStage, TutorialStage, PracticeStage, FeedbackStage, LearningStage,
    QuestionnaireStage, RolloutStage, DoneStage)

#: The outline's stage kinds, by name.
STAGES: dict[str, StageKind] = {kind.name: kind() for kind in _KINDS}


def _unique(items: list) -> tuple:
    return tuple(dict.fromkeys(items))


#: Every step model, in the order the stages declare them.
STEP_MODELS: tuple[type[StepBase], ...] = _unique([s.step_model for s in STAGES.values()])
#: A step's ``kind`` -> its model; the kinds are also the page renderers' names.
STEP_MODEL_OF: dict[str, type[StepBase]] = {step_kind_of(m): m for m in STEP_MODELS}
STEP_KINDS: tuple[str, ...] = tuple(STEP_MODEL_OF)
#: The renderers ``participant.js`` must have, one per step kind.
RENDERERS: tuple[str, ...] = STEP_KINDS
#: The stage that answers a step of each kind for the simulated participant (the first one
#: declaring it: the stages sharing a step model answer it alike).
STAGE_OF_STEP: dict[str, StageKind] = {}
for _stage in STAGES.values():
    STAGE_OF_STEP.setdefault(_stage.step_kind, _stage)
#: What a step of each kind is, for the codebook of the exports.
STEP_DESCRIPTIONS: dict[str, str] = {k: m.codebook for k, m in STEP_MODEL_OF.items()}
#: Every body the step endpoint accepts (for its documentation).
ANSWER_MODELS: tuple[type[ClientTiming], ...] = _unique(
    [m for s in STAGES.values() for m in s.answer_models])

#: What ``GET .../step`` returns: one of the step models, told apart by ``kind``.
Step = Annotated[Union[STEP_MODELS], Field(discriminator="kind")]  # noqa: UP007

__all__ = ["ANSWER_MODELS", "RENDERERS", "STAGES", "STAGE_OF_STEP", "STEP_DESCRIPTIONS",
           "STEP_KINDS", "STEP_MODELS", "STEP_MODEL_OF", "StageKind", "Step", "Turn"]
