"""The console's sign-in sessions: a random id in the cookie, its hash in the database.

The cookie never holds the admin token: signing in with the token starts a session that ends
at sign-out (its row is deleted, so a copied cookie stops working) or after
``AFS_CONSOLE_SESSION_HOURS``. The row is in the database so that every server process knows
the session.
"""

from __future__ import annotations

import hashlib
import secrets
from dataclasses import dataclass
from datetime import timedelta

from fastapi import Request
from sqlalchemy.orm import Session

from app.api.runtime import now
from app.db import crud

#: A session id as the cookie holds it is 43 characters; anything much longer is not one.
_MAX_ID_LENGTH = 100


@dataclass(frozen=True)
class SessionPolicy:
    hours: float = 12
    secure: bool | None = None  # None: Secure when the request came over https

    def cookie_secure(self, request: Request) -> bool:
        """Whether the cookie gets ``Secure``: the setting, else the request's scheme (which
        a trusted proxy's X-Forwarded-Proto sets, see ``AFS_TRUSTED_PROXIES``)."""
        return self.secure if self.secure is not None else request.url.scheme == "https"


def _hash(session_id: str) -> str:
    return hashlib.sha256(session_id.encode()).hexdigest()


def start(db: Session, policy: SessionPolicy) -> str:
    """A new session; returns the id for the cookie."""
    session_id = secrets.token_urlsafe(32)
    stamp = now()
    crud.add_console_session(db, id_hash=_hash(session_id), now=stamp,
                             expires_at=stamp + timedelta(hours=policy.hours))
    return session_id


def valid(db: Session, session_id: str | None) -> bool:
    if not session_id or len(session_id) > _MAX_ID_LENGTH:
        return False
    return crud.console_session_valid(db, _hash(session_id), now())


def end(db: Session, session_id: str | None) -> None:
    if session_id and len(session_id) <= _MAX_ID_LENGTH:
        crud.delete_console_session(db, id_hash=_hash(session_id))
