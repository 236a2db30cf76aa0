"""Dependencies injected into the routes: database session, runtime, admin check."""

from __future__ import annotations

import secrets
from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, HTTPException, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.orm import Session

from app.api.service import Runtime


def get_db(request: Request) -> Iterator[Session]:
    with request.app.state.session_factory() as session:
        yield session


def get_runtime(request: Request) -> Runtime:
    return request.app.state.runtime


_bearer = HTTPBearer(auto_error=False)


def require_admin(
        request: Request,
        credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]) -> None:
    """Experimenter routes: ``Authorization: Bearer <AFS_ADMIN_TOKEN>`` (or the console cookie)."""
    token = credentials.credentials if credentials else request.cookies.get("afs_admin")
    if not token:
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, "the admin token is required",
                            headers={"WWW-Authenticate": "Bearer"})
    if not secrets.compare_digest(token, request.app.state.admin_token):
        raise HTTPException(status.HTTP_403_FORBIDDEN, "the admin token is not valid")


SessionDep = Annotated[Session, Depends(get_db)]
RuntimeDep = Annotated[Runtime, Depends(get_runtime)]
CurrentAdmin = Depends(require_admin)
