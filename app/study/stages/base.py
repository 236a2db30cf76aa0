"""What every stage kind provides to the step machine, and the helpers they share."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from app.study.bodies import Ack, ClientTiming
from app.study.context import SessionContext
from app.study.plan import Stage
from app.study.records import Record

#: The saved session state (JSON); its keys are listed in ``app.study.session``.
State = dict[str, Any]


@dataclass
class Turn:
    """What answering a stage's step did: the records to store, and whether the session moves
    on to the next stage (a learning stage stays until its learner stops)."""

    records: list[Record] = field(default_factory=list)
    advance: bool = True


class StageKind:
    """One kind of stage: the step it shows, how its answer is handled, what it records.

    ``view`` builds the step from the fields every step has (``common``: step id, phase,
    condition, progress, served time). ``body_model`` names the model the posted body is
    validated with (once, by the step machine); ``answer`` takes that validated body, updates
    the (copied) state in place and returns the records; it raises ``InvalidError`` (422)
    before changing anything. ``enter`` runs when the cursor reaches the stage.
    """

    name: ClassVar[str]
    step_kind: ClassVar[str]

    def body_model(self, ctx: SessionContext, state: Mapping[str, Any], stage: Stage,
                   body: Mapping[str, Any]) -> type[ClientTiming]:
        raise NotImplementedError

    def view(self, ctx: SessionContext, state: Mapping[str, Any], stage: Stage,
             common: dict[str, Any]) -> Any:
        raise NotImplementedError

    def answer(self, ctx: SessionContext, state: State, stage: Stage,
               body: Any) -> Turn:
        raise NotImplementedError

    def enter(self, ctx: SessionContext, state: State, stage: Stage) -> list[Record]:
        return []


class AcknowledgedStage(StageKind):
    """A page the participant reads or watches and confirms with ``{"ack": true}``."""

    def body_model(self, ctx, state, stage, body):
        return Ack

    def answer(self, ctx: SessionContext, state: State, stage: Stage, body: Any) -> Turn:
        return Turn()
