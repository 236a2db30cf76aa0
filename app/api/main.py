"""The FastAPI application: assembles the routers around one database and one runtime."""

from __future__ import annotations

from fastapi import FastAPI

from app.api.routes import join, session, studies
from app.api.service import Runtime
from app.db.session import make_engine, session_factory


def create_app(database_url: str, admin_token: str,
               base_url: str = "http://127.0.0.1:8000") -> FastAPI:
    """An app bound to ``database_url`` (migrations are the caller's job, see ``serve``)."""
    app = FastAPI(title="afs-study", summary="Adaptive Feedback Selection study server")
    engine = make_engine(database_url)
    app.state.engine = engine
    app.state.session_factory = session_factory(engine)
    app.state.admin_token = admin_token
    app.state.runtime = Runtime(base_url=base_url)
    for router in (session.router, studies.router, join.router):
        app.include_router(router)

    @app.get("/healthz", include_in_schema=False)
    def health() -> dict[str, str]:
        return {"status": "ok"}

    return app
