"""Experimenter API (admin token): studies, participants, progress, exports."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException, status
from fastapi.responses import Response

from app.analysis.exports import EXPORT_NAMES, export_csv
from app.api import service
from app.api.deps import CurrentAdmin, RuntimeDep, SessionDep
from app.api.schemas import ParticipantPublic, ParticipantsCreate, StudyCreate, StudyPublic
from app.study.protocol import ProtocolError

router = APIRouter(prefix="/api/studies", tags=["experimenter"], dependencies=[CurrentAdmin])


def _study(db, study_id: int):
    try:
        return service.get_study(db, study_id)
    except service.NotFoundError as exc:
        raise HTTPException(status.HTTP_404_NOT_FOUND, str(exc)) from None


@router.post("", status_code=status.HTTP_201_CREATED)
def create_study(body: StudyCreate, db: SessionDep, runtime: RuntimeDep) -> StudyPublic:
    try:
        study = service.create_study(db, runtime, body.protocol)
    except ProtocolError as exc:
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_CONTENT,
                            {"message": str(exc), "problems": exc.problems}) from None
    except FileNotFoundError as exc:
        raise HTTPException(status.HTTP_404_NOT_FOUND, str(exc)) from None
    return StudyPublic(id=study.id, code=study.code, protocol=study.protocol_name,
                       closed=study.closed)


@router.get("/{study_id}")
def get_study(study_id: int, db: SessionDep, runtime: RuntimeDep) -> dict[str, Any]:
    return service.study_overview(db, runtime, _study(db, study_id))


@router.post("/{study_id}/participants", status_code=status.HTTP_201_CREATED)
def add_participants(study_id: int, db: SessionDep, runtime: RuntimeDep,
                     body: ParticipantsCreate | None = None) -> list[ParticipantPublic]:
    body = body or ParticipantsCreate()
    try:
        created = service.add_participants(db, runtime, _study(db, study_id), body.count,
                                           body.label)
    except service.GoneError as exc:
        raise HTTPException(status.HTTP_409_CONFLICT, str(exc)) from None
    return [ParticipantPublic(id=p.id, token=p.token, url=runtime.participant_url(p),
                              label=p.label, condition_order=p.condition_order)
            for p in created]


@router.get("/{study_id}/export/{table}.csv")
def export(study_id: int, table: str, db: SessionDep) -> Response:
    if table not in EXPORT_NAMES:
        raise HTTPException(status.HTTP_404_NOT_FOUND,
                            f"unknown table {table!r}; expected one of {list(EXPORT_NAMES)}")
    text = export_csv(db, _study(db, study_id).id, table)
    return Response(text, media_type="text/csv",
                    headers={"Content-Disposition":
                             f'attachment; filename="study{study_id}_{table}.csv"'})
