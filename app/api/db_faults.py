"""A database that cannot be reached: 503 with ``Retry-After``, one log line, and ``/readyz``.

While PostgreSQL is down (restarted, failed over, a network cut) every request that needs it
fails in the driver. Without these handlers that is an unhandled exception: a 500 and a
traceback per request. Here it is a 503 with ``Retry-After`` and the one error body, which the
participant page takes as "connection lost, try the same answer again" (an answer is
idempotent, so a retry after a 503 can never count twice), and one warning line per failure.

``/readyz`` asks the database itself, with a short timeout, so a proxy or an orchestrator
takes a host out while its database is gone; ``/healthz`` stays the process's liveness.
"""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request, status
from fastapi.responses import JSONResponse
from sqlalchemy import Engine, create_engine, text
from sqlalchemy.exc import DBAPIError, OperationalError
from sqlalchemy.exc import TimeoutError as PoolTimeoutError
from sqlalchemy.pool import NullPool

from app.api.errors import error_response
from app.db.engine import make_engine

log = logging.getLogger("afs_study.db")

#: Seconds a client should wait before it tries again (a database restart takes a few).
RETRY_AFTER_SECONDS = 2
#: Seconds ``/readyz`` waits for the database before it calls the host not ready.
READY_TIMEOUT_SECONDS = 2

UNAVAILABLE = "the database cannot be reached just now; try again shortly"


def is_connection_fault(exc: BaseException) -> bool:
    """Whether ``exc`` says the database is out of reach (not that a statement was wrong)."""
    if isinstance(exc, OperationalError | PoolTimeoutError):
        return True
    return isinstance(exc, DBAPIError) and exc.connection_invalidated


def unavailable_response() -> JSONResponse:
    return error_response(status.HTTP_503_SERVICE_UNAVAILABLE, UNAVAILABLE,
                          headers={"Retry-After": str(RETRY_AFTER_SECONDS)})


def _short(exc: BaseException) -> str:
    """The driver's first line (a connection error's message names the host, not a secret)."""
    original = getattr(exc, "orig", None) or exc
    first = str(original).strip().splitlines()
    return f"{type(original).__name__}: {first[0] if first else ''}"[:300]


def _route_of(request: Request) -> str:
    """The route's template (``/api/session/{token}/step``), never the token itself."""
    route = request.scope.get("route")
    return getattr(route, "path", None) or "(no route)"


def _database_fault(request: Request, exc: Exception) -> JSONResponse:
    if not is_connection_fault(exc):
        raise exc  # a wrong statement is a bug: a 500 with its traceback
    log.warning("database unavailable: %s %s -> 503 (%s)", request.method, _route_of(request),
                _short(exc))
    _count_fault(request)
    return unavailable_response()


def _count_fault(request: Request) -> None:
    counter = getattr(request.app.state, "count_database_error", None)
    if counter is not None:
        counter()


def readiness_engine(url: str) -> Engine:
    """An engine of its own for ``/readyz``: no pool to wait on, a short connect timeout."""
    if url.startswith("sqlite"):
        return make_engine(url)
    url = url.replace("postgresql://", "postgresql+psycopg://", 1)
    return create_engine(url, poolclass=NullPool,
                         connect_args={"connect_timeout": READY_TIMEOUT_SECONDS})


def install(app: FastAPI, database_url: str) -> None:
    """The handlers and ``/readyz`` on ``app``."""
    app.add_exception_handler(OperationalError, _database_fault)
    app.add_exception_handler(DBAPIError, _database_fault)
    app.add_exception_handler(PoolTimeoutError, _database_fault)
    engine = readiness_engine(database_url)
    app.state.readiness_engine = engine

    @app.get("/readyz", include_in_schema=False, response_model=None)
    def ready() -> dict[str, Any] | JSONResponse:
        try:
            with engine.connect() as connection:
                if engine.dialect.name == "postgresql":
                    connection.execute(text(
                        f"SET statement_timeout = {READY_TIMEOUT_SECONDS * 1000}"))
                connection.execute(text("SELECT 1"))
        except DBAPIError as exc:
            log.warning("not ready: %s", _short(exc))
            return unavailable_response()
        return {"status": "ready"}
