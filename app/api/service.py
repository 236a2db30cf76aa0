"""What the participant and study routes do, in plain functions.

The routes parse and declare; this module loads what it needs, calls the step machine
(``app.study.session``) and hands the results to the write functions of ``app.db.crud``. It
raises the study's errors (``app.study.errors``); ``app.api.errors`` maps them to HTTP.
"""

from __future__ import annotations

import re
import secrets
import threading
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.afs.domains.base import TabularMDP
from app.afs.memo import LRUCache
from app.afs.nse_model import ModelCache
from app.analysis.exports import seconds_between
from app.api.schemas import EXTERNAL_ID_LENGTH
from app.db import crud
from app.db.models import Participant, Study
from app.render import ClipCache, ClipIndex, render_settings
from app.study.context import ClipLink, ClipLinks, Picture, SessionContext
from app.study.counterbalance import assign_order
from app.study.errors import ConflictError, InvalidError, NotAllowedError, NotFoundError
from app.study.protocol import Protocol, protocol_from_dict
from app.study.session import Outcome, answer_step, current_step, new_session
from app.study.steps import Step
from app.study.text import problem_in_text


def now() -> datetime:
    return datetime.now(UTC)


class ParticipantLock:
    """A lock that can be weakly referenced (``threading.Lock`` cannot); ``with`` holds it."""

    __slots__ = ("__weakref__", "_lock")

    def __init__(self) -> None:
        self._lock = threading.Lock()

    def __enter__(self) -> ParticipantLock:
        self._lock.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self._lock.release()


@dataclass
class Runtime:
    """Process-wide state of the server: per-study contexts, model caches and locks.

    Everything kept per study, per domain or per participant is bounded (``AFS_STUDY_CACHE_SIZE``
    studies, ``AFS_MODEL_CACHE_SIZE`` models per domain; a participant's lock only while a request
    holds it), so a server's memory does not grow with the studies and participants it has seen.
    A study whose context was dropped is loaded again from its row on its next request.
    """

    base_url: str = "http://127.0.0.1:8000"
    clip_cache: ClipCache | None = None
    protocol_dir: Path | None = None  # more protocols, by name (AFS_PROTOCOL_DIR)
    study_cache_size: int = 32
    model_cache_size: int = 256
    #: The clips' RenderSettings fields (AFS_CLIP_*), as ``afs-study render`` drew them.
    clip_options: dict[str, int] = field(default_factory=dict)
    #: Held only while a request holds the lock: at most one entry per request in flight.
    _locks: weakref.WeakValueDictionary[str, ParticipantLock] = field(
        default_factory=weakref.WeakValueDictionary)
    _guard: threading.Lock = field(default_factory=threading.Lock)

    def __post_init__(self) -> None:
        # study id -> (context, clip index); domain -> the model cache its studies share.
        self._studies = LRUCache(self.study_cache_size)
        self._models = LRUCache(self.study_cache_size)

    def context(self, study: Study) -> SessionContext:
        """The step machine's context of ``study`` (protocol, domain, model cache, clips)."""
        return self._study(study)[0]

    def _study(self, study: Study) -> tuple[SessionContext, ClipIndex | None]:
        with self._guard:  # one load at a time; a participant's request reads without it
            entry = self._studies.get(study.id)
            if entry is None:
                protocol = protocol_from_dict(study.protocol, source=study.protocol_name)
                mdp = protocol.domain.load()
                key = f"{mdp.name}/{mdp.instance}"
                cache = self._models.get(key)
                if cache is None:
                    cache = ModelCache(self.model_cache_size)
                    self._models.put(key, cache)
                index = self._clip_index(protocol, mdp)
                entry = (SessionContext(protocol, mdp, cache, clip_links(study.id, mdp, index)),
                         index)
                self._studies.put(study.id, entry)
            return entry

    def _clip_index(self, protocol: Protocol, mdp: TabularMDP) -> ClipIndex | None:
        """Every picture the study can show, if ``afs-study render`` made them all (the
        cache is read once, here; nothing is ever rendered for a request)."""
        if self.clip_cache is None:
            return None
        return self.clip_cache.index(
            mdp, render_settings(protocol.queries.highlight_side_effects, **self.clip_options))

    def clip_index(self, study: Study) -> ClipIndex | None:
        """The pictures ``study`` may serve (``app.api.routes.clips``)."""
        return self._study(study)[1]

    def participant_context(self, participant: Participant) -> SessionContext:
        """The context of ``participant``'s study, loading the study row only on first use."""
        entry = self._studies.get(participant.study_id)
        return entry[0] if entry is not None else self.context(participant.study)

    def participant_lock(self, token: str) -> ParticipantLock:
        """Serialises one participant's requests within this process (SQLite has no row lock).

        The registry keeps a lock only while some request holds a reference to it, so tokens
        that open no session (or participants deleted since) leave nothing behind."""
        with self._guard:
            lock = self._locks.get(token)
            if lock is None:
                lock = self._locks[token] = ParticipantLock()
            return lock

    def participant_url(self, participant: Participant) -> str:
        return f"{self.base_url}/s/{participant.token}"

    def join_url(self, study: Study) -> str:
        parameter = self.context(study).protocol.recruitment.id_parameter
        return f"{self.base_url}/join/{study.code}?{parameter}=..."


def clip_links(study_id: int, mdp: TabularMDP, index: ClipIndex | None) -> ClipLinks:
    """The addresses of a study's pictures, as the step machine gets them (plain data)."""
    if index is None:
        return ClipLinks()

    def url(name: str) -> str:
        return f"/clips/{study_id}/{name}"

    steps = {(s, mdp.action_index(a), n): ClipLink(url(c.name), c.duration_ms, url(c.still))
             for (s, a, n), c in index.outcomes.items()}
    return ClipLinks(steps=steps, stills={s: url(name) for s, name in index.stills.items()},
                     tutorial=tuple(Picture(url(t.name), t.caption, t.duration_ms)
                                    for t in index.tutorial))


# -- studies ----------------------------------------------------------------------------------


def create_study(session: Session, runtime: Runtime, protocol_ref: str,
                 preview: bool = False) -> Study:
    """A study of a protocol: a shipped one by its name, a stored version as ``name.vN``
    (never a path). The study keeps a snapshot of that protocol version."""
    from app.api.protocol_service import resolve  # builds on this module

    found = resolve(session, runtime, protocol_ref)  # ProtocolError lists every problem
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
                     is_test: bool = False) -> list[Participant]:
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
        seed = int(np.random.SeedSequence([study.seed, study.n_created]).generate_state(1)[0])
        state = new_session(ctx, list(orders[index]), seed, now().isoformat())
        created.append(crud.add_participant(session, study=study, token=token,
                                            order_index=index,
                                            condition_order=list(orders[index]), state=state,
                                            now=now(), external_id=external_id, label=label,
                                            is_test=is_test or study.is_preview))
    session.commit()
    return created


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


def join(session: Session, runtime: Runtime, study: Study, external_id: str,
         before_creating: Callable[[], None] = lambda: None) -> Participant:
    """The participant of a recruitment-platform ID: created once, resumed afterwards.

    ``before_creating`` runs only when a participant is about to be created (the route's rate
    limits: resuming is never limited); what it raises stops the creation."""
    existing = crud.get_participant_by_external_id(session, study.id, external_id)
    if existing is not None:
        return existing
    before_creating()
    try:
        return add_participants(session, runtime, study, external_id=external_id)[0]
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


def iso(moment: datetime) -> str:
    return (moment if moment.tzinfo else moment.replace(tzinfo=UTC)).isoformat()


# -- a participant's steps --------------------------------------------------------------------


#: What ``secrets.token_urlsafe(32)`` makes; anything else opens no session and never reaches
#: the database (which may refuse some strings outright, e.g. PostgreSQL a NUL).
TOKEN_FORM = re.compile(r"[A-Za-z0-9_-]{20,64}")
NO_SESSION = "there is no session with this token"
#: Study codes (``secrets.token_urlsafe(6)`` with "-" replaced).
CODE_FORM = re.compile(r"[A-Za-z0-9_]{4,32}")


def find_participant(session: Session, token: str, lock: bool = False) -> Participant | None:
    """The participant whose token this is, or None (a malformed token is never looked up)."""
    if not TOKEN_FORM.fullmatch(token):
        return None
    return (crud.lock_participant if lock else crud.get_participant)(session, token)


def _participant(session: Session, token: str, lock: bool = False) -> Participant:
    participant = find_participant(session, token, lock)
    if participant is None:
        raise NotFoundError(NO_SESSION)
    return participant


#: What a participant who cannot go on reads, as soon as their page loads.
STATUS_MESSAGES = {
    "paused": "Your session is paused for now. Your answers so far are saved: please come back "
              "to this page later, or wait until the researcher tells you that you can go on.",
    "withdrawn": "Your part in this study has ended, so there are no more questions for you. "
                 "Thank you for your time. If you have questions, please contact the "
                 "researcher.",
}


def _can_answer(participant: Participant) -> None:
    message = STATUS_MESSAGES.get(participant.status)
    if message:
        raise NotAllowedError(message)


def get_step(session: Session, runtime: Runtime, token: str) -> Step:
    participant = _participant(session, token)
    _can_answer(participant)
    return current_step(runtime.participant_context(participant), participant.state)


def post_step(session: Session, runtime: Runtime, token: str, step_id: int,
              body: Any) -> Outcome:
    """Answer the current step; state and records are committed together."""
    if not TOKEN_FORM.fullmatch(token):  # never looked up, never locked
        raise NotFoundError(NO_SESSION)
    with runtime.participant_lock(token):
        participant = _participant(session, token, lock=True)
        _can_answer(participant)
        ctx = runtime.participant_context(participant)
        stamp = now()
        outcome = answer_step(ctx, participant.state, step_id, body, stamp.isoformat(),
                              sent_at=lambda: now().isoformat())
        if outcome.duplicate:
            session.rollback()  # release the row lock; nothing was written
            return outcome
        crud.save_answer(session, participant=participant, state=outcome.state,
                         records=outcome.records, now=stamp,
                         completed=outcome.step.kind == "done")
        return outcome
