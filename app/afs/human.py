"""The simulated human: answers every format from the true NSE labels.

As in the paper's simulated experiments (Sec. "Experiments in Simulation"), demonstrations and
corrections pick among the safe actions A*(s) by a softmax over Q: Pr(a'|s) = exp(Q(s,a')) /
sum_{a in A*} exp(Q(s,a)). Our Q is a cost-to-go (lower is better), so the softmax is over
-Q / temperature. When no offered action of a state is safe the human picks among the least
harmful ones (paper, Correction: "the human specifies an action with the least NSE"), and with
``flag_least_harmful`` says so (the answer's ``least_harmful``, which keeps that action from
being labelled acceptable). Feedback arrives with probability psi(f).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from app.afs.answers import (
    Answer,
    ApprovalAnswer,
    CorrectionAnswer,
    DemonstrationAnswer,
    LabelAnswer,
    RankingAnswer,
)
from app.afs.domains.base import TabularMDP
from app.afs.formats import Query, get_format
from app.afs.labels import Label
from app.afs.planning import plan
from app.afs.preferences import PreferenceModel


class SimulatedHuman:
    """A seeded, deterministic oracle that answers queries with typed answers.

    Parameters
    ----------
    mdp : TabularMDP
        The domain; the human knows its true labels.
    preferences : PreferenceModel
        psi(f): probability that a query round in f gets an answer.
    rng : numpy.random.Generator
        All of the human's randomness (responding or not, softmax choices, rank ties).
    temperature : float
        Softmax temperature over -Q; smaller is more decisive.
    ties : bool
        Answer "about the same" (an unresolved tie) to a Ranking of two actions with the same
        true label; otherwise (the paper's simulation) pick one of them at random.
    flag_least_harmful : bool
        Mark a correction or demonstration in a state where every offered action has an NSE as
        ``least_harmful``; otherwise (the paper's mapping) it is labelled acceptable.
    """

    def __init__(self, mdp: TabularMDP, preferences: PreferenceModel, rng: np.random.Generator,
                 temperature: float = 1.0, ties: bool = False,
                 flag_least_harmful: bool = False) -> None:
        if not temperature > 0:
            raise ValueError(f"temperature must be positive, got {temperature}")
        self.mdp = mdp
        self.preferences = preferences
        self.rng = rng
        self.temperature = temperature
        self.ties = ties
        self.flag_least_harmful = flag_least_harmful
        self._q = plan(mdp, mdp.true_penalty).q_values

    def respond(self, queries: Sequence[Query]) -> list[Answer] | None:
        """Answers to a whole batch, or None when no feedback comes (probability 1 - psi(f))."""
        if not queries:
            return []
        fmt = queries[0].format
        if self.rng.random() >= self.preferences.psi[fmt]:  # Alg. 2 l.6: received w.p. psi(f*)
            return None
        return [self.answer(q) for q in queries]

    def answer(self, query: Query) -> Answer:
        """The typed answer to one query (``to_json`` gives what the web client would post)."""
        return get_format(query.format).answer(query, self._choose(query))

    def _choose(self, query: Query) -> Answer:
        s, labels = query.state, self.mdp.true_labels
        if query.format == "approval":
            return ApprovalAnswer(bool(labels[s, query.action] == Label.SAFE))
        if query.format == "annotated_approval":
            return LabelAnswer(Label(int(labels[s, query.action])))
        if query.format in ("correction", "annotated_correction"):
            robot_label = labels[s, query.action]
            if robot_label == Label.SAFE:
                return CorrectionAnswer(None)
            choice = self.safe_choice(s, query.options)
            severity = Label(int(robot_label)) if query.format == "annotated_correction" else None
            return CorrectionAnswer(choice, severity, self._least_harmful(s, query.options))
        if query.format == "ranking":
            return self._rank(s, query.options)
        if query.format == "dam":
            choice = self.safe_choice(s, query.options)
            return DemonstrationAnswer(choice, self._least_harmful(s, query.options))
        raise ValueError(f"the simulated human cannot answer format {query.format!r}")

    def safe_choice(self, state: int, options: Sequence[int]) -> int:
        """Softmax over -Q / temperature among the least harmful (ideally safe) options."""
        options = np.asarray(options)
        severity = self.mdp.true_labels[state, options]
        candidates = options[severity == severity.min()]
        utilities = -self._q[state, candidates] / self.temperature
        weights = np.exp(utilities - utilities.max())
        return int(self.rng.choice(candidates, p=weights / weights.sum()))

    def _least_harmful(self, state: int, options: Sequence[int]) -> bool:
        """Whether to say the choice is only the least harmful (every offered action has an
        NSE), when the human is asked to say so."""
        return bool(self.flag_least_harmful
                    and (self.mdp.true_labels[state, list(options)] > 0).all())

    def _rank(self, state: int, options: Sequence[int]) -> RankingAnswer:
        """The safer of two actions; equal labels: a tie, or a coin flip (the paper's rule)."""
        severity = self.mdp.true_labels[state, list(options)]
        best = [a for a, sev in zip(options, severity, strict=True) if sev == severity.min()]
        if len(best) == 1:
            return RankingAnswer(int(best[0]))
        if self.ties:
            return RankingAnswer(None, tie=True)
        return RankingAnswer(int(self.rng.choice(best)))
