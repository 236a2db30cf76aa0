"""What the participant and study routes do, in plain functions.

The routes parse and declare; this module loads what it needs, calls the step machine
(``app.study.machine``) and hands the results to the write functions of ``app.db.crud``. It
raises the study's errors (``app.study.errors``); ``app.api.errors`` maps them to HTTP.
"""

from __future__ import annotations

import re
import secrets
from collections.abc import Callable
from datetime import timedelta
from typing import Any

from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.afs.streams import participant_seed
from app.analysis.catalogue import seconds_between
from app.api import protocol_service
from app.api.runtime import Runtime, iso, now
from app.api.schemas import EXTERNAL_ID_LENGTH
from app.db import crud
from app.db.models import Participant, Study
from app.study.counterbalance import assign_order
from app.study.errors import ConflictError, InvalidError, NotAllowedError, NotFoundError
from app.study.i18n import gettext_for
from app.study.machine import (
    Outcome,
    answer_step,
    current_step,
    new_session,
    seconds_left,
    time_out,
)
from app.study.notices import STATUS_MESSAGES
from app.study.stages import Step
from app.study.text import problem_in_text

# -- studies ----------------------------------------------------------------------------------


def create_study(session: Session, runtime: Runtime, protocol_ref: str,
                 preview: bool = False) -> Study:
    """A study of a protocol: a shipped one by its name, a stored version as ``name.vN``
    (never a path). The study keeps a snapshot of that protocol version."""
    # ProtocolError lists every problem.
    found = protocol_service.resolve(session, runtime, protocol_ref)
    return crud.create_study(session, code=secrets.token_urlsafe(6).replace("-", "x"),
                             protocol_name=found.ref,
                             protocol=found.protocol.model_dump(mode="json"),
                             seed=found.protocol.seed, now=now(),
                             protocol_version_id=found.row.id if found.row else None,
                             is_preview=preview)


def get_study(session: Session, study_id: int) -> Study:
    study = crud.get_study(session, study_id)
    if study is None:
        raise NotFoundError(f"there is no study {study_id}")
    return study


def add_participants(session: Session, runtime: Runtime, study: Study, count: int = 1,
                     label: str | None = None, external_id: str | None = None,
                     is_test: bool = False,
                     parameters: dict[str, str] | None = None) -> list[Participant]:
    """New participants, each given the least-used condition order (balanced as they join).

    Test participants (``is_test``: the experimenter's preview; every participant of a
    preview study) get an order too, but are not counted in the balance.
    """
    if study.closed:
        raise ConflictError("the study is closed to new participants")
    study = crud.lock_study(session, study.id)  # serialise order assignment
    ctx = runtime.context(study)
    protocol = ctx.protocol
    orders = protocol.condition_orders()
    active_since = None
    if protocol.counterbalancing.exclude_abandoned:
        active_since = now() - timedelta(minutes=protocol.recruitment.abandon_after_minutes)
    counts = crud.order_counts(session, study.id, len(orders), active_since)
    created = []
    for _ in range(count):
        index = assign_order(orders, counts)
        counts[index] += 1
        token = secrets.token_urlsafe(32)
        # Per-participant seeds come from the study seed and the joining rank (reproducible).
        seed = participant_seed(study.seed, study.n_created)
        state = new_session(ctx, list(orders[index]), seed, now().isoformat())
        created.append(crud.add_participant(session, study=study, token=token,
                                            order_index=index,
                                            condition_order=list(orders[index]), state=state,
                                            now=now(), external_id=external_id, label=label,
                                            is_test=is_test or study.is_preview,
                                            parameters=parameters))
    session.commit()
    return created


def preview(session: Session, runtime: Runtime, ref: str) -> tuple[Study, Participant]:
    """A new test participant in the protocol's preview study (made on the first preview, and
    again when a protocol file has changed since)."""
    found = protocol_service.resolve(session, runtime, ref)
    study = crud.get_preview_study(session, found.ref)
    if study is None or study.protocol != found.protocol.model_dump(mode="json"):
        study = create_study(session, runtime, ref, preview=True)
    return study, add_participants(session, runtime, study, label="preview")[0]


def study_by_code(session: Session, code: str) -> Study:
    study = crud.get_study_by_code(session, code) if CODE_FORM.fullmatch(code) else None
    if study is None:
        raise NotFoundError(f"there is no study with the code {code!r}")
    return study


def check_external_id(parameter: str, external_id: str) -> None:
    """A recruitment-platform ID the database can store, or a 422 at the query ``parameter``
    (which the protocol names, so its route cannot declare it)."""
    problem = problem_in_text(external_id)
    if problem is None and len(external_id) > EXTERNAL_ID_LENGTH:
        problem = f"must have at most {EXTERNAL_ID_LENGTH} characters"
    if problem is not None:
        raise InvalidError.at(parameter, problem, where="query")


def kept_parameters(protocol: Any, query: Any) -> dict[str, str]:
    """The join link's ``recruitment.keep_parameters`` that it carries (each checked as an
    external ID is)."""
    kept = {}
    for name in protocol.recruitment.keep_parameters:
        value = (query.get(name) or "").strip()
        if value:
            check_external_id(name, value)
            kept[name] = value
    return kept


def join(session: Session, runtime: Runtime, study: Study, external_id: str,
         parameters: dict[str, str] | None = None,
         before_creating: Callable[[], None] = lambda: None) -> Participant:
    """The participant of a recruitment-platform ID: created once, resumed afterwards (its
    kept ``parameters`` are those of the first join).

    ``before_creating`` runs only when a participant is about to be created (the route's rate
    limits: resuming is never limited); what it raises stops the creation."""
    existing = crud.get_participant_by_external_id(session, study.id, external_id)
    if existing is not None:
        return existing
    before_creating()
    try:
        return add_participants(session, runtime, study, external_id=external_id,
                                parameters=parameters)[0]
    except IntegrityError:
        # A concurrent click created it first (unique study_id + external_id): resume that one.
        session.rollback()
        existing = crud.get_participant_by_external_id(session, study.id, external_id)
        if existing is None:
            raise
        return existing


def progress(session: Session, runtime: Runtime, study: Study) -> dict[str, Any]:
    """The study's live state: every participant's progress and the balance of the orders."""
    ctx = runtime.context(study)
    orders = ctx.protocol.condition_orders()
    timing = crud.step_summary(session, study.id)
    balance = [{"order": list(o), "participants": 0, "completed": 0, "active": 0, "paused": 0,
                "withdrawn": 0} for o in orders]
    participants = []
    code = ctx.protocol.completion.code
    for p in sorted(study.participants, key=lambda p: p.id):
        step = current_step(ctx, p.state)
        first, last, n = timing.get(p.id, (None, None, 0))
        position = (p.condition_order.index(step.condition)
                    if step.condition in p.condition_order else None)
        participants.append({
            "id": p.id, "label": p.label, "external_id": p.external_id,
            "is_test": bool(p.is_test), "status": p.status, "url": runtime.participant_url(p),
            "completion_code": code if step.kind == "done" else None,
            "order": p.condition_order, "order_index": p.order_index, "phase": step.phase,
            "condition": step.condition, "condition_position": position,
            "n_conditions": len(p.condition_order), "kind": step.kind,
            "step_id": step.step_id, "progress": step.progress.model_dump(),
            "steps_answered": n, "time_on_task_s": seconds_between(first, last),
            "created_at": iso(p.created_at), "last_activity_at": iso(p.last_activity_at)})
        if 0 <= p.order_index < len(balance) and not p.is_test:
            row = balance[p.order_index]
            row["participants"] += 1
            row[p.status] = row.get(p.status, 0) + 1
    return {"id": study.id, "code": study.code, "closed": study.closed,
            "is_preview": bool(study.is_preview),
            "protocol": study.protocol_name, "title": ctx.protocol.title,
            "join_url": runtime.join_url(study), "orders": balance,
            "participants": participants, "server_time": now().isoformat()}


# -- a participant's steps --------------------------------------------------------------------


#: What ``secrets.token_urlsafe(32)`` makes; anything else opens no session and never reaches
#: the database (which may refuse some strings outright, e.g. PostgreSQL a NUL).
TOKEN_FORM = re.compile(r"[A-Za-z0-9_-]{20,64}")
NO_SESSION = "there is no session with this token"
#: Study codes (``secrets.token_urlsafe(6)`` with "-" replaced).
CODE_FORM = re.compile(r"[A-Za-z0-9_]{4,32}")


def find_participant(session: Session, token: str) -> Participant | None:
    """The participant whose token this is, or None (a malformed token is never looked up)."""
    if not TOKEN_FORM.fullmatch(token):
        return None
    return crud.get_participant(session, token)


def _participant(session: Session, token: str) -> Participant:
    participant = find_participant(session, token)
    if participant is None:
        raise NotFoundError(NO_SESSION)
    return participant


def _can_answer(runtime: Runtime, participant: Participant) -> None:
    """A 403 saying, in the study's language, why a paused or withdrawn participant cannot
    go on."""
    message = STATUS_MESSAGES.get(participant.status)
    if message:
        language = runtime.participant_context(participant).protocol.language
        raise NotAllowedError(gettext_for(language)(message))


#: The time left is shown on each step once it is this short (seconds).
SHOW_TIME_LEFT_BELOW = 10 * 60


def get_step(session: Session, runtime: Runtime, token: str) -> Step:
    participant = _participant(session, token)
    _can_answer(runtime, participant)
    ctx = runtime.participant_context(participant)
    left = seconds_left(ctx, participant.state, now())
    if left is not None and left <= 0:
        session.rollback()
        with runtime.participant(token, lambda t: crud.lock_participant(session, t)) as (
                participant, ctx):
            if participant is None:
                raise NotFoundError(NO_SESSION)
            stamp = now()
            state = time_out(ctx, participant.state, stamp)
            if state is not None:
                crud.save_answer(session, participant=participant, state=state, records=[],
                                 now=stamp, ended="timed_out")
    return _with_time_left(ctx, participant.state, current_step(ctx, participant.state))


def _with_time_left(ctx: Any, state: Any, step: Step) -> Step:
    left = seconds_left(ctx, state, now())
    if left is None or left > SHOW_TIME_LEFT_BELOW:
        return step
    return step.model_copy(update={"time_left_seconds": max(0.0, round(left))})


def post_step(session: Session, runtime: Runtime, token: str, step_id: int,
              body: Any) -> Outcome:
    """Answer the current step (a session past its time limit ends as timed out instead);
    state and records are committed together."""
    if not TOKEN_FORM.fullmatch(token):  # never looked up, never locked
        raise NotFoundError(NO_SESSION)
    with runtime.participant(token, lambda t: crud.lock_participant(session, t)) as (
            participant, ctx):
        if participant is None:
            raise NotFoundError(NO_SESSION)
        _can_answer(runtime, participant)
        stamp = now()
        outcome = answer_step(ctx, participant.state, step_id, body, stamp.isoformat(),
                              sent_at=lambda: now().isoformat())
        if outcome.duplicate:
            session.rollback()  # release the row lock; nothing was written
            return outcome
        crud.save_answer(session, participant=participant, state=outcome.state,
                         records=outcome.records, now=stamp,
                         ended=outcome.state.get("outcome") if outcome.step.kind == "done"
                         else None)
    outcome.step = _with_time_left(ctx, outcome.state, outcome.step)
    return outcome
