"""What the routes do, in plain functions: studies, participants, steps.

The routes parse and map errors to HTTP; this module loads what it needs, calls the step machine
(``app.study.session``) and hands the results to the write functions of ``app.db.crud``.
"""

from __future__ import annotations

import secrets
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from typing import Any

import numpy as np
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.afs.nse_model import ModelCache
from app.db import crud
from app.db.models import Participant, Study
from app.study.counterbalance import assign_order
from app.study.protocol import load_protocol, protocol_from_dict
from app.study.session import Outcome, SessionContext, answer_step, current_step, new_session


class NotFoundError(LookupError):
    """An unknown study, participant or table (HTTP 404)."""


class GoneError(Exception):
    """A participant who can no longer answer: withdrawn or paused (HTTP 403/423)."""


def now() -> datetime:
    return datetime.now(UTC)


@dataclass
class Runtime:
    """Process-wide state of the server: per-study contexts, model caches and locks."""

    base_url: str = "http://127.0.0.1:8000"
    _contexts: dict[int, SessionContext] = field(default_factory=dict)
    _caches: dict[str, ModelCache] = field(default_factory=dict)
    _locks: dict[str, threading.Lock] = field(default_factory=dict)
    _guard: threading.Lock = field(default_factory=threading.Lock)
    clip_url: Callable[[Study], Callable[[int | None, str], str]] | None = None

    def context(self, study: Study) -> SessionContext:
        """The step machine's context of ``study`` (protocol, domain, shared model cache)."""
        with self._guard:
            ctx = self._contexts.get(study.id)
            if ctx is None:
                protocol = protocol_from_dict(study.protocol, source=study.protocol_name)
                mdp = protocol.domain.load()
                cache = self._caches.setdefault(f"{mdp.name}/{mdp.instance}", ModelCache())
                clip_url = self.clip_url(study) if self.clip_url else None
                ctx = SessionContext(protocol, mdp, cache, clip_url)
                self._contexts[study.id] = ctx
            return ctx

    def participant_context(self, participant: Participant) -> SessionContext:
        """The context of ``participant``'s study, loading the study row only on first use."""
        ctx = self._contexts.get(participant.study_id)  # a plain dict read (atomic under the GIL)
        return ctx if ctx is not None else self.context(participant.study)

    def participant_lock(self, token: str) -> threading.Lock:
        """Serialises one participant's requests within this process (SQLite has no row lock)."""
        with self._guard:
            return self._locks.setdefault(token, threading.Lock())

    def participant_url(self, participant: Participant) -> str:
        return f"{self.base_url}/s/{participant.token}"


# -- studies ----------------------------------------------------------------------------------


def create_study(session: Session, runtime: Runtime, protocol_name: str) -> Study:
    protocol = load_protocol(protocol_name)  # ProtocolError lists every problem
    return crud.create_study(session, code=secrets.token_urlsafe(6).replace("-", "x"),
                             protocol_name=protocol_name,
                             protocol=protocol.model_dump(mode="json"), seed=protocol.seed,
                             now=now())


def get_study(session: Session, study_id: int) -> Study:
    study = crud.get_study(session, study_id)
    if study is None:
        raise NotFoundError(f"no study with id {study_id}")
    return study


def add_participants(session: Session, runtime: Runtime, study: Study, count: int = 1,
                     label: str | None = None,
                     external_id: str | None = None) -> list[Participant]:
    """New participants, each given the least-used condition order (balanced as they join)."""
    if study.closed:
        raise GoneError("the study is closed to new participants")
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
                                            now=now(), external_id=external_id, label=label))
    session.commit()
    return created


def recruitment_parameter(session: Session, runtime: Runtime, code: str) -> str:
    """The query parameter carrying the platform's participant ID (e.g. PROLIFIC_PID)."""
    study = crud.get_study_by_code(session, code)
    if study is None:
        raise NotFoundError(f"no study with code {code!r}")
    return runtime.context(study).protocol.recruitment.id_parameter


def join(session: Session, runtime: Runtime, code: str, external_id: str) -> Participant:
    """The participant of a recruitment-platform ID: created once, resumed afterwards."""
    study = crud.get_study_by_code(session, code)
    if study is None:
        raise NotFoundError(f"no study with code {code!r}")
    existing = crud.get_participant_by_external_id(session, study.id, external_id)
    if existing is not None:
        return existing
    try:
        return add_participants(session, runtime, study, external_id=external_id)[0]
    except IntegrityError:
        # A concurrent click created it first (unique study_id + external_id): resume that one.
        session.rollback()
        existing = crud.get_participant_by_external_id(session, study.id, external_id)
        if existing is None:
            raise
        return existing


def study_overview(session: Session, runtime: Runtime, study: Study) -> dict[str, Any]:
    ctx = runtime.context(study)
    orders = ctx.protocol.condition_orders()
    counts = crud.order_counts(session, study.id, len(orders))
    participants = []
    for p in study.participants:
        step = current_step(ctx, p.state)
        participants.append({"id": p.id, "label": p.label, "status": p.status,
                             "order": p.condition_order, "phase": step["phase"],
                             "condition": step["condition"], "kind": step["kind"],
                             "step_id": step["step_id"], "progress": step["progress"],
                             "created_at": p.created_at.isoformat(),
                             "last_activity_at": p.last_activity_at.isoformat()})
    return {"id": study.id, "code": study.code, "protocol": study.protocol_name,
            "title": ctx.protocol.title, "closed": study.closed,
            "join_url": f"{runtime.base_url}/join/{study.code}"
                        f"?{ctx.protocol.recruitment.id_parameter}=...",
            "orders": [{"order": list(o), "participants": n} for o, n in zip(orders, counts,
                                                                               strict=True)],
            "participants": participants}


# -- a participant's steps --------------------------------------------------------------------


def _participant(session: Session, token: str, lock: bool = False) -> Participant:
    participant = (crud.lock_participant if lock else crud.get_participant)(session, token)
    if participant is None:
        raise NotFoundError("no session with this token")
    return participant


def get_step(session: Session, runtime: Runtime, token: str) -> dict[str, Any]:
    participant = _participant(session, token)
    return current_step(runtime.participant_context(participant), participant.state)


def post_step(session: Session, runtime: Runtime, token: str, step_id: int,
              body: dict[str, Any]) -> Outcome:
    """Answer the current step; state and records are committed together."""
    with runtime.participant_lock(token):
        participant = _participant(session, token, lock=True)
        if participant.status in ("withdrawn", "paused"):
            raise GoneError(f"this session is {participant.status}")
        ctx = runtime.participant_context(participant)
        stamp = now()
        outcome = answer_step(ctx, participant.state, step_id, body, stamp.isoformat())
        if outcome.duplicate:
            session.rollback()  # release the row lock; nothing was written
            return outcome
        crud.save_answer(session, participant=participant, state=outcome.state,
                         records=outcome.records, now=stamp,
                         completed=outcome.step["kind"] == "done")
        return outcome
