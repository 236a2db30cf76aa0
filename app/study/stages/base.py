"""What every stage kind declares and provides to the step machine, and the helpers they share.

A stage kind is one unit (as an oTree page is): its module declares the model of the step it
shows (``step_model``, whose ``kind`` also names the page renderer), the models of the bodies
it accepts (``answer_models``), how the step is built (``view``), how an answer is handled
(``answer``) and how the simulated participant answers it (``bot_answer``). The registry
(``app.study.stages``) derives every table from these declarations.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

from app.study.bodies import Ack, ClientTiming
from app.study.context import SessionContext
from app.study.plan import Stage
from app.study.records import Record
from app.study.steps import StepBase

if TYPE_CHECKING:
    from app.study.bot import ParticipantBot

#: The saved session state (JSON); its keys are listed in ``app.study.machine``.
State = dict[str, Any]


@dataclass
class Turn:
    """What answering a stage's step did: the records to store, whether the session moves
    on to the next stage (a learning stage stays until its learner stops), and whether it
    ends here with another outcome than completed (``no_consent``, ``screened_out``)."""

    records: list[Record] = field(default_factory=list)
    advance: bool = True
    end: str | None = None


class StageKind:
    """One kind of stage: the step it shows, how its answer is handled, what it records.

    ``view`` builds the step from the fields every step has (``common``: step id, phase,
    condition, progress, served time). ``body_model`` names the one of ``answer_models`` the
    posted body is validated with (once, by the step machine); ``answer`` takes that validated
    body, updates the (copied) state in place and returns the records; it raises
    ``InvalidError`` (422) before changing anything. ``enter`` runs when the cursor reaches the
    stage.
    """

    #: The outline's name of the kind (``app.study.plan``).
    name: ClassVar[str]
    #: The model of the step it shows; its ``kind`` is the renderer the page draws it with.
    step_model: ClassVar[type[StepBase]]
    #: Every body it accepts (the step endpoint documents their union).
    answer_models: ClassVar[tuple[type[ClientTiming], ...]] = ()

    @property
    def step_kind(self) -> str:
        """The ``kind`` of its steps: also the name of their page renderer."""
        return step_kind_of(self.step_model)

    def view(self, ctx: SessionContext, state: Mapping[str, Any], stage: Stage,
             common: dict[str, Any]) -> StepBase:
        raise NotImplementedError

    def body_model(self, ctx: SessionContext, state: Mapping[str, Any], stage: Stage,
                   body: Mapping[str, Any]) -> type[ClientTiming]:
        raise NotImplementedError

    def answer(self, ctx: SessionContext, state: State, stage: Stage, body: Any) -> Turn:
        raise NotImplementedError

    def enter(self, ctx: SessionContext, state: State, stage: Stage) -> list[Record]:
        return []

    def bot_answer(self, step: Any, bot: ParticipantBot) -> dict[str, Any]:
        """The body the simulated participant posts for ``step`` (a ``step_model``)."""
        raise NotImplementedError


def step_kind_of(model: type[StepBase]) -> str:
    return model.model_fields["kind"].default


class AcknowledgedStage(StageKind):
    """A page the participant reads or watches and confirms with ``{"ack": true}``."""

    answer_models = (Ack,)

    def body_model(self, ctx, state, stage, body):
        return Ack

    def answer(self, ctx: SessionContext, state: State, stage: Stage, body: Any) -> Turn:
        return Turn()

    def bot_answer(self, step, bot):
        return {"ack": True}
