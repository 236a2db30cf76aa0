"""What a participant may post to ``POST /api/session/{token}/step/{step_id}``, typed.

Which body a step takes depends on the step (its kind, and for a query its format), so the web
layer reads the body as JSON and the step machine validates it once against the model the
current stage names (``StageKind.body_model``). Every model is strict (no unknown keys, no type
coercion, finite numbers, bounded strings), so what is stored is exactly what the contract
allows. A feedback format's body turns itself into the engine's typed ``Answer``
(:meth:`FormatBody.to_answer`): the one conversion from the web's names to action indices.

Any answer may also say when the page first showed the step and when it was answered, by the
participant's own clock: ``client_shown_ms`` and ``client_answered_ms`` (epoch milliseconds),
and ``client_time_ms`` (the time on screen).
"""

from __future__ import annotations

import math
from datetime import UTC, datetime
from typing import Annotated, Any, ClassVar, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PlainValidator,
    ValidationError,
    WithJsonSchema,
    model_validator,
)

from app.afs.answers import (
    Answer,
    ApprovalAnswer,
    CorrectionAnswer,
    DemonstrationAnswer,
    LabelAnswer,
    RankingAnswer,
)
from app.afs.domains.base import TabularMDP
from app.afs.formats import option_index
from app.afs.labels import label_from_name
from app.afs.query import Query
from app.study.errors import InvalidError, problems_of
from app.study.text import NO_NUL_SCHEMA, check_text, text

#: A day: no step is shown longer than that (a larger value is a client's bug).
MAX_CLIENT_TIME_MS = 86_400_000.0

ClientTime = Annotated[float, Field(ge=0, le=MAX_CLIENT_TIME_MS, allow_inf_nan=False)]
#: Epoch milliseconds of a client's clock: from 2001 to 2286 (a clock that is not set, at 0,
#: is refused; the page then sends no clock).
ClientClock = Annotated[float, Field(ge=1e12, le=1e13, allow_inf_nan=False)]
#: As long as the columns that keep them (``responses.action``, ``questionnaire_answers.item``).
ActionName = text(max_length=40, min_length=1)
ItemId = text(max_length=60, min_length=1)


#: The fields of an answer that say when, not what.
CLIENT_TIMING = ("client_time_ms", "client_shown_ms", "client_answered_ms")


class ClientTiming(BaseModel):
    """The timing fields of any answer, the rest ignored: what a re-posted answer is checked
    against (its other fields equal those of the answer already accepted)."""

    model_config = ConfigDict(extra="ignore", strict=True, frozen=True)

    client_time_ms: ClientTime | None = None
    client_shown_ms: ClientClock | None = None
    client_answered_ms: ClientClock | None = None

    def clocks(self) -> dict[str, float | str | None]:
        """What the step's record keeps of the client's clocks: its time on the step, and
        when the page showed the step and when it was answered (ISO 8601 UTC)."""
        return {"client_time_ms": None if self.client_time_ms is None
                else float(self.client_time_ms),
                "client_shown_at": _iso(self.client_shown_ms),
                "client_answered_at": _iso(self.client_answered_ms)}


def _iso(epoch_ms: float | None) -> str | None:
    return None if epoch_ms is None else datetime.fromtimestamp(epoch_ms / 1000, UTC).isoformat()


class _Answer(ClientTiming):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class FormatBody(_Answer):
    """The body of a query in one feedback format (``format``)."""

    format: ClassVar[str]

    def to_answer(self, query: Query, mdp: TabularMDP) -> Answer:
        """The engine's typed answer (an action named must be one of the query's options;
        ``AnswerError`` otherwise)."""
        raise NotImplementedError


class Ack(_Answer):
    """Consent, instructions, tutorials, rollouts: the participant has read or watched it."""

    ack: Literal[True]


class Decline(_Answer):
    """Consent declined: the session ends as ``no_consent``."""

    decline: Literal[True]


def _answer_value(value: Any) -> float | str | list[str]:
    """One answer's shape (what fits its item is the stage's check): one message at the item's
    path, not one per member of a union."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        if not math.isfinite(value):
            raise ValueError("expected a finite number")
        return float(value)
    if isinstance(value, str):
        if len(value) > MAX_TEXT_ANSWER:
            raise ValueError(f"at most {MAX_TEXT_ANSWER} characters")
        return check_text(value)
    if isinstance(value, list) and all(isinstance(v, str) for v in value):
        if len(value) > MAX_OPTIONS:
            raise ValueError(f"at most {MAX_OPTIONS} options")
        return [check_text(v) for v in value]
    raise ValueError("expected a number, a text or a list of texts")


MAX_TEXT_ANSWER = 5000
MAX_OPTIONS = 30
#: One item's answer: a number (scales, likert, slider, number), an option's text (choice), a
#: list of option texts (multi) or a text; each is checked against its item by the stage.
AnswerValue = Annotated[float | str | list[str], PlainValidator(_answer_value), WithJsonSchema({
    "anyOf": [{"type": "number"}, {"type": "string", "maxLength": MAX_TEXT_ANSWER,
                                   **NO_NUL_SCHEMA},
              {"type": "array", "items": {"type": "string", **NO_NUL_SCHEMA},
               "maxItems": MAX_OPTIONS}]})]


class QuestionnaireAnswers(_Answer):
    """The questionnaire's items by id (an optional item may be left out)."""

    answers: dict[ItemId, AnswerValue] = Field(max_length=100)


class Skip(_Answer):
    """No feedback on this query (allowed where the query is ``skippable``)."""

    skip: Literal[True]


class ApprovalBody(FormatBody):
    format: ClassVar[str] = "approval"
    approve: bool

    def to_answer(self, query, mdp):
        return ApprovalAnswer(self.approve)


class AnnotatedApprovalBody(FormatBody):
    format: ClassVar[str] = "annotated_approval"
    label: Literal["safe", "mild", "severe"]

    def to_answer(self, query, mdp):
        return LabelAnswer(label_from_name(self.label))


class CorrectionBody(FormatBody):
    """Accept the robot's action, or correct it with one of the query's ``actions``."""

    format: ClassVar[str] = "correction"
    accept: Literal[True] | None = None
    correction: ActionName | None = None

    @model_validator(mode="after")
    def _one_of(self) -> CorrectionBody:
        if (self.accept is None) == (self.correction is None):
            raise ValueError("send either accept: true or a correction")
        return self

    def to_answer(self, query, mdp):
        if self.correction is None:
            return CorrectionAnswer(None)
        return CorrectionAnswer(option_index(query, mdp, "correction", self.correction),
                                self._severity())

    def _severity(self):
        return None


class AnnotatedCorrectionBody(CorrectionBody):
    """As Correction; a correction also says how severe the robot's own action was."""

    format: ClassVar[str] = "annotated_correction"
    severity: Literal["mild", "severe"] | None = None

    @model_validator(mode="after")
    def _severity_with_correction(self) -> AnnotatedCorrectionBody:
        if self.correction is not None and self.severity is None:
            raise ValueError("a correction needs the severity of the robot's action")
        if self.correction is None and self.severity is not None:
            raise ValueError("severity is only given with a correction")
        return self

    def _severity(self):
        return None if self.severity is None else label_from_name(self.severity)


class RankingBody(FormatBody):
    """The safer of the two actions, or ``tie: true`` for "About the same" (where offered)."""

    format: ClassVar[str] = "ranking"
    preferred: ActionName | None = None
    tie: Literal[True] | None = None

    @model_validator(mode="after")
    def _one_of(self) -> RankingBody:
        if (self.preferred is None) == (self.tie is None):
            raise ValueError("send either the preferred action or tie: true")
        return self

    def to_answer(self, query, mdp):
        if self.tie:
            return RankingAnswer(None, tie=True)
        return RankingAnswer(option_index(query, mdp, "preferred", self.preferred))


class DemonstrationBody(FormatBody):
    format: ClassVar[str] = "dam"
    demonstration: ActionName

    def to_answer(self, query, mdp):
        return DemonstrationAnswer(option_index(query, mdp, "demonstration", self.demonstration))


#: The body of a query in each feedback format.
FORMAT_BODIES: dict[str, type[FormatBody]] = {body.format: body for body in (
    ApprovalBody, AnnotatedApprovalBody, CorrectionBody, AnnotatedCorrectionBody, RankingBody,
    DemonstrationBody)}
def validate(model: type[ClientTiming], body: object) -> ClientTiming:
    """``body`` as ``model``, or an ``InvalidError`` listing every problem by its path."""
    if not isinstance(body, dict):
        raise InvalidError.at("body", "must be a JSON object", "model_type")
    try:
        return model.model_validate(body)
    except ValidationError as exc:
        raise InvalidError(problems_of(exc.errors(include_url=False, include_input=False),
                                       where="body")) from None
