"""Typed answers: one validated answer to one query, in action indices and labels.

Whoever gives an answer builds it in this form, once: the study server's body models (from
action *names* and label *names*), the simulated human (from its choices); ``labels`` of a
format turns them into (state, action, label) triples. ``to_json`` gives the canonical JSON
form (what is stored and exported) and ``FeedbackFormat.load_answer`` reads it back without
validating again (it was valid when stored).

JSON forms per kind:

- approval: ``{"approve": bool}``
- label (Annotated Approval): ``{"label": "safe" | "mild" | "severe"}``
- correction: ``{"accept": true}`` or ``{"correction": action}`` (Annotated Correction adds
  ``"severity"``)
- ranking: ``{"preferred": action}``; "about the same": ``{"tie": true}`` (unresolved), or
  ``{"tie": true, "tie_break": action}`` once resolved by the paper's rule (the picked action
  acceptable, the other unacceptable)
- demonstration: ``{"demonstration": action}``

Correction and demonstration answers may add ``"least_harmful": true``: every offered action
has an NSE and the chosen one is only the least harmful, so it is not labelled acceptable.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from app.afs.domains.base import TabularMDP
from app.afs.labels import LABEL_NAMES, Label, label_from_name
from app.afs.query import Query

#: How an unresolved "about the same" becomes labels (see :func:`resolve_tie`).
TIE_RULES = ("none", "random")


class AnswerError(ValueError):
    """An answer that does not fit its query; ``field`` names the offending key."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


@dataclass(frozen=True)
class Answer:
    """A validated answer to one query. Subclasses hold it in action indices and labels."""

    kind: ClassVar[str] = ""

    def to_json(self, mdp: TabularMDP) -> dict[str, Any]:
        raise NotImplementedError

    @classmethod
    def load(cls, data: Mapping[str, Any], mdp: TabularMDP) -> Answer:
        raise NotImplementedError


@dataclass(frozen=True)
class ApprovalAnswer(Answer):
    kind: ClassVar[str] = "approval"
    approve: bool

    def to_json(self, mdp):
        return {"approve": self.approve}

    @classmethod
    def load(cls, data, mdp):
        return cls(bool(data["approve"]))


@dataclass(frozen=True)
class LabelAnswer(Answer):
    """Annotated Approval: the severity of the shown action."""

    kind: ClassVar[str] = "label"
    label: Label

    def to_json(self, mdp):
        return {"label": LABEL_NAMES[self.label]}

    @classmethod
    def load(cls, data, mdp):
        return cls(label_from_name(data["label"]))


@dataclass(frozen=True)
class CorrectionAnswer(Answer):
    """Correction: ``correction`` None means the robot's action was accepted. Annotated
    Correction adds the ``severity`` of the robot's action when it is corrected."""

    kind: ClassVar[str] = "correction"
    correction: int | None
    severity: Label | None = None
    least_harmful: bool = False

    def to_json(self, mdp):
        if self.correction is None:
            return {"accept": True}
        out: dict[str, Any] = {"correction": mdp.action_names[self.correction]}
        if self.severity is not None:
            out["severity"] = LABEL_NAMES[self.severity]
        if self.least_harmful:
            out["least_harmful"] = True
        return out

    @classmethod
    def load(cls, data, mdp):
        if "correction" not in data:
            return cls(None)
        severity = data.get("severity")
        return cls(mdp.action_index(data["correction"]),
                   None if severity is None else label_from_name(severity),
                   bool(data.get("least_harmful", False)))


@dataclass(frozen=True)
class RankingAnswer(Answer):
    """Ranking: ``preferred`` is the safer action; ``tie`` is "about the same".

    ``RankingAnswer(None, tie=True)`` is an unresolved tie (no labels); ``RankingAnswer(a,
    tie=True)`` a tie resolved by the paper's rule, ``a`` picked at random
    (:func:`app.afs.formats.resolve_tie`).
    """

    kind: ClassVar[str] = "ranking"
    preferred: int | None
    tie: bool = False

    def __post_init__(self) -> None:
        if self.preferred is None and not self.tie:
            raise ValueError("a ranking answer without a preferred action must be a tie")

    @property
    def resolved(self) -> bool:
        """Whether the answer names an action (a preference, or a tie broken at random)."""
        return self.preferred is not None

    def to_json(self, mdp):
        if not self.tie:
            return {"preferred": mdp.action_names[self.preferred]}
        if self.preferred is None:
            return {"tie": True}
        return {"tie": True, "tie_break": mdp.action_names[self.preferred]}

    @classmethod
    def load(cls, data, mdp):
        if data.get("tie"):
            broken = data.get("tie_break")
            return cls(None if broken is None else mdp.action_index(broken), tie=True)
        return cls(mdp.action_index(data["preferred"]))


@dataclass(frozen=True)
class DemonstrationAnswer(Answer):
    kind: ClassVar[str] = "demonstration"
    demonstration: int
    least_harmful: bool = False

    def to_json(self, mdp):
        out: dict[str, Any] = {"demonstration": mdp.action_names[self.demonstration]}
        if self.least_harmful:
            out["least_harmful"] = True
        return out

    @classmethod
    def load(cls, data, mdp):
        return cls(mdp.action_index(data["demonstration"]),
                   bool(data.get("least_harmful", False)))


ANSWER_TYPES: dict[str, type[Answer]] = {c.kind: c for c in (
    ApprovalAnswer, LabelAnswer, CorrectionAnswer, RankingAnswer, DemonstrationAnswer)}


def resolve_tie(query: Query, answer: Answer, rule: str,
                rng: np.random.Generator) -> Answer:
    """An "about the same" Ranking answer resolved by ``rule``; any other answer unchanged.

    Parameters
    ----------
    query : Query
        The Ranking query the answer is for.
    answer : Answer
        A typed answer (``FeedbackFormat.answer``'s output).
    rule : {"none", "random"}
        ``"none"``: the tie stays unresolved (it writes no labels). ``"random"``: the paper's
        rule, "If both are safe or unsafe, one of them is selected at random": one option is
        drawn from ``rng`` and becomes the acceptable one, the other unacceptable.
    rng : numpy.random.Generator
        Drawn from only when a tie is resolved (one ``integers`` call).

    Returns
    -------
    Answer
        ``RankingAnswer(picked, tie=True)`` for a resolved tie, else ``answer`` itself.
    """
    if rule not in TIE_RULES:
        raise ValueError(f"tie rule must be one of {TIE_RULES}, got {rule!r}")
    if (rule == "none" or not isinstance(answer, RankingAnswer) or not answer.tie
            or answer.resolved):
        return answer
    picked = query.options[int(rng.integers(len(query.options)))]
    return RankingAnswer(int(picked), tie=True)
