"""What answering a step writes: one typed record per row of the study's research tables.

The step machine returns these; the database layer maps each kind onto its table
(``app.db.crud``, one mapper per record). ``phase``, ``condition`` and ``order_position`` (the
condition's place in the participant's order) are common to all of them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True, kw_only=True)
class Record:
    phase: str | None = None
    condition: str | None = None
    order_position: int | None = None


@dataclass(frozen=True, kw_only=True)
class StepRecord(Record):
    """When a step was sent and answered (server clock), and when the page showed it and it
    was answered by the participant's clock (ISO 8601; None when the page did not say)."""

    step_id: int
    kind: str
    served_at: str
    answered_at: str
    client_time_ms: float | None
    client_shown_at: str | None = None
    client_answered_at: str | None = None


@dataclass(frozen=True, kw_only=True)
class ResponseRecord(Record):
    """One answered (or skipped) query and the labels it wrote."""

    iteration: int | None
    format: str
    state: int
    cell: list[int]
    action: str | None
    options: list[str]
    answer: dict[str, Any] | None  # the canonical JSON of the typed answer; None = skipped
    labels: list[list[Any]]  # [state, action name, label code] per label written
    matches_rules: bool | None = None  # practice: whether the answer fits the rules

    @property
    def skipped(self) -> bool:
        return self.answer is None


@dataclass(frozen=True, kw_only=True)
class QuestionnaireRecord(Record):
    """One item of one questionnaire (the long format of the exports).

    ``value`` is a number's value, a choice's option number (1-based) or how many options a
    multi ticked; ``text`` a choice's option, a multi's options (as a JSON list) or a text's
    text. ``attention_failed`` is None unless the item is an attention check."""

    format: str | None
    timing: str | None  # before / after a condition
    questionnaire: str
    instrument: str
    item: str
    value: float | None
    text: str | None = None
    attention_failed: bool | None = None


@dataclass(frozen=True, kw_only=True)
class PreferenceRecord(Record):
    """The participant's feedback preference model D (psi, C) and RI's beta, per format."""

    format: str
    psi: float
    cost: float
    beta: float
    source: str


@dataclass(frozen=True, kw_only=True)
class IterationRecord(Record):
    """One learner round: its t, format, whether feedback came, the budget left and the rest
    of the learner's record of it (utilities, V_f, n_f, critical states, divergences)."""

    t: int
    format: str
    received: bool
    budget: float
    detail: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, kw_only=True)
class ConditionResultRecord(Record):
    """A condition's learned policy evaluated on the true NSE penalty (the paper's H1)."""

    strategy: str
    mean_penalty: float
    mean_mild: float
    mean_severe: float
    mean_cost: float
    budget_used: float
    iterations: int
    queries: int
    detail: dict[str, Any] = field(default_factory=dict)
