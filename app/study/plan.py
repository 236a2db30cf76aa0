"""The static outline of a participant's session, derived from the protocol and their order.

A session is a list of stages; every stage but ``learning`` is exactly one step. A learning stage
expands into as many query steps as the condition's learner asks for, so it is resolved while the
session runs (``app.study.machine``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from app.study.protocol import Protocol


@dataclass(frozen=True)
class Stage:
    """One entry of the outline.

    kind is one of consent, instructions, tutorial, practice, feedback (on the practice answer
    just given), questionnaire, learning, rollout, done; ``phase`` is training, condition or
    closing (consent and instructions belong to the training phase, which opens the session).
    """

    kind: str
    phase: str
    condition: str | None = None
    format: str | None = None
    index: int = 0  # instruction page, or practice query number
    questionnaire: str | None = None
    context: dict[str, Any] = field(default_factory=dict)


def session_outline(protocol: Protocol, order: list[str]) -> list[Stage]:
    """Every stage of a session, in order, for a participant with condition ``order``."""
    stages = [Stage("consent", "training")]
    stages += [Stage("questionnaire", "training", questionnaire=q,
                     context={"when": "after_consent"})
               for q in protocol.questionnaires.after_consent]
    stages += [Stage("instructions", "training", index=i)
               for i in range(len(protocol.instructions))]
    for fmt in protocol.formats:
        stages.append(Stage("tutorial", "training", format=fmt))
        for i in range(protocol.training.practice_queries):
            stages.append(Stage("practice", "training", format=fmt, index=i))
            if protocol.training.feedback:
                stages.append(Stage("feedback", "training", format=fmt, index=i))
        stages += [Stage("questionnaire", "training", format=fmt, questionnaire=q,
                         context={"format": fmt})
                   for q in protocol.training.after_format]
    schedule = protocol.questionnaires
    for position, condition in enumerate(order):
        context = {"condition": condition, "position": position}
        stages += [Stage("questionnaire", "condition", condition, questionnaire=q,
                         context={**context, "when": "before"})
                   for q in schedule.before_condition]
        stages.append(Stage("learning", "condition", condition, context=context))
        if protocol.rollout:
            stages.append(Stage("rollout", "condition", condition, context=context))
        stages += [Stage("questionnaire", "condition", condition, questionnaire=q,
                         context={**context, "when": "after"})
                   for q in schedule.after_condition]
    stages += [Stage("questionnaire", "closing", questionnaire=q,
                     context={"conditions": list(order)}) for q in schedule.closing]
    stages.append(Stage("done", "closing"))
    return stages
