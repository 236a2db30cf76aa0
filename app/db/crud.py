"""The functions that read and write the study database.

Each write function commits what it wrote, with two exceptions that a use case of
``app.api.service`` completes: ``add_participant`` (``service.add_participants`` commits a whole
batch of new participants at once, under the study's lock) and the row locks of ``lock_study`` /
``lock_participant`` (a use case that ends up writing nothing rolls back to release them).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from datetime import datetime
from typing import Any

from sqlalchemy import delete, false, func, insert, select
from sqlalchemy.orm import Session, defer

from app.db.models import (
    ConditionResult,
    ConsoleSession,
    Iteration,
    Participant,
    PreferenceEstimate,
    ProtocolVersion,
    QuestionnaireAnswer,
    Response,
    StepLog,
    Study,
)
from app.study.records import (
    ConditionResultRecord,
    IterationRecord,
    PreferenceRecord,
    QuestionnaireRecord,
    Record,
    ResponseRecord,
    StepRecord,
)


def create_study(session: Session, *, code: str, protocol_name: str,
                 protocol: Mapping[str, Any], seed: int, now: datetime,
                 protocol_version_id: int | None = None, is_preview: bool = False) -> Study:
    study = Study(code=code, protocol_name=protocol_name, protocol=dict(protocol), seed=seed,
                  created_at=now, protocol_version_id=protocol_version_id,
                  is_preview=is_preview)
    session.add(study)
    session.commit()
    return study


def get_preview_study(session: Session, protocol_name: str) -> Study | None:
    """The open preview study of a protocol (its name or stored version), if there is one."""
    return session.scalar(select(Study).where(Study.protocol_name == protocol_name,
                                              Study.is_preview, Study.closed == false())
                          .order_by(Study.id).limit(1))


# -- stored protocols ----------------------------------------------------------------------------
def add_protocol_version(session: Session, *, name: str, title: str, based_on: str | None,
                         source: str, data: Mapping[str, Any], now: datetime) -> ProtocolVersion:
    """A new version of protocol ``name``: one more than its newest (1 for a new name).

    Two versions posted at once may pick the same number; the unique (name, version)
    constraint refuses the second, which the caller retries.
    """
    newest = session.scalar(select(func.max(ProtocolVersion.version))
                            .where(ProtocolVersion.name == name))
    row = ProtocolVersion(name=name, version=(newest or 0) + 1, title=title, based_on=based_on,
                          source=source, data=dict(data), created_at=now)
    session.add(row)
    session.commit()
    return row


def get_protocol_version(session: Session, name: str, version: int) -> ProtocolVersion | None:
    return session.scalar(select(ProtocolVersion).where(ProtocolVersion.name == name,
                                                        ProtocolVersion.version == version))


def list_protocol_versions(session: Session) -> list[ProtocolVersion]:
    return list(session.scalars(select(ProtocolVersion).order_by(ProtocolVersion.name,
                                                                 ProtocolVersion.version)))


def get_study(session: Session, study_id: int) -> Study | None:
    return session.get(Study, study_id)


def get_study_by_code(session: Session, code: str) -> Study | None:
    return session.scalar(select(Study).where(Study.code == code))


def list_studies(session: Session) -> list[Study]:
    return list(session.scalars(select(Study).order_by(Study.id)))


def lock_study(session: Session, study_id: int) -> Study | None:
    """The study row, locked until commit (serialises participant creation on PostgreSQL)."""
    return session.scalar(select(Study).where(Study.id == study_id).with_for_update())


def order_counts(session: Session, study_id: int, n_orders: int,
                 active_since: datetime | None = None) -> list[int]:
    """Participants per condition order; with ``active_since``, abandoned ones do not count.

    Withdrawn and test participants (the experimenter's previews) never count.
    """
    query = select(Participant.order_index, func.count()).where(
        Participant.study_id == study_id, Participant.status != "withdrawn",
        Participant.is_test == false())
    if active_since is not None:
        query = query.where((Participant.status == "completed")
                            | (Participant.last_activity_at >= active_since))
    counts = [0] * n_orders
    for index, n in session.execute(query.group_by(Participant.order_index)):
        counts[index] += n
    return counts


def add_participant(session: Session, *, study: Study, token: str, order_index: int,
                    condition_order: list[str], state: Mapping[str, Any], now: datetime,
                    external_id: str | None = None, label: str | None = None,
                    is_test: bool = False,
                    parameters: Mapping[str, str] | None = None) -> Participant:
    study.n_created += 1
    participant = Participant(study_id=study.id, token=token, external_id=external_id,
                              recruitment_parameters=dict(parameters) if parameters else None,
                              label=label, is_test=is_test, order_index=order_index,
                              condition_order=list(condition_order), state=dict(state),
                              step_id=int(state["step_id"]), created_at=now,
                              last_activity_at=now)
    session.add(participant)
    session.flush()
    return participant


def get_participant_by_external_id(session: Session, study_id: int,
                                   external_id: str) -> Participant | None:
    return session.scalar(select(Participant).where(Participant.study_id == study_id,
                                                    Participant.external_id == external_id))


def lock_participant(session: Session, token: str) -> Participant | None:
    """The participant with ``token``, its row locked until commit (PostgreSQL FOR UPDATE)."""
    return session.scalar(select(Participant).where(Participant.token == token)
                          .with_for_update())


def get_participant(session: Session, token: str) -> Participant | None:
    return session.scalar(select(Participant).where(Participant.token == token))


def save_answer(session: Session, *, participant: Participant, state: Mapping[str, Any],
                records: Iterable[Record], now: datetime, ended: str | None = None) -> None:
    """Store the new session state and every record of one answer, in one transaction;
    ``ended``: the session has ended with this outcome, which becomes its status."""
    save_answers(session, participant=participant, answers=[(state, records)], now=now,
                 ended=ended)


def save_answers(session: Session, *, participant: Participant,
                 answers: Iterable[tuple[Mapping[str, Any], Iterable[Record]]], now: datetime,
                 ended: str | None = None) -> None:
    """Several answers of one participant in one transaction: each answer's records with its
    step, as ``save_answer`` stores them one by one, and the state after the last (a dry run
    stores a whole simulated session so)."""
    by_table: dict[type, list[dict[str, Any]]] = {}
    state: Mapping[str, Any] | None = None
    for state, records in answers:
        step_id = int(state["step_id"]) - 1
        for record in records:
            model, mapper = _MAPPERS[type(record)]
            by_table.setdefault(model, []).append(
                {"participant_id": participant.id, "phase": record.phase,
                 "condition": record.condition, "order_position": record.order_position,
                 **mapper(record, step_id)})
    if state is None:
        raise ValueError("no answers to save")
    participant.state = dict(state)
    participant.step_id = int(state["step_id"])
    participant.last_activity_at = now
    if ended is not None:
        participant.status = ended
    # One multi-row INSERT per table, without the unit of work's per-object bookkeeping: an
    # answer writes up to a dozen rows and needs none of them back.
    for model, values in by_table.items():
        session.execute(insert(model), values)
    session.commit()


def _step_row(r: StepRecord, step_id: int) -> dict[str, Any]:
    return {"step_id": r.step_id, "kind": r.kind, "served_at": r.served_at,
            "answered_at": r.answered_at, "client_time_ms": r.client_time_ms,
            "client_shown_at": r.client_shown_at, "client_answered_at": r.client_answered_at}


def _response_row(r: ResponseRecord, step_id: int) -> dict[str, Any]:
    return {"step_id": step_id, "iteration": r.iteration, "format": r.format, "state": r.state,
            "cell": r.cell, "action": r.action, "options": r.options, "answer": r.answer,
            "skipped": r.skipped, "labels": r.labels, "matches_rules": r.matches_rules}


def _questionnaire_row(r: QuestionnaireRecord, step_id: int) -> dict[str, Any]:
    return {"step_id": step_id, "format": r.format, "timing": r.timing,
            "questionnaire": r.questionnaire, "instrument": r.instrument, "item": r.item,
            "value": r.value, "text": r.text, "attention_failed": r.attention_failed}


def _preference_row(r: PreferenceRecord, step_id: int) -> dict[str, Any]:
    return {"format": r.format, "psi": r.psi, "cost": r.cost, "beta": r.beta,
            "source": r.source}


def _iteration_row(r: IterationRecord, step_id: int) -> dict[str, Any]:
    return {"t": r.t, "format": r.format, "received": r.received, "budget": r.budget,
            "detail": r.detail}


def _condition_result_row(r: ConditionResultRecord, step_id: int) -> dict[str, Any]:
    return {"strategy": r.strategy, "mean_penalty": r.mean_penalty, "mean_mild": r.mean_mild,
            "mean_severe": r.mean_severe, "mean_cost": r.mean_cost,
            "budget_used": r.budget_used, "iterations": r.iterations, "queries": r.queries,
            "detail": r.detail}


#: Record type -> (its table, the mapper of its own columns; the shared ones are added above).
_MAPPERS: dict[type, tuple[type, Callable[[Any, int], dict[str, Any]]]] = {
    StepRecord: (StepLog, _step_row),
    ResponseRecord: (Response, _response_row),
    QuestionnaireRecord: (QuestionnaireAnswer, _questionnaire_row),
    PreferenceRecord: (PreferenceEstimate, _preference_row),
    IterationRecord: (Iteration, _iteration_row),
    ConditionResultRecord: (ConditionResult, _condition_result_row),
}


def set_status(session: Session, *, participant: Participant, status: str) -> None:
    participant.status = status
    session.commit()


def delete_participant(session: Session, *, participant: Participant) -> None:
    """Remove a participant and, by cascade, every row of theirs (withdrawn consent)."""
    session.delete(participant)
    session.commit()


def delete_participants(session: Session, participants: Iterable[Participant]) -> list[int]:
    """Remove several participants with every row of theirs, in one transaction."""
    ids = []
    for participant in participants:
        ids.append(participant.id)
        session.delete(participant)
    session.commit()
    return sorted(ids)


def close_study(session: Session, *, study: Study) -> None:
    study.closed = True
    session.commit()


def rows(session: Session, model: type, study_id: int) -> list[Any]:
    """All rows of a per-participant table for one study, with the participant.

    The participant's saved state (their learners, large) is left out of the join: read with
    every row, it was decoded again for each one and made an export take seconds."""
    query = (select(model, Participant).join(Participant, model.participant_id == Participant.id)
             .where(Participant.study_id == study_id).order_by(Participant.id, model.id)
             .options(defer(Participant.state)))
    return list(session.execute(query))


def get_study_participant(session: Session, study_id: int,
                          participant_id: int) -> Participant | None:
    """Participant ``participant_id`` if it belongs to study ``study_id``."""
    participant = session.get(Participant, participant_id)
    return participant if participant is not None and participant.study_id == study_id else None


def step_summary(session: Session, study_id: int) -> dict[int, tuple[str, str, int]]:
    """Per participant of a study: first and last answer (ISO strings) and steps answered."""
    query = (select(StepLog.participant_id, func.min(StepLog.answered_at),
                    func.max(StepLog.answered_at), func.count())
             .join(Participant, StepLog.participant_id == Participant.id)
             .where(Participant.study_id == study_id).group_by(StepLog.participant_id))
    return {pid: (first, last, n) for pid, first, last, n in session.execute(query)}


def participant_rows(session: Session, model: type, participant_id: int) -> list[Any]:
    """All rows of a per-participant table for one participant, in the order written."""
    return list(session.scalars(select(model).where(model.participant_id == participant_id)
                                .order_by(model.id)))


# -- console sessions -------------------------------------------------------------------------


def add_console_session(session: Session, *, id_hash: str, now: datetime,
                        expires_at: datetime) -> None:
    """Store a new console session and drop those that have expired."""
    session.execute(delete(ConsoleSession).where(ConsoleSession.expires_at <= now))
    session.add(ConsoleSession(id_hash=id_hash, created_at=now, expires_at=expires_at))
    session.commit()


def console_session_valid(session: Session, id_hash: str, now: datetime) -> bool:
    return session.scalar(select(func.count()).select_from(ConsoleSession).where(
        ConsoleSession.id_hash == id_hash, ConsoleSession.expires_at > now)) == 1


def delete_console_session(session: Session, *, id_hash: str) -> None:
    session.execute(delete(ConsoleSession).where(ConsoleSession.id_hash == id_hash))
    session.commit()
