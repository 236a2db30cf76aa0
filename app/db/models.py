"""Every table of the study database (SQLAlchemy 2 declarative models).

Research data only: participants are identified by a random token and, when a recruitment
platform sends one, its external ID; nothing else identifying is stored unless a protocol asks.
Rows of a participant cascade, so deleting a participant (withdrawn consent) removes all of them.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import (
    JSON,
    BigInteger,
    DateTime,
    Float,
    ForeignKey,
    Integer,
    LargeBinary,
    String,
    Text,
    UniqueConstraint,
    false,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship


class Base(DeclarativeBase):
    type_annotation_map = {dict[str, Any]: JSON, list[Any]: JSON}


class ProtocolVersion(Base):
    """A protocol posted by an experimenter: one row per version, never changed afterwards.

    Versions of one protocol share its ``name`` (the protocol's ``id``) and count up from 1;
    a study refers to the version it was created from (and keeps a snapshot of it).
    """

    __tablename__ = "protocols"
    __table_args__ = (UniqueConstraint("name", "version"), {"sqlite_autoincrement": True})

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(100), index=True)
    version: Mapped[int] = mapped_column(Integer)
    title: Mapped[str] = mapped_column(String(500))
    based_on: Mapped[str | None] = mapped_column(String(120))  # the template or the version
    source: Mapped[str] = mapped_column(Text)  # the text as posted (YAML or JSON)
    data: Mapped[dict[str, Any]]  # the validated protocol
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))


class Study(Base):
    __tablename__ = "studies"

    id: Mapped[int] = mapped_column(primary_key=True)
    code: Mapped[str] = mapped_column(String(32), unique=True, index=True)
    protocol_name: Mapped[str] = mapped_column(String(200))
    protocol: Mapped[dict[str, Any]]  # snapshot of the validated protocol at creation
    # The stored protocol version it was created from (None: a shipped protocol file).
    protocol_version_id: Mapped[int | None] = mapped_column(ForeignKey("protocols.id"))
    # A preview study: made to try a protocol out; all its participants are test ones.
    is_preview: Mapped[bool] = mapped_column(default=False, server_default=false())
    seed: Mapped[int] = mapped_column(Integer)
    closed: Mapped[bool] = mapped_column(default=False)
    n_created: Mapped[int] = mapped_column(Integer, default=0)  # participants ever created
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))

    participants: Mapped[list[Participant]] = relationship(
        back_populates="study", cascade="all, delete-orphan", passive_deletes=True)


class Participant(Base):
    __tablename__ = "participants"
    # AUTOINCREMENT on SQLite: a deleted participant's number is never given to another.
    __table_args__ = (UniqueConstraint("study_id", "external_id"), {"sqlite_autoincrement": True})

    id: Mapped[int] = mapped_column(primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"),
                                          index=True)
    token: Mapped[str] = mapped_column(String(64), unique=True, index=True)
    external_id: Mapped[str | None] = mapped_column(String(200))
    # The join link's kept parameters (``recruitment.keep_parameters``): private, like the ID.
    recruitment_parameters: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    label: Mapped[str | None] = mapped_column(String(200))
    order_index: Mapped[int] = mapped_column(Integer)
    condition_order: Mapped[list[Any]]
    status: Mapped[str] = mapped_column(String(20), default="active")
    # A test participant (the experimenter's preview): left out of exports and analysis unless
    # they are asked to include test participants.
    is_test: Mapped[bool] = mapped_column(default=False, server_default=false())
    state: Mapped[dict[str, Any]]  # the step machine's state, learners included
    step_id: Mapped[int] = mapped_column(Integer, default=1)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))
    last_activity_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))

    study: Mapped[Study] = relationship(back_populates="participants")


class _ParticipantRow:
    """Columns shared by every per-participant record table."""

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(
        ForeignKey("participants.id", ondelete="CASCADE"), index=True)
    phase: Mapped[str | None] = mapped_column(String(20))
    condition: Mapped[str | None] = mapped_column(String(100))
    order_position: Mapped[int | None] = mapped_column(Integer)


class StepLog(_ParticipantRow, Base):
    """When each step was sent and answered (server clock), and when the page showed it and
    it was answered by the participant's clock."""

    __tablename__ = "steps"
    step_id: Mapped[int] = mapped_column(Integer)
    kind: Mapped[str] = mapped_column(String(20))
    served_at: Mapped[str] = mapped_column(String(40))
    answered_at: Mapped[str] = mapped_column(String(40))
    client_time_ms: Mapped[float | None] = mapped_column(Float)
    client_shown_at: Mapped[str | None] = mapped_column(String(40))
    client_answered_at: Mapped[str | None] = mapped_column(String(40))


class Response(_ParticipantRow, Base):
    """One answered (or skipped) query, with the labels it wrote."""

    __tablename__ = "responses"
    step_id: Mapped[int] = mapped_column(Integer)
    iteration: Mapped[int | None] = mapped_column(Integer)
    format: Mapped[str] = mapped_column(String(40))
    state: Mapped[int] = mapped_column(Integer)
    cell: Mapped[list[Any]]
    action: Mapped[str | None] = mapped_column(String(40))
    options: Mapped[list[Any]]
    answer: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    skipped: Mapped[bool] = mapped_column(default=False)
    labels: Mapped[list[Any]]
    matches_rules: Mapped[bool | None] = mapped_column(nullable=True)  # practice answers


class QuestionnaireAnswer(_ParticipantRow, Base):
    """One item of one questionnaire: the long (tidy) format of the exports."""

    __tablename__ = "questionnaire_answers"
    step_id: Mapped[int] = mapped_column(Integer)
    format: Mapped[str | None] = mapped_column(String(40))
    timing: Mapped[str | None] = mapped_column(String(20))  # before / after a condition
    questionnaire: Mapped[str] = mapped_column(String(60))
    instrument: Mapped[str] = mapped_column(String(60))
    item: Mapped[str] = mapped_column(String(60))
    # A number, a choice's option number (1-based) or how many options a multi ticked; None
    # for a text. ``text``: the choice's option, the multi's options (JSON list), the text.
    value: Mapped[float | None] = mapped_column(Float, nullable=True)
    text: Mapped[str | None] = mapped_column(Text, nullable=True)
    attention_failed: Mapped[bool | None] = mapped_column(nullable=True)  # attention checks


class PreferenceEstimate(_ParticipantRow, Base):
    """The participant's feedback preference model D (psi, C) and RI's beta, per format."""

    __tablename__ = "preference_models"
    format: Mapped[str] = mapped_column(String(40))
    psi: Mapped[float] = mapped_column(Float)
    cost: Mapped[float] = mapped_column(Float)
    beta: Mapped[float] = mapped_column(Float)
    source: Mapped[str] = mapped_column(String(20))


class Iteration(_ParticipantRow, Base):
    """One learner iteration: format chosen, critical states, utilities, V_f, budget."""

    __tablename__ = "iterations"
    t: Mapped[int] = mapped_column(Integer)
    format: Mapped[str] = mapped_column(String(40))
    received: Mapped[bool] = mapped_column()
    budget: Mapped[float] = mapped_column(Float)
    detail: Mapped[dict[str, Any]]


class ConditionResult(_ParticipantRow, Base):
    """The learned policy of a condition evaluated on the true NSE penalty (H1 measure)."""

    __tablename__ = "condition_results"
    strategy: Mapped[str] = mapped_column(String(40))
    mean_penalty: Mapped[float] = mapped_column(Float)
    mean_mild: Mapped[float] = mapped_column(Float)
    mean_severe: Mapped[float] = mapped_column(Float)
    mean_cost: Mapped[float] = mapped_column(Float)
    budget_used: Mapped[float] = mapped_column(Float)
    iterations: Mapped[int] = mapped_column(Integer)
    queries: Mapped[int] = mapped_column(Integer)
    detail: Mapped[dict[str, Any]]


#: Every table of per-participant rows (deleting a participant removes theirs from each).
PARTICIPANT_TABLES = (StepLog, Response, QuestionnaireAnswer, PreferenceEstimate, Iteration,
                      ConditionResult)


class ConsoleSession(Base):
    """A signed-in experimenter console (in the database, so every server process knows it).

    The browser's cookie holds a random session id; only its SHA-256 is stored, so the table
    opens no console. Signing out deletes the row; a row past ``expires_at`` opens nothing and
    is removed at the next sign-in.
    """

    __tablename__ = "console_sessions"

    id_hash: Mapped[str] = mapped_column(String(64), primary_key=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))
    expires_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), index=True)


class RateLimitCount(Base):
    """Hits of one key of one rate limit in one fixed window, shared by every server process
    and host (``app.api.ratelimit_store``: one atomic upsert per hit)."""

    __tablename__ = "rate_limits"

    name: Mapped[str] = mapped_column(String(40), primary_key=True)
    key: Mapped[str] = mapped_column(String(200), primary_key=True)
    window_start: Mapped[int] = mapped_column(BigInteger, primary_key=True)  # epoch seconds
    hits: Mapped[int] = mapped_column(Integer)


class ReportJob(Base):
    """A report or large export to compute, claimed by a report process on any host
    (``app.api.report_runner``); its progress and its finished file are kept here, so every
    server process of every host can say how far it is and hand it out."""

    __tablename__ = "report_jobs"
    __table_args__ = {"sqlite_autoincrement": True}  # a job's number is never given again

    id: Mapped[int] = mapped_column(primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"),
                                          index=True)
    kind: Mapped[str] = mapped_column(String(20))
    params: Mapped[dict[str, Any]]
    status: Mapped[str] = mapped_column(String(10), index=True)  # queued running done failed
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    message: Mapped[str] = mapped_column(String(200), default="")
    error: Mapped[str | None] = mapped_column(Text)
    result: Mapped[bytes | None] = mapped_column(LargeBinary, deferred=True)
    claimed_by: Mapped[str | None] = mapped_column(String(200))  # host:pid of the process
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))
    # Written by the running process every few seconds: a job whose process died goes back to
    # the queue once this is old (app.db.jobs.claim_next).
    heartbeat_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))
    finished_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))
