"""The participant's step API: one token, one session, nothing else."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Body, HTTPException, status
from fastapi.responses import JSONResponse

from app.api import service
from app.api.deps import RuntimeDep, SessionDep
from app.study.session import StepConflictError, StepError

router = APIRouter(prefix="/api/session", tags=["participant"])


@router.get("/{token}/step")
def get_step(token: str, db: SessionDep, runtime: RuntimeDep) -> dict[str, Any]:
    try:
        return service.get_step(db, runtime, token)
    except service.NotFoundError as exc:
        raise HTTPException(status.HTTP_404_NOT_FOUND, str(exc)) from None


@router.post("/{token}/step/{step_id}")
def post_step(token: str, step_id: int, db: SessionDep, runtime: RuntimeDep,
              body: Annotated[Any, Body()]) -> Any:
    try:
        return service.post_step(db, runtime, token, step_id, body).step
    except service.NotFoundError as exc:
        raise HTTPException(status.HTTP_404_NOT_FOUND, str(exc)) from None
    except service.GoneError as exc:
        raise HTTPException(status.HTTP_403_FORBIDDEN, str(exc)) from None
    except StepConflictError as exc:
        return JSONResponse(status_code=status.HTTP_409_CONFLICT,
                            content={"detail": str(exc),
                                     "current_step_id": exc.current_step_id})
    except StepError as exc:
        return JSONResponse(status_code=status.HTTP_422_UNPROCESSABLE_CONTENT,
                            content={"detail": [{"loc": ["body", *exc.field.split(".")],
                                                 "msg": exc.message, "field": exc.field}]})
