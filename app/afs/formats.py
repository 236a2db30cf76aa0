"""The six feedback formats: what is asked in the critical states and which labels an answer writes.

Each format is a small object with three jobs, following the paper's "Feedback Formats Studied"
and "Mapping feedback data to NSE severity labels":

1. ``make_queries`` turns a set of critical states Omega into concrete queries;
2. ``answer`` takes a typed :class:`~app.afs.answers.Answer` (built where the answer is given:
   the study's body models, the simulated human) and gives its one normal form;
3. ``labels`` turns a typed answer into (state, action, label) triples, deterministically.

Nothing here validates an answer's JSON: it is validated once, where it arrives, into its typed
form (``load_answer`` reads back a stored one), and the web layer, the simulated human and
the learner share the same mapping code.
Acceptable actions map to l_a; unacceptable ones to l_h unless the answer says how severe
they are. A query offers the valid actions of its state, or only those that move the robot
(``actions="moving"``: no move into a wall, which leaves the robot where it is).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from app.afs.answers import (
    ANSWER_TYPES,
    TIE_RULES,
    Answer,
    AnswerError,
    ApprovalAnswer,
    CorrectionAnswer,
    DemonstrationAnswer,
    LabelAnswer,
    RankingAnswer,
    resolve_tie,
)
from app.afs.domains.base import TabularMDP
from app.afs.labels import Label
from app.afs.planning import Plan
from app.afs.query import Query

__all__ = ["ANSWER_TYPES", "Answer", "AnswerError", "ApprovalAnswer", "CorrectionAnswer",
           "DemonstrationAnswer", "FORMATS", "FORMAT_NAMES", "FeedbackFormat", "LabelAnswer",
           "QUERY_ACTIONS", "Query", "RankingAnswer", "TIE_RULES", "get_format",
           "offered_actions", "option_index", "resolve_tie"]

LabelTriple = tuple[int, int, Label]
#: Which actions a query may offer (see :func:`offered_actions`).
QUERY_ACTIONS = ("moving", "all")


def offered_actions(mdp: TabularMDP, state: int, actions: str = "moving") -> np.ndarray:
    """The actions a query about ``state`` offers, in index order.

    Parameters
    ----------
    actions : {"moving", "all"}, default "moving"
        ``"all"``: every valid action; ``"moving"``: only those whose intended successor is
        another state (``TabularMDP.moving_actions``). When a state has no moving action at all
        (only absorbing goal states, which are never queried) its valid actions are offered.
    """
    return _offered_table(mdp, actions)[state]


def _offered_table(mdp: TabularMDP, actions: str) -> list[np.ndarray]:
    """``offered_actions`` of every state, computed once per domain (domains are immutable)."""
    tables = mdp.__dict__.setdefault("_offered_actions", {})
    if actions not in tables:
        if actions not in QUERY_ACTIONS:
            raise ValueError(f"actions must be one of {QUERY_ACTIONS}, got {actions!r}")
        valid = [np.flatnonzero(row) for row in mdp.valid_actions]
        if actions == "moving":
            moving = [np.flatnonzero(row) for row in mdp.moving_actions]
            valid = [m if len(m) else v for m, v in zip(moving, valid, strict=True)]
        for row in valid:
            row.setflags(write=False)
        tables[actions] = valid
    return tables[actions]


# -- formats ------------------------------------------------------------------------------------
class FeedbackFormat:
    """Base class: subclasses set ``name``, ``title``, ``answer_kind`` and implement its two
    jobs (``_query``, ``_labels``); an answer arrives typed (:meth:`answer`)."""

    name: str = ""
    title: str = ""
    #: Which :class:`Answer` subclass this format's answers are.
    answer_kind: str = ""
    #: Whether the query shows the robot's own action to the person.
    shows_robot_action: bool = True

    def make_queries(self, states: Sequence[int], mdp: TabularMDP, policy: np.ndarray | Plan,
                     rng: np.random.Generator, actions: str = "moving") -> list[Query]:
        """One query per critical state.

        Parameters
        ----------
        states : sequence of int
            The critical states Omega.
        mdp : TabularMDP
        policy : ndarray of int or Plan
            The robot's policy, for the formats that show or compare its action. If its action
            is not offered (a move into a wall when only moving actions are), the robot's
            action is the offered one the plan ranks best (a :class:`Plan`), else the first.
        rng : numpy.random.Generator
            Source of the approval and ranking actions.
        actions : {"moving", "all"}, default "moving"
            Which actions a query offers (:func:`offered_actions`).
        """
        return [self._query(int(s), mdp, policy, rng, offered_actions(mdp, int(s), actions))
                for s in states]

    def answer(self, query: Query, answer: Answer, tie_rule: str = "none",
               rng: np.random.Generator | None = None) -> Answer:
        """A typed answer in its one final form, once it is checked to be of this format's
        kind: normalised (:meth:`normalize`) and an "about the same" resolved by ``tie_rule``
        (:func:`resolve_tie`, drawing from ``rng``). Called where an answer is given, and only
        there, so the learner and the label mapping take it as it is.

        Raises
        ------
        AnswerError
            When ``answer`` is of another format's kind.
        """
        if answer.kind != self.answer_kind:
            raise AnswerError("answer", f"a {answer.kind} answer does not answer a "
                                        f"{self.name} query")
        answer = self.normalize(query, answer)
        if tie_rule == "none":
            return answer
        if rng is None:
            raise ValueError(f"tie rule {tie_rule!r} needs a generator")
        return resolve_tie(query, answer, tie_rule, rng)

    def normalize(self, query: Query, answer: Answer) -> Answer:
        """The one form of an answer that can be given two ways (by default, itself)."""
        return answer

    def load_answer(self, data: Mapping[str, Any], mdp: TabularMDP) -> Answer:
        """The typed answer a stored ``Answer.to_json`` dict stands for (valid when stored)."""
        return ANSWER_TYPES[self.answer_kind].load(data, mdp)

    def labels(self, query: Query, answer: Answer, mdp: TabularMDP) -> list[LabelTriple]:
        """The (state, action, label) triples a typed answer (:meth:`answer`) writes into p."""
        return self._labels(query, answer, mdp)

    def _query(self, state: int, mdp: TabularMDP, policy: np.ndarray | Plan,
               rng: np.random.Generator, options: np.ndarray) -> Query:
        raise NotImplementedError

    def _labels(self, query: Query, answer: Any, mdp: TabularMDP) -> list[LabelTriple]:
        raise NotImplementedError


def option_index(query: Query, mdp: TabularMDP, field: str, name: str) -> int:
    """The index of the action called ``name``, which must be one of the query's options."""
    allowed = [mdp.action_names[a] for a in query.options]
    if name not in allowed:
        raise AnswerError(field, f"{name!r} is not one of the options {allowed}")
    return mdp.action_index(name)


def _robot_action(state: int, policy: np.ndarray | Plan, options: np.ndarray) -> int:
    """The policy's action in ``state`` if offered, else the best (or first) offered one."""
    actions = policy.policy if isinstance(policy, Plan) else policy
    action = int(actions[state])
    if action in options:
        return action
    if isinstance(policy, Plan):
        return int(options[np.argmin(policy.q_values[state, options])])
    return int(options[0])


def _unacceptable_others(query: Query, keep: Sequence[int]) -> list[LabelTriple]:
    """Every offered action of the query not in ``keep``, labelled l_h."""
    return [(query.state, int(a), Label.SEVERE) for a in query.options if a not in keep]


class _ApprovalQueries(FeedbackFormat):
    """Approval-style queries: a random action in each critical state (paper: "randomly selects
    N state-action pairs from all possible actions in critical states")."""

    def _query(self, state, mdp, policy, rng, options):
        return Query(self.name, state, int(rng.choice(options)), tuple(int(a) for a in options))


class Approval(_ApprovalQueries):
    name, title, answer_kind = "approval", "Approval", "approval"

    def _labels(self, query, answer, mdp):
        # Approved -> l_a, disapproved -> l_h (severity unknown).
        return [(query.state, query.action, Label.SAFE if answer.approve else Label.SEVERE)]


class AnnotatedApproval(_ApprovalQueries):
    name, title = "annotated_approval", "Annotated Approval"
    answer_kind = "label"

    def _labels(self, query, answer, mdp):
        # The human states the severity of a disapproved action directly.
        return [(query.state, query.action, answer.label)]


class Correction(FeedbackFormat):
    """The robot shows its policy action; the human accepts it or intervenes with a safe one.

    ``"least_harmful": true`` says every offered action has an NSE ("the human specifies an
    action with the least NSE"): the correction is then not labelled acceptable.
    """

    name, title, answer_kind = "correction", "Correction", "correction"

    def _query(self, state, mdp, policy, rng, options):
        return Query(self.name, state, _robot_action(state, policy, options),
                     tuple(int(a) for a in options))

    def normalize(self, query, answer):
        """Correcting to the robot's own action is accepting it, unless the answer says it is
        only the least harmful of actions that all have an NSE."""
        if answer.correction == query.action and not answer.least_harmful:
            return CorrectionAnswer(None)
        return answer

    def _labels(self, query, answer, mdp):
        if answer.correction is None:
            return [(query.state, query.action, Label.SAFE)]
        # Interrupted: the correction is acceptable, every other action unacceptable.
        return [*self._chosen(query, answer),
                *_unacceptable_others(query, keep=(answer.correction,))]

    @staticmethod
    def _chosen(query: Query, answer: CorrectionAnswer) -> list[LabelTriple]:
        """The correction labelled acceptable, unless it is only the least harmful action."""
        return [] if answer.least_harmful else [(query.state, answer.correction, Label.SAFE)]


class AnnotatedCorrection(Correction):
    """Correction plus the severity of the robot's unacceptable action."""

    name, title = "annotated_correction", "Annotated Correction"

    def _labels(self, query, answer, mdp):
        if answer.correction is None:
            return [(query.state, query.action, Label.SAFE)]
        severity = answer.severity if answer.severity is not None else Label.SEVERE
        keep = (answer.correction, query.action)
        return [*self._chosen(query, answer), (query.state, query.action, severity),
                *_unacceptable_others(query, keep=keep)]


class Ranking(FeedbackFormat):
    """Two random actions of a critical state; the safer one is l_a, the other l_h.

    "About the same" (``{"tie": true}``) writes no labels until it is resolved
    (:func:`resolve_tie`); a resolved tie labels like a preference.
    """

    name, title, answer_kind = "ranking", "Ranking", "ranking"
    shows_robot_action = False

    def _query(self, state, mdp, policy, rng, options):
        pair = rng.choice(options, size=2, replace=False) if len(options) > 1 else options[:1]
        return Query(self.name, state, None, tuple(int(a) for a in pair))

    def _labels(self, query, answer, mdp):
        if not answer.resolved:
            return []
        return [(query.state, a, Label.SAFE if a == answer.preferred else Label.SEVERE)
                for a in query.options]


class DemoActionMismatch(FeedbackFormat):
    """The human demonstrates a safe action; the robot compares it with its policy action.

    The demonstrated action is labelled l_a; the robot's action is l_a when it matches and l_h
    when it does not (the paper: "All mismatched robot's actions are labeled as unacceptable").
    A demonstration marked ``least_harmful`` is not labelled acceptable.
    """

    name, title = "dam", "Demo-Action Mismatch"
    answer_kind = "demonstration"
    shows_robot_action = False

    def _query(self, state, mdp, policy, rng, options):
        return Query(self.name, state, _robot_action(state, policy, options),
                     tuple(int(a) for a in options))

    def _labels(self, query, answer, mdp):
        demo = answer.demonstration
        shown = [] if answer.least_harmful else [(query.state, demo, Label.SAFE)]
        if demo == query.action:
            return shown
        return [*shown, (query.state, query.action, Label.SEVERE)]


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
