"""Request and response bodies of the experimenter API (the participant's step contract is in
``app.study.steps`` and ``app.study.bodies``)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from app.analysis.options import DEFAULT_POSTHOC, POSTHOC_METHODS
from app.api.report_jobs import KINDS
from app.db.models import Participant
from app.study.text import text


class _Body(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)


def _integral(value: Any) -> Any:
    """JSON has one number type: 3.0 is the integer 3 (and what JSON Schema calls one)."""
    return int(value) if isinstance(value, float) and value.is_integer() else value


#: An integer in a strict body: no strings, no booleans, but 3.0 is 3.
JsonInt = Annotated[int, BeforeValidator(_integral)]


def column_length(column: Any) -> int:
    """The length of a string column (``Participant.label``): what the edge lets through."""
    return column.property.columns[0].type.length


#: A participant's label, as long as its column.
Label = text(max_length=column_length(Participant.label))
#: The admin token as signing in sends it.
AdminToken = text(max_length=500, min_length=1)
#: A recruitment platform's ID of a participant (``PROLIFIC_PID``), as long as its column.
EXTERNAL_ID_LENGTH = column_length(Participant.external_id)


#: A protocol's reference: a shipped protocol's name, or a stored version ``<name>.v<n>``.
PROTOCOL_REF = r"^[a-z0-9][a-z0-9_-]{0,99}(\.v[1-9][0-9]{0,8})?$"


class StudyCreate(_Body):
    protocol: str = Field(min_length=1, max_length=110, pattern=PROTOCOL_REF,
                          description="a protocol as GET /api/protocols lists it: a shipped "
                                      "one by its name, a stored version as <name>.v<n>")


class StudyPublic(BaseModel):
    id: int
    code: str
    protocol: str
    closed: bool
    is_preview: bool = Field(default=False, description="made by a protocol's preview; all "
                                                        "its participants are test ones")


class StudySummary(StudyPublic):
    title: str
    created_at: str
    participants: int
    completed: int


class ProtocolSummary(BaseModel):
    id: str = Field(description="what POST /api/studies takes: a shipped protocol's name, or "
                                "<name>.v<n> for a stored version")
    kind: Literal["shipped", "stored"]
    name: str
    title: str
    version: int | None = None
    based_on: str | None = Field(default=None, description="the protocol it was edited from")
    created_at: str | None = None
    domain: str | None = None
    conditions: list[str] = []
    formats: list[str] = []
    error: str | None = Field(default=None, description="why the protocol cannot be used")


class ProtocolDocument(ProtocolSummary):
    text: str = Field(description="the protocol as written (YAML with its comments, or the "
                                  "JSON it was posted as)")
    protocol: dict[str, Any] = Field(description="the validated protocol, defaults filled in")


class ProtocolCheck(BaseModel):
    """A protocol that validates: what a study of it would be."""

    valid: Literal[True] = True
    name: str
    title: str
    domain: str
    conditions: list[str]
    formats: list[str]
    condition_orders: list[list[str]]


class Preview(BaseModel):
    """A test participant of a protocol's preview study: open ``url`` to walk the study."""

    study_id: int
    participant_id: int
    url: str


class ParticipantsCreate(_Body):
    count: JsonInt = Field(default=1, ge=1, le=1000)
    label: Label | None = None
    test: bool = Field(default=False, description="test participants (a preview): left out of "
                       "the exports, the analysis and the balance of the condition orders")


class ParticipantPublic(BaseModel):
    id: int
    token: str
    url: str
    label: str | None
    is_test: bool = False
    order_index: int
    condition_order: list[str]


class Deleted(BaseModel):
    deleted: list[int] = Field(description="the ids of the participants deleted")


class StatusUpdate(_Body):
    status: Literal["active", "paused", "withdrawn"]


class StatusPublic(BaseModel):
    id: int
    status: str


class Closed(BaseModel):
    id: int
    closed: bool


class StepProgress(BaseModel):
    done: int
    total: int


class ParticipantProgress(BaseModel):
    id: int
    label: str | None
    external_id: str | None = Field(description="the recruitment platform's ID (to pay)")
    is_test: bool
    completion_code: str | None = Field(description="the code the done page showed")
    status: str
    url: str
    order: list[str]
    order_index: int
    phase: str
    condition: str | None
    condition_position: int | None
    n_conditions: int
    kind: str
    step_id: int
    progress: StepProgress
    steps_answered: int
    time_on_task_s: float | None
    created_at: str
    last_activity_at: str


class OrderBalance(BaseModel):
    """How many participants have each condition order, by status."""

    order: list[str]
    participants: int
    completed: int
    active: int
    paused: int
    withdrawn: int


class StudyProgress(BaseModel):
    id: int
    code: str
    closed: bool
    is_preview: bool
    protocol: str
    title: str
    join_url: str
    orders: list[OrderBalance]
    participants: list[ParticipantProgress]
    server_time: str


class SignIn(_Body):
    token: AdminToken


class JobCreate(_Body):
    kind: Literal[tuple(KINDS)] = Field(description="; ".join(
        f"{name}: {kind.description}" for name, kind in KINDS.items()))
    include_withdrawn: bool = Field(False, description="include withdrawn participants")
    include_test: bool = Field(False, description="include test participants")
    posthoc: Literal[POSTHOC_METHODS] = Field(DEFAULT_POSTHOC, description=(
        "the pairwise comparisons after a significant effect (reports only)"))
    include_private: bool = Field(False, description="exports.zip: add the private table of "
                                                     "external IDs (left out by default)")


class JobPublic(BaseModel):
    id: int
    study_id: int
    kind: str
    status: Literal["queued", "running", "done", "failed"]
    progress: float = Field(description="how far the job is, from 0 to 1")
    message: str = Field(description="what the job does now")
    error: str | None = Field(description="why it failed (status failed)")
    params: dict[str, Any]
    created_at: str
    finished_at: str | None
    filename: str
    media_type: str
    result_url: str | None = Field(description="where its file is, once it is done")
