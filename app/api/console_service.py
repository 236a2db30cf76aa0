"""What the experimenter console does, in plain functions (the routes map errors to HTTP).

Studies with their settings and counterbalancing balance, participants' live progress, pausing,
withdrawing and deleting participants, closing a study, a participant's detail, and the
analysis report.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from sqlalchemy.orm import Session

from app.afs.formats import get_format
from app.afs.selection import ClusterStateSelector
from app.afs.strategies import make_selectors
from app.analysis.catalogue import EXPORT_NAMES, PRIVATE_EXPORT
from app.analysis.detail import participant_detail
from app.analysis.inclusion import Inclusion
from app.analysis.options import DEFAULT_POSTHOC
from app.api.runtime import Runtime, iso
from app.db import crud
from app.db.models import Participant, Study
from app.study.errors import ConflictError, NotFoundError
from app.study.machine import current_step

if TYPE_CHECKING:
    from app.analysis.exports import StudyExport

#: Withdrawn and test participants left out (the exports' default).
DEFAULT_INCLUSION = Inclusion()

#: status -> the statuses it may be set to from the console. Anyone can be withdrawn, also
#: after finishing (consent can be withdrawn afterwards); reinstating ("active") a participant
#: who had finished makes them "completed" again.
TRANSITIONS: dict[str, tuple[str, ...]] = {
    "active": ("paused", "withdrawn"),
    "paused": ("active", "withdrawn"),
    "withdrawn": ("active",),
    "completed": ("withdrawn",),
}


def list_studies(session: Session) -> list[dict[str, Any]]:
    out = []
    for study in crud.list_studies(session):
        statuses = [p.status for p in study.participants]
        out.append({"id": study.id, "code": study.code, "protocol": study.protocol_name,
                    "title": study.protocol.get("title", study.protocol_name),
                    "closed": study.closed, "is_preview": bool(study.is_preview),
                    "created_at": iso(study.created_at),
                    "participants": len(statuses),
                    "completed": statuses.count("completed")})
    return out


def study_settings(runtime: Runtime, study: Study) -> dict[str, Any]:
    """The protocol as an experimenter needs to see it."""
    protocol = runtime.context(study).protocol
    return {
        "id": protocol.id, "title": protocol.title, "description": protocol.description,
        "seed": protocol.seed,
        "domain": {"name": protocol.domain.name, "instance": protocol.domain.instance},
        "formats": [{"id": f, "title": get_format(f).title} for f in protocol.formats],
        "conditions": [{"name": c.name, "strategy": c.strategy, "budget": c.budget,
                        "n_critical": c.n_critical,
                        "n_clusters": c.n_clusters if _clusters(c.strategy) else None,
                        "clustering": c.clustering, "stopping": c.stopping,
                        "fixed_format": c.fixed_format if c.strategy == "afs_fixed_dam" else None,
                        "description": c.description.strip()}
                       for c in protocol.conditions],
        "training": {"practice_queries": protocol.training.practice_queries,
                     "skippable": protocol.training.skippable,
                     "after_format": list(protocol.training.after_format)},
        "preferences": protocol.preferences.source,
        "questionnaires": protocol.questionnaires.model_dump(),
        "counterbalancing": protocol.counterbalancing.model_dump(),
        "tlx": protocol.tlx.model_dump(),
        "recruitment": {"id_parameter": protocol.recruitment.id_parameter,
                        "abandon_after_minutes": protocol.recruitment.abandon_after_minutes},
        "completion": protocol.completion.model_dump(),
        "protocol_ref": study.protocol_name, "is_preview": bool(study.is_preview),
    }


def _clusters(strategy: str) -> bool:
    """Whether the strategy picks its critical states by clustering (Alg. 1)."""
    return isinstance(make_selectors(strategy)[0], ClusterStateSelector)


def participant(session: Session, study: Study, participant_id: int) -> Participant:
    found = crud.get_study_participant(session, study.id, participant_id)
    if found is None:
        raise NotFoundError(f"study {study.id} has no participant {participant_id}")
    return found


def set_status(session: Session, runtime: Runtime, study: Study, participant_id: int,
               status: str) -> Participant:
    """Pause, resume, withdraw or reinstate a participant."""
    p = participant(session, study, participant_id)
    if status == p.status:
        return p
    if status not in TRANSITIONS.get(p.status, ()):
        raise ConflictError(f"a {p.status} participant cannot be set to {status}")
    if status == "active" and current_step(runtime.participant_context(p), p.state).kind == "done":
        status = "completed"
    crud.set_status(session, participant=p, status=status)
    return p


def delete_participant(session: Session, study: Study, participant_id: int) -> None:
    """Remove a participant and every row of theirs (withdrawn consent)."""
    crud.delete_participant(session, participant=participant(session, study, participant_id))


def delete_by_external_id(session: Session, study: Study, external_id: str) -> list[int]:
    """Delete the participant with this external ID (404 if none); returns the id deleted."""
    found = crud.get_participant_by_external_id(session, study.id, external_id)
    if found is None:
        raise NotFoundError(f"study {study.id} has no participant with this external ID")
    return crud.delete_participants(session, [found])


def delete_test_participants(session: Session, study: Study) -> list[int]:
    """Delete every test participant of the study; returns the ids deleted."""
    return crud.delete_participants(session, [p for p in study.participants if p.is_test])


def close_study(session: Session, study: Study) -> None:
    if study.closed:
        raise ConflictError("the study is already closed")
    crud.close_study(session, study=study)


def detail(session: Session, runtime: Runtime, study: Study, participant_id: int
           ) -> dict[str, Any]:
    p = participant(session, study, participant_id)
    ctx = runtime.context(study)
    step = current_step(ctx, p.state)
    return {"participant": {"id": p.id, "label": p.label, "external_id": p.external_id,
                            "is_test": bool(p.is_test), "status": p.status,
                            "order": p.condition_order, "url": runtime.participant_url(p),
                            "phase": step.phase, "condition": step.condition,
                            "kind": step.kind, "progress": step.progress.model_dump(),
                            "created_at": iso(p.created_at),
                            "last_activity_at": iso(p.last_activity_at)},
            **participant_detail(session, ctx.protocol, ctx.mdp, p)}


def exports(session: Session, study: Study,
            inclusion: Inclusion = DEFAULT_INCLUSION) -> StudyExport:
    from app.analysis.exports import StudyExport  # pandas: loaded where an export is made

    return StudyExport(session, study, include_withdrawn=inclusion.include_withdrawn,
                       include_test=inclusion.include_test)


def export_csv(export: StudyExport, name: str) -> str:
    """One export as CSV: a research table, or the private table of external IDs."""
    from app.analysis.exports import to_csv
    from app.analysis.private import private_participants

    if name == PRIVATE_EXPORT:
        return to_csv(private_participants(export))
    if name not in EXPORT_NAMES:
        raise NotFoundError(f"there is no export {name!r}; expected one of "
                            f"{[*EXPORT_NAMES, PRIVATE_EXPORT]}")
    return export.csv(name)


def analysis(session: Session, study: Study, inclusion: Inclusion = DEFAULT_INCLUSION,
             posthoc: str = DEFAULT_POSTHOC) -> tuple[Any, Any, str]:
    """The study's analysis, its scores and the report's title."""
    from app.analysis.pipeline import analyze_study

    result, scores = analyze_study(exports(session, study, inclusion), posthoc=posthoc)
    return result, scores, f"Analysis of study {study.id} ({study.protocol_name})"
