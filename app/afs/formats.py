"""The six feedback formats: what is asked in the critical states and which labels an answer writes.

Each format is a small object with two jobs, following the paper's "Feedback Formats Studied" and
"Mapping feedback data to NSE severity labels":

1. ``make_queries`` turns a set of critical states Omega into concrete queries;
2. ``labels`` turns a (validated) answer into (state, action, label) triples.

Answers are plain dicts in the study server's JSON contract (action *names*, label *names*), so the
web layer and the simulated human go through exactly the same parsing and mapping code.
Acceptable actions map to l_a; unacceptable ones to l_h unless the answer says how severe they are.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.afs.domains.base import TabularMDP
from app.afs.labels import LABEL_NAMES, Label, label_from_name

LabelTriple = tuple[int, int, Label]


class AnswerError(ValueError):
    """An answer that does not fit its query; ``field`` names the offending key."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


@dataclass(frozen=True)
class Query:
    """One question to the human about one critical state.

    ``action`` is the robot's action where the format has one (the action to approve, the
    policy's action to correct, or, for DAM, the policy action the demonstration is compared
    with; DAM does not show it). ``options`` are the actions the person may choose from.
    """

    format: str
    state: int
    action: int | None
    options: tuple[int, ...]

    def to_dict(self) -> dict[str, Any]:
        return {"format": self.format, "state": self.state, "action": self.action,
                "options": list(self.options)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Query:
        action = data["action"]
        return cls(format=data["format"], state=int(data["state"]),
                   action=None if action is None else int(action),
                   options=tuple(int(a) for a in data["options"]))


def _valid(mdp: TabularMDP, state: int) -> np.ndarray:
    return np.flatnonzero(mdp.valid_actions[state])


def _unacceptable_others(mdp: TabularMDP, state: int, keep: Sequence[int]) -> list[LabelTriple]:
    """Every valid action of ``state`` not in ``keep``, labelled l_h."""
    return [(state, int(a), Label.SEVERE) for a in _valid(mdp, state) if a not in keep]


class FeedbackFormat:
    """Base class: subclasses set ``name``, ``title``, and implement the two mappings."""

    name: str = ""
    title: str = ""
    #: Whether the query shows the robot's own action to the person.
    shows_robot_action: bool = True

    def make_queries(self, states: Sequence[int], mdp: TabularMDP, policy: np.ndarray,
                     rng: np.random.Generator) -> list[Query]:
        """One query per critical state."""
        return [self._query(int(s), mdp, policy, rng) for s in states]

    def _query(self, state: int, mdp: TabularMDP, policy: np.ndarray,
               rng: np.random.Generator) -> Query:
        raise NotImplementedError

    def parse_answer(self, query: Query, answer: Mapping[str, Any], mdp: TabularMDP) -> dict:
        """Validate a raw answer and return it normalised (action indices, Label values).

        Raises
        ------
        AnswerError
            Naming the field that is missing, of the wrong type or out of range.
        """
        raise NotImplementedError

    def labels(self, query: Query, answer: Mapping[str, Any], mdp: TabularMDP) -> list[LabelTriple]:
        """The (state, action, label) triples a raw answer writes into p."""
        raise NotImplementedError

    # -- shared parsing helpers -------------------------------------------------------------
    @staticmethod
    def _require(answer: Mapping[str, Any], field: str) -> Any:
        if not isinstance(answer, Mapping):
            raise AnswerError("answer", "must be an object")
        if field not in answer:
            raise AnswerError(field, "is required")
        return answer[field]

    @staticmethod
    def _action(answer: Mapping[str, Any], field: str, query: Query, mdp: TabularMDP) -> int:
        value = FeedbackFormat._require(answer, field)
        if not isinstance(value, str):
            raise AnswerError(field, "must be an action name")
        allowed = [mdp.action_names[a] for a in query.options]
        if value not in allowed:
            raise AnswerError(field, f"{value!r} is not one of the options {allowed}")
        return mdp.action_index(value)

    @staticmethod
    def _label(answer: Mapping[str, Any], field: str,
               allowed: Sequence[str] = LABEL_NAMES) -> Label:
        value = FeedbackFormat._require(answer, field)
        if value not in allowed:
            raise AnswerError(field, f"must be one of {list(allowed)}")
        return label_from_name(value)

    @staticmethod
    def _bool(answer: Mapping[str, Any], field: str) -> bool:
        value = FeedbackFormat._require(answer, field)
        if not isinstance(value, bool):
            raise AnswerError(field, "must be true or false")
        return value


class _ApprovalQueries(FeedbackFormat):
    """Approval-style queries: a random action in each critical state (paper: "randomly selects
    N state-action pairs from all possible actions in critical states")."""

    def _query(self, state, mdp, policy, rng):
        valid = _valid(mdp, state)
        return Query(self.name, state, int(rng.choice(valid)), tuple(int(a) for a in valid))


class Approval(_ApprovalQueries):
    name, title = "approval", "Approval"

    def parse_answer(self, query, answer, mdp):
        return {"approve": self._bool(answer, "approve")}

    def labels(self, query, answer, mdp):
        approve = self.parse_answer(query, answer, mdp)["approve"]
        # Approved -> l_a, disapproved -> l_h (severity unknown).
        return [(query.state, query.action, Label.SAFE if approve else Label.SEVERE)]


class AnnotatedApproval(_ApprovalQueries):
    name, title = "annotated_approval", "Annotated Approval"

    def parse_answer(self, query, answer, mdp):
        return {"label": self._label(answer, "label")}

    def labels(self, query, answer, mdp):
        # The human states the severity of a disapproved action directly.
        return [(query.state, query.action, self.parse_answer(query, answer, mdp)["label"])]


class Correction(FeedbackFormat):
    """The robot shows its policy action; the human accepts it or intervenes with a safe one."""

    name, title = "correction", "Correction"

    def _query(self, state, mdp, policy, rng):
        valid = _valid(mdp, state)
        return Query(self.name, state, int(policy[state]), tuple(int(a) for a in valid))

    def parse_answer(self, query, answer, mdp):
        if not isinstance(answer, Mapping):
            raise AnswerError("answer", "must be an object")
        if answer.get("accept") is True and "correction" not in answer:
            return {"correction": None}
        if "accept" in answer and answer["accept"] is not True:
            raise AnswerError("accept", "must be true (send a correction to reject the action)")
        correction = self._action(answer, "correction", query, mdp)
        return {"correction": None if correction == query.action else correction}

    def labels(self, query, answer, mdp):
        correction = self.parse_answer(query, answer, mdp)["correction"]
        if correction is None:
            return [(query.state, query.action, Label.SAFE)]
        # Interrupted: the correction is acceptable, every other action unacceptable.
        return [(query.state, correction, Label.SAFE),
                *_unacceptable_others(mdp, query.state, keep=(correction,))]


class AnnotatedCorrection(Correction):
    """Correction plus the severity of the robot's unacceptable action."""

    name, title = "annotated_correction", "Annotated Correction"

    def parse_answer(self, query, answer, mdp):
        parsed = super().parse_answer(query, answer, mdp)
        if parsed["correction"] is not None:
            parsed["severity"] = self._label(answer, "severity", allowed=LABEL_NAMES[1:])
        return parsed

    def labels(self, query, answer, mdp):
        parsed = self.parse_answer(query, answer, mdp)
        if parsed["correction"] is None:
            return [(query.state, query.action, Label.SAFE)]
        keep = (parsed["correction"], query.action)
        return [(query.state, parsed["correction"], Label.SAFE),
                (query.state, query.action, parsed["severity"]),
                *_unacceptable_others(mdp, query.state, keep=keep)]


class Ranking(FeedbackFormat):
    """Two random actions of a critical state; the safer one is l_a, the other l_h."""

    name, title = "ranking", "Ranking"
    shows_robot_action = False

    def _query(self, state, mdp, policy, rng):
        valid = _valid(mdp, state)
        pair = rng.choice(valid, size=2, replace=False) if len(valid) > 1 else valid[:1]
        return Query(self.name, state, None, tuple(int(a) for a in pair))

    def parse_answer(self, query, answer, mdp):
        return {"preferred": self._action(answer, "preferred", query, mdp)}

    def labels(self, query, answer, mdp):
        preferred = self.parse_answer(query, answer, mdp)["preferred"]
        return [(query.state, a, Label.SAFE if a == preferred else Label.SEVERE)
                for a in query.options]


class DemoActionMismatch(FeedbackFormat):
    """The human demonstrates a safe action; the robot compares it with its policy action.

    The demonstrated action is labelled l_a; the robot's action is l_a when it matches and l_h
    when it does not (the paper: "All mismatched robot's actions are labeled as unacceptable").
    """

    name, title = "dam", "Demo-Action Mismatch"
    shows_robot_action = False

    def _query(self, state, mdp, policy, rng):
        valid = _valid(mdp, state)
        return Query(self.name, state, int(policy[state]), tuple(int(a) for a in valid))

    def parse_answer(self, query, answer, mdp):
        return {"demonstration": self._action(answer, "demonstration", query, mdp)}

    def labels(self, query, answer, mdp):
        demo = self.parse_answer(query, answer, mdp)["demonstration"]
        if demo == query.action:
            return [(query.state, demo, Label.SAFE)]
        return [(query.state, demo, Label.SAFE), (query.state, query.action, Label.SEVERE)]


FORMATS: dict[str, FeedbackFormat] = {
    f.name: f
    for f in (Approval(), AnnotatedApproval(), Correction(), AnnotatedCorrection(), Ranking(),
              DemoActionMismatch())
}
FORMAT_NAMES = tuple(FORMATS)


def get_format(name: str) -> FeedbackFormat:
    """The format object called ``name``."""
    try:
        return FORMATS[name]
    except KeyError:
        raise ValueError(
            f"unknown feedback format {name!r}; expected one of {FORMAT_NAMES}") from None
