"""What an operator watches: ``/metrics`` (Prometheus text format, admin token) and JSON logs.

Metrics come from ``prometheus_client``: requests by method, route template and status, and
their latency (never by path: a path holds a participant's token), retraining time, database
errors, and the participants active in the last ten minutes (read at each scrape). With
several server processes each writes its samples to ``PROMETHEUS_MULTIPROC_DIR`` (``serve``
sets a fresh folder) and a scrape of any of them sums them all.

``AFS_LOG_FORMAT=json`` writes one JSON object per line. Every request has an id: the
client's (or the proxy's) ``X-Request-ID`` when it is a plain short token, else a new one; it
goes back in the response's ``X-Request-ID`` and into every log line of the request.
"""

from __future__ import annotations

import json
import logging
import os
import re
import time
import uuid
from collections.abc import Sequence
from contextvars import ContextVar
from datetime import UTC, datetime, timedelta
from typing import Any

from fastapi import FastAPI, Request
from fastapi.responses import Response
from prometheus_client import (
    CONTENT_TYPE_LATEST,
    CollectorRegistry,
    Counter,
    Histogram,
    generate_latest,
)
from prometheus_client.core import GaugeMetricFamily
from prometheus_client.registry import Collector
from sqlalchemy import func, select
from sqlalchemy.exc import DBAPIError
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.db.models import Participant
from app.study.records import IterationRecord

REQUEST_ID_HEADER = "X-Request-ID"
_REQUEST_ID = re.compile(r"[A-Za-z0-9._-]{1,64}")
request_id: ContextVar[str] = ContextVar("request_id", default="-")

#: Active: a participant in the study who sent something in the last so many minutes.
ACTIVE_MINUTES = 10

REQUESTS = Counter("afs_requests_total", "HTTP requests answered",
                   ["method", "route", "status"])
LATENCY = Histogram("afs_request_seconds", "Time from a request's arrival to its response's "
                    "headers", ["method", "route"],
                    buckets=(0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30))
RETRAIN = Histogram("afs_retrain_seconds", "Answers that end a learning round (the learner "
                    "observes, retrains and proposes the next round inside the request)",
                    buckets=(0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30))
DATABASE_ERRORS = Counter("afs_database_errors_total",
                          "Requests answered 503 because the database could not be reached")


def observe_answer(records: Sequence[object], seconds: float) -> None:
    """Count an answer's time as retraining time when it ended a learning round."""
    if any(isinstance(r, IterationRecord) for r in records):
        RETRAIN.observe(seconds)


class RequestMiddleware:
    """The request id and the request metrics (a plain ASGI middleware)."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        given = dict(scope.get("headers") or []).get(REQUEST_ID_HEADER.lower().encode(), b"")
        rid = given.decode("latin-1")
        if not _REQUEST_ID.fullmatch(rid):
            rid = uuid.uuid4().hex
        token = request_id.set(rid)
        start = time.perf_counter()
        status = 500

        async def send_with_id(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = message["status"]
                headers = list(message.get("headers", []))
                headers.append((REQUEST_ID_HEADER.lower().encode(), rid.encode()))
                message = {**message, "headers": headers}
            await send(message)

        try:
            await self.app(scope, receive, send_with_id)
        finally:
            route = getattr(scope.get("route"), "path", None) or "(no route)"
            method = scope.get("method", "")
            REQUESTS.labels(method, route, str(status)).inc()
            LATENCY.labels(method, route).observe(time.perf_counter() - start)
            request_id.reset(token)


class ActiveParticipants(Collector):
    """``afs_active_participants``: read from the database when scraped."""

    def __init__(self, app: FastAPI) -> None:
        self.app = app

    def collect(self) -> Any:
        since = datetime.now(UTC) - timedelta(minutes=ACTIVE_MINUTES)
        try:
            with self.app.state.session_factory() as session:
                n = session.scalar(select(func.count()).select_from(Participant).where(
                    Participant.last_activity_at >= since, Participant.status == "active"))
        except DBAPIError:  # the database is away: the other metrics still matter most now
            return
        yield GaugeMetricFamily("afs_active_participants", f"Participants who sent something "
                                f"in the last {ACTIVE_MINUTES} minutes", value=n or 0)


def metrics_text(app: FastAPI) -> bytes:
    """Every process's samples (multiprocess mode) or this one's, and the database's gauge."""
    registry = CollectorRegistry()
    if os.environ.get("PROMETHEUS_MULTIPROC_DIR"):
        from prometheus_client import multiprocess

        multiprocess.MultiProcessCollector(registry)
    else:
        for collector in (REQUESTS, LATENCY, RETRAIN, DATABASE_ERRORS):
            registry.register(collector)
    registry.register(ActiveParticipants(app))
    return generate_latest(registry)


def install(app: FastAPI, admin: Any) -> None:
    """``/metrics`` behind ``admin`` (the admin dependency), the middleware, the error count."""
    app.state.count_database_error = DATABASE_ERRORS.inc

    @app.get("/metrics", include_in_schema=False, dependencies=[admin])
    def metrics(request: Request) -> Response:
        return Response(metrics_text(request.app), media_type=CONTENT_TYPE_LATEST)

    app.add_middleware(RequestMiddleware)


class JsonFormatter(logging.Formatter):
    """One JSON object per line: time, level, logger, message, request id (and an error)."""

    def format(self, record: logging.LogRecord) -> str:
        entry = {"time": datetime.fromtimestamp(record.created, UTC).isoformat(),
                 "level": record.levelname, "logger": record.name,
                 "message": record.getMessage(), "request_id": request_id.get()}
        if record.exc_info:
            entry["error"] = self.formatException(record.exc_info)
        return json.dumps(entry, ensure_ascii=False)


def log_config(log_format: str) -> dict[str, Any] | None:
    """uvicorn's ``log_config`` for ``AFS_LOG_FORMAT`` (None: uvicorn's own, plain text)."""
    if log_format != "json":
        return None
    handler = {"class": "logging.StreamHandler", "formatter": "json",
               "stream": "ext://sys.stderr"}
    return {"version": 1, "disable_existing_loggers": False,
            "formatters": {"json": {"()": JsonFormatter}},
            "handlers": {"default": handler},
            "loggers": {name: {"handlers": ["default"], "level": "INFO", "propagate": False}
                        for name in ("uvicorn", "uvicorn.error", "uvicorn.access",
                                     "afs_study")}}
