"""The FastAPI application: assembles the routers around one database and one runtime."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi
from pydantic.json_schema import models_json_schema

from app.afs import memo
from app.api import db_faults, errors, headers, observability
from app.api.capacity import Pool
from app.api.console_auth import SessionPolicy
from app.api.deps import CurrentAdmin
from app.api.frontend import mount_static
from app.api.jobs import ReportQueue
from app.api.limits import BodyLimitMiddleware
from app.api.ratelimit_store import shared_limits
from app.api.routes import (
    analysis,
    clips,
    console,
    exports,
    jobs,
    join,
    pages,
    participants,
    protocols,
    steps,
    studies,
)
from app.api.runtime import Runtime
from app.api.timing import ServerTimingMiddleware
from app.config import Settings, get_settings
from app.db.engine import session_factory
from app.render import ClipCache
from app.study.protocol import Protocol
from app.study.stages import ANSWER_MODELS

ROUTERS = (steps, join, protocols, studies, participants, exports, analysis, jobs, clips, pages,
           console)


def create_app(database_url: str, admin_token: str,
               base_url: str = "http://127.0.0.1:8000",
               clip_dir: str | Path | None = None,
               protocol_dir: str | Path | None = None,
               settings: Settings | None = None) -> FastAPI:
    """An app bound to ``database_url`` (migrations are the caller's job, see ``serve``).

    Robot clips come from the cache in ``clip_dir`` (default ``<AFS_DATA_DIR>/clips``, where
    ``afs-study render`` puts them); protocols from ``study_protocols/`` and ``protocol_dir``
    (default ``AFS_PROTOCOL_DIR``); the rest (body size limit, rate limits, console sessions,
    trusted proxies) from ``settings`` (default: the environment's)."""
    app = FastAPI(title="afs-study", summary="Adaptive Feedback Selection study server",
                  version="0.1.0")
    settings = settings or get_settings()
    engine = Pool.of(settings).engine(database_url)
    app.state.engine = engine
    app.state.session_factory = session_factory(engine)
    app.state.reports = ReportQueue(database_url, app.state.session_factory)
    app.router.add_event_handler("shutdown", app.state.reports.stop)
    app.state.admin_token = admin_token
    app.state.limits = shared_limits(settings.signin_per_minute,
                                     settings.join_per_address_per_hour,
                                     settings.join_per_study_per_minute, engine,
                                     settings.redis_url)
    app.state.console_session = SessionPolicy(settings.console_session_hours,
                                              settings.cookie_secure)
    app.state.runtime = Runtime(base_url=base_url,
                                clip_cache=ClipCache(clip_dir or settings.data_dir / "clips"),
                                protocol_dir=protocol_dir or settings.protocol_dir,
                                study_cache_size=settings.study_cache_size,
                                model_cache_size=settings.model_cache_size,
                                clip_options=settings.clip_options(),
                                clip_base_url=settings.clip_base_url)
    memo.resize("domains", settings.domain_cache_size)
    memo.resize("participants", settings.participant_cache_size)
    for module in ROUTERS:
        app.include_router(module.router)
    mount_static(app)
    errors.install(app)
    db_faults.install(app, database_url)
    observability.install(app, CurrentAdmin)
    app.add_middleware(ServerTimingMiddleware)
    # Inside the headers' layer (which sees the client first), outside everything else, so that
    # no other part of the app reads a body over the limit.
    app.add_middleware(BodyLimitMiddleware, max_bytes=settings.max_body_bytes,
                       larger={protocols.router.prefix: protocols.MAX_PROTOCOL_BYTES})
    headers.install(app, settings.trusted_proxies)  # outermost: every layer sees the client
    app.openapi = lambda: _openapi(app)

    @app.get("/healthz", include_in_schema=False)
    def health() -> dict[str, str]:
        return {"status": "ok"}

    return app


def _openapi(app: FastAPI) -> dict[str, Any]:
    """FastAPI's schema, with the step endpoint's answer bodies and the protocol among the
    components (those endpoints read their bodies themselves: which body a step takes depends
    on the step, and a protocol comes as YAML or JSON), a 413 on every operation that takes a
    body, and FastAPI's default 422 body replaced by the one error body every route answers
    with."""
    if app.openapi_schema is None:
        schema = get_openapi(title=app.title, version=app.version, summary=app.summary,
                             routes=app.routes)
        _, definitions = models_json_schema(
            [(m, "validation") for m in (*ANSWER_MODELS, Protocol)],
            ref_template="#/components/schemas/{model}")
        components = schema.setdefault("components", {}).setdefault("schemas", {})
        components.update(definitions.get("$defs", {}))
        for name in ("HTTPValidationError", "ValidationError"):
            components.pop(name, None)
        for path in schema["paths"].values():
            for operation in path.values():
                if "requestBody" in operation:  # BodyLimitMiddleware
                    operation["responses"].setdefault("413", _error_ref(413))
                default = operation.get("responses", {}).get("422", {})
                if "HTTPValidationError" in str(default):
                    operation["responses"]["422"] = _error_ref(422)
        app.openapi_schema = schema
    return app.openapi_schema


def _error_ref(code: int) -> dict[str, Any]:
    """A documented error status of the one error body (``errors.ErrorBody``)."""
    return {"description": errors.responses(code)[code]["description"],
            "content": {"application/json": {"schema": {
                "$ref": "#/components/schemas/ErrorBody"}}}}
