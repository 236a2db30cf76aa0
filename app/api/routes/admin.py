"""Experimenter JSON API for the console (admin token): studies, participants, exports, report."""

from __future__ import annotations

import base64
import io
import tempfile
import zipfile
from pathlib import Path
from typing import Any, Literal

from fastapi import APIRouter, HTTPException, status
from fastapi.responses import Response
from pydantic import BaseModel

from app.analysis.exports import EXPORT_NAMES
from app.analysis.report import figures, report_html, report_html_body, write_report
from app.api import console_service as console
from app.api import service
from app.api.deps import CurrentAdmin, RuntimeDep, SessionDep

router = APIRouter(prefix="/api", tags=["experimenter"], dependencies=[CurrentAdmin])


class StatusUpdate(BaseModel):
    status: Literal["active", "paused", "withdrawn"]


def _study(db, study_id: int):
    try:
        return service.get_study(db, study_id)
    except service.NotFoundError as exc:
        raise HTTPException(status.HTTP_404_NOT_FOUND, str(exc)) from None


def _attachment(content: bytes | str, filename: str, media_type: str) -> Response:
    return Response(content, media_type=media_type,
                    headers={"Content-Disposition": f'attachment; filename="{filename}"'})


@router.get("/protocols")
def list_protocols() -> list[dict[str, Any]]:
    return console.protocols()


@router.get("/studies")
def list_studies(db: SessionDep) -> list[dict[str, Any]]:
    return console.list_studies(db)


@router.get("/studies/{study_id}/settings")
def study_settings(study_id: int, db: SessionDep, runtime: RuntimeDep) -> dict[str, Any]:
    return console.study_settings(runtime, _study(db, study_id))


@router.get("/studies/{study_id}/progress")
def study_progress(study_id: int, db: SessionDep, runtime: RuntimeDep) -> dict[str, Any]:
    return console.progress(db, runtime, _study(db, study_id))


@router.post("/studies/{study_id}/close")
def close_study(study_id: int, db: SessionDep) -> dict[str, Any]:
    study = _study(db, study_id)
    try:
        console.close_study(db, study)
    except service.GoneError as exc:
        raise HTTPException(status.HTTP_409_CONFLICT, str(exc)) from None
    return {"id": study.id, "closed": True}


@router.get("/studies/{study_id}/participants/{participant_id}")
def participant_detail(study_id: int, participant_id: int, db: SessionDep,
                       runtime: RuntimeDep) -> dict[str, Any]:
    try:
        return console.detail(db, runtime, _study(db, study_id), participant_id)
    except service.NotFoundError as exc:
        raise HTTPException(status.HTTP_404_NOT_FOUND, str(exc)) from None


@router.patch("/studies/{study_id}/participants/{participant_id}")
def set_participant_status(study_id: int, participant_id: int, body: StatusUpdate,
                           db: SessionDep) -> dict[str, Any]:
    try:
        p = console.set_status(db, _study(db, study_id), participant_id, body.status)
    except service.NotFoundError as exc:
        raise HTTPException(status.HTTP_404_NOT_FOUND, str(exc)) from None
    except console.TransitionError as exc:
        raise HTTPException(status.HTTP_409_CONFLICT, str(exc)) from None
    return {"id": p.id, "status": p.status}


@router.delete("/studies/{study_id}/participants/{participant_id}",
               status_code=status.HTTP_204_NO_CONTENT)
def delete_participant(study_id: int, participant_id: int, db: SessionDep) -> Response:
    try:
        console.delete_participant(db, _study(db, study_id), participant_id)
    except service.NotFoundError as exc:
        raise HTTPException(status.HTTP_404_NOT_FOUND, str(exc)) from None
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.get("/studies/{study_id}/export/codebook.md")
def export_codebook_markdown(study_id: int, db: SessionDep) -> Response:
    study = _study(db, study_id)
    return _attachment(console.exports(db, study).codebook_markdown(),
                       f"study{study_id}_codebook.md", "text/markdown; charset=utf-8")


@router.get("/studies/{study_id}/exports.zip")
def export_all(study_id: int, db: SessionDep) -> Response:
    """Every export and the codebook in one ZIP file."""
    study = _study(db, study_id)
    export = console.exports(db, study)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for name in EXPORT_NAMES:
            archive.writestr(f"study{study_id}/{name}.csv", export.csv(name))
        archive.writestr(f"study{study_id}/codebook.md", export.codebook_markdown())
    return _attachment(buffer.getvalue(), f"study{study_id}_exports.zip", "application/zip")


@router.get("/studies/{study_id}/analysis")
def analysis(study_id: int, db: SessionDep) -> dict[str, Any]:
    """The analysis as data, and as the HTML fragment the console's report page shows."""
    result, scores, title = console.analysis(db, _study(db, study_id))
    images = {k: "data:image/png;base64," + base64.b64encode(v).decode()
              for k, v in figures(result, scores).items()}
    return {"title": title, "analysis": result.to_dict(),
            "html": report_html_body(result, images, title)}


@router.get("/studies/{study_id}/report.html")
def report_page(study_id: int, db: SessionDep) -> Response:
    result, scores, title = console.analysis(db, _study(db, study_id))
    return _attachment(report_html(result, figures(result, scores), title),
                       f"study{study_id}_report.html", "text/html; charset=utf-8")


@router.get("/studies/{study_id}/report.zip")
def report_archive(study_id: int, db: SessionDep) -> Response:
    """report.md with its figures, report.html, analysis.json and the result tables."""
    result, scores, title = console.analysis(db, _study(db, study_id))
    buffer = io.BytesIO()
    with tempfile.TemporaryDirectory() as tmp, zipfile.ZipFile(buffer, "w",
                                                               zipfile.ZIP_DEFLATED) as archive:
        for path in write_report(result, scores, tmp, title=title):
            archive.write(path, f"study{study_id}_report/{Path(path).relative_to(tmp)}")
    return _attachment(buffer.getvalue(), f"study{study_id}_report.zip", "application/zip")
