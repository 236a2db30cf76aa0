"""Dependencies injected into the routes: database session, runtime, admin check."""

from __future__ import annotations

import secrets
from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, HTTPException, Path, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.orm import Session

from app.api import console_auth
from app.api.runtime import Runtime
from app.api.service import get_study
from app.db.models import Study


def get_db(request: Request) -> Iterator[Session]:
    with request.app.state.session_factory() as session:
        yield session


def get_runtime(request: Request) -> Runtime:
    return request.app.state.runtime


SessionDep = Annotated[Session, Depends(get_db)]
RuntimeDep = Annotated[Runtime, Depends(get_runtime)]

_bearer = HTTPBearer(auto_error=False)


#: The console's cookie (a session id, see ``console_auth``; HttpOnly, SameSite=Lax) and the
#: header its scripts send with every request that changes something: a cross-site form cannot
#: set a header, so a cookie-authenticated POST/PATCH/DELETE without it is refused (defence
#: against CSRF on top of SameSite).
ADMIN_COOKIE = "afs_admin"
CONSOLE_HEADER = "X-Requested-With"
CONSOLE_HEADER_VALUE = "afs-console"
_SAFE_METHODS = ("GET", "HEAD", "OPTIONS")


def admin_token_valid(request: Request, token: str | None) -> bool:
    return bool(token) and secrets.compare_digest(str(token).encode(),
                                                  request.app.state.admin_token.encode())


def require_admin(
        request: Request, db: SessionDep,
        credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]) -> None:
    """Experimenter routes: ``Authorization: Bearer <AFS_ADMIN_TOKEN>`` or a console session."""
    if credentials is not None:
        if not admin_token_valid(request, credentials.credentials):
            raise HTTPException(status.HTTP_403_FORBIDDEN, "the admin token is not valid")
        return
    cookie = request.cookies.get(ADMIN_COOKIE)
    if not cookie:
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, "the admin token is required",
                            headers={"WWW-Authenticate": "Bearer"})
    if not console_auth.valid(db, cookie):
        raise HTTPException(status.HTTP_403_FORBIDDEN, "the console session has ended (signed "
                                                       "out or expired): sign in again")
    if (request.method not in _SAFE_METHODS
            and request.headers.get(CONSOLE_HEADER) != CONSOLE_HEADER_VALUE):
        raise HTTPException(status.HTTP_403_FORBIDDEN,
                            f"a console request that changes data needs the header "
                            f"{CONSOLE_HEADER}: {CONSOLE_HEADER_VALUE}")


def is_admin(request: Request, db: Session) -> bool:
    """For the console's HTML pages: the admin token in the header, or a console session."""
    scheme, _, value = request.headers.get("Authorization", "").partition(" ")
    if scheme.lower() == "bearer" and value:
        return admin_token_valid(request, value)
    return console_auth.valid(db, request.cookies.get(ADMIN_COOKIE))


CurrentAdmin = Depends(require_admin)


#: The largest id a row can have (PostgreSQL's integer); larger ids are a 422, not a 500.
MAX_ID = 2**31 - 1
StudyId = Annotated[int, Path(ge=1, le=MAX_ID, description="the study's id")]
ParticipantId = Annotated[int, Path(ge=1, le=MAX_ID, description="the participant's id")]


def study_of_path(study_id: StudyId, db: SessionDep) -> Study:
    """The study named by the route's ``{study_id}`` (404 when there is none)."""
    return get_study(db, study_id)


StudyDep = Annotated[Study, Depends(study_of_path)]
