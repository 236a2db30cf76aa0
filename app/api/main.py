"""The FastAPI application: assembles the routers around one database and one runtime."""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles

from app.api.routes import admin, clips, console, join, pages, session, studies
from app.api.service import Runtime
from app.api.timing import ServerTimingMiddleware
from app.config import get_settings
from app.db.session import make_engine, session_factory
from app.render import ClipCache


def create_app(database_url: str, admin_token: str,
               base_url: str = "http://127.0.0.1:8000",
               clip_dir: str | Path | None = None) -> FastAPI:
    """An app bound to ``database_url`` (migrations are the caller's job, see ``serve``).

    Robot clips come from the cache in ``clip_dir`` (default ``<AFS_DATA_DIR>/clips``, where
    ``afs-study render`` puts them)."""
    app = FastAPI(title="afs-study", summary="Adaptive Feedback Selection study server")
    engine = make_engine(database_url)
    app.state.engine = engine
    app.state.session_factory = session_factory(engine)
    app.state.admin_token = admin_token
    app.state.runtime = Runtime(base_url=base_url)
    for router in (session.router, studies.router, join.router):
        app.include_router(router)
    app.include_router(pages.router)
    app.mount("/static", StaticFiles(directory=pages.FRONTEND_DIR / "static"), name="static")
    app.state.clip_cache = ClipCache(clip_dir or get_settings().data_dir / "clips")
    app.state.runtime.clip_url = clips.clip_url_factory(app.state.clip_cache)
    app.include_router(clips.router)
    app.include_router(admin.router)
    app.include_router(console.router)
    console.mount_static(app)
    app.add_middleware(ServerTimingMiddleware)

    @app.get("/healthz", include_in_schema=False)
    def health() -> dict[str, str]:
        return {"status": "ok"}

    return app
