"""Open recruitment links: /join/{code}?PROLIFIC_PID=... creates or resumes a participant."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Request, status
from fastapi.responses import RedirectResponse

from app.api import service
from app.api.deps import RuntimeDep, SessionDep

router = APIRouter(tags=["participant"])


@router.get("/join/{code}")
def join(code: str, request: Request, db: SessionDep, runtime: RuntimeDep) -> RedirectResponse:
    try:
        parameter = service.recruitment_parameter(db, runtime, code)
    except service.NotFoundError as exc:
        raise HTTPException(status.HTTP_404_NOT_FOUND, str(exc)) from None
    external_id = request.query_params.get(parameter, "").strip()
    if not external_id:
        raise HTTPException(status.HTTP_400_BAD_REQUEST,
                            f"the recruitment link needs the query parameter {parameter}")
    try:
        participant = service.join(db, runtime, code, external_id)
    except service.GoneError as exc:
        raise HTTPException(status.HTTP_409_CONFLICT, str(exc)) from None
    return RedirectResponse(f"/s/{participant.token}", status_code=status.HTTP_303_SEE_OTHER)
