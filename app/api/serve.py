"""``afs-study serve``: migrate, create the demo study on an empty database, run uvicorn."""

from __future__ import annotations

import argparse
import json
import logging
import os
from typing import TYPE_CHECKING

from app.api.capacity import usable_cpus
from app.config import AdminToken, Settings, weak_admin_token_warning

if TYPE_CHECKING:
    from fastapi import FastAPI

log = logging.getLogger("afs_study")

DEMO_PROTOCOL = "kinova_delivery"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=8000)
    parser.add_argument("--database-url", default=None,
                        help="SQLAlchemy URL; default: SQLite file var/afs-study.db "
                             "(or AFS_DATABASE_URL)")
    parser.add_argument("--workers", type=int, default=None,
                        help="server processes (AFS_WORKERS); default 1 on SQLite, two per CPU "
                             "core on PostgreSQL")
    parser.add_argument("--no-demo", action="store_true",
                        help="do not create the demo study on an empty database")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from app.api.capacity import Pool, check_connections
    from app.api.main import create_app
    from app.api.observability import log_config
    from app.db.engine import run_migrations
    from app.db.migrate import one_host_at_a_time

    settings = Settings()
    if args.database_url:
        settings.database_url = args.database_url
    if "AFS_BASE_URL" not in os.environ:
        host = "127.0.0.1" if args.host in ("0.0.0.0", "::") else args.host
        settings.base_url = f"http://{host}:{args.port}"
    url = settings.resolved_database_url()
    workers = worker_count(args.workers, url)
    admin = settings.resolved_admin_token()
    token = admin.token
    with one_host_at_a_time(url):  # hosts started together migrate and seed once
        run_migrations(url)
        app = create_app(url, token, settings.base_url, settings=settings)
        _first_start(app, settings.base_url, demo=not args.no_demo)
    check_connections(app.state.engine, workers, Pool.of(settings))
    print(f"Experimenter console: {settings.base_url}/console ({_admin_token_line(admin)})")
    warning = weak_admin_token_warning(token)
    if warning:
        logging.basicConfig(format="%(levelname)s:     %(message)s")
        log.warning(warning)
    print(f"Experimenter API:     {settings.base_url}/docs  (Authorization: Bearer <token>)")
    print(f"Server processes:     {workers}")
    app.state.engine.dispose()
    _metrics_folder(settings, workers)
    _lean_workers(app, settings, workers)
    # The workers build their own app from the same settings (app.api.asgi).
    os.environ.update(AFS_DATABASE_URL=url, AFS_ADMIN_TOKEN=token,
                      AFS_BASE_URL=settings.base_url, AFS_DATA_DIR=str(settings.data_dir),
                      AFS_SUPERVISOR_PID=str(os.getpid()) if workers > 1 else "")
    # proxy_headers=False: uvicorn would otherwise believe X-Forwarded-* from 127.0.0.1; the
    # app believes them only from AFS_TRUSTED_PROXIES (app.api.headers).
    uvicorn.run("app.api.asgi:app_from_settings", factory=True, host=args.host,
                port=args.port, workers=workers, log_level="info", proxy_headers=False,
                log_config=log_config(settings.log_format) or uvicorn.config.LOGGING_CONFIG,
                **_worker_patience())
    return 0


def _metrics_folder(settings: Settings, workers: int) -> None:
    """Several workers write their metrics into a folder a scrape sums (emptied at start)."""
    if workers < 2:
        return
    import shutil

    folder = settings.data_dir / "metrics"
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    os.environ["PROMETHEUS_MULTIPROC_DIR"] = str(folder.resolve())


def _lean_workers(app: FastAPI, settings: Settings, workers: int) -> None:
    """Several workers run without docstrings (``PYTHONOPTIMIZE=2``, unless the environment
    sets it): the numerical libraries' docstrings, some built at import (SciPy's distributions),
    are about 20 MB of each worker's 200 (``benchmarks/worker_memory.py``). The API's schema,
    whose descriptions are the routes' docstrings, is built here, where they are kept, and the
    workers serve it from the file (``app.api.asgi``)."""
    if workers < 2:
        return
    schema = settings.data_dir / "openapi.json"
    schema.parent.mkdir(parents=True, exist_ok=True)
    schema.write_text(json.dumps(app.openapi()), encoding="utf-8")
    os.environ["AFS_OPENAPI_FILE"] = str(schema.resolve())
    os.environ.setdefault("PYTHONOPTIMIZE", "2")


def _first_start(app: FastAPI, base_url: str, demo: bool) -> None:
    """The demo study on an empty database (unless ``demo`` is false); the studies' links."""
    from app.api.service import add_participants, create_study
    from app.db import crud

    runtime = app.state.runtime
    with app.state.session_factory() as session:
        studies = crud.list_studies(session)
        if not studies and demo:
            study = create_study(session, runtime, DEMO_PROTOCOL)
            participant = add_participants(session, runtime, study, label="demo")[0]
            print(f"Created the demo study {study.id} ({DEMO_PROTOCOL}).")
            print(f"Participant link:  {runtime.participant_url(participant)}")
        for study in crud.list_studies(session):
            print(f"Study {study.id} ({study.protocol_name}): recruitment link "
                  f"{base_url}/join/{study.code}?PROLIFIC_PID=<id>")


def _admin_token_line(admin: AdminToken) -> str:
    """The token itself only when it was just made (after that it is in the file, not in
    every log of every start)."""
    if admin.generated:
        return f"admin token generated and kept in {admin.kept_in}: {admin.token}"
    return f"admin token from {admin.kept_in}"


def worker_count(requested: int | None, database_url: str) -> int:
    """How many server processes: ``--workers``, else ``AFS_WORKERS``, else by database.

    On PostgreSQL, two per core: a request spends part of its time waiting on the database, and
    a learner retraining holds its process's interpreter lock, so with one process a plain step
    waits behind every retrain (``benchmarks/api_load.py``, 20 participants, 2 cores: plain
    steps' p95 54-56 ms with one process, 40-47 ms with four). The cores are those the process
    may use (``capacity.usable_cpus``: affinity and cgroup quota), not the machine's. SQLite
    gets one: a participant's requests are serialised by a lock inside the process, and SQLite
    has no row lock to do it across processes.
    """
    if requested is None:
        env = os.environ.get("AFS_WORKERS")
        if env:
            try:
                requested = int(env)
            except ValueError:
                raise ValueError(f"AFS_WORKERS must be a whole number, not {env!r}") from None
    sqlite = database_url.startswith("sqlite")
    if requested is None:
        return 1 if sqlite else 2 * usable_cpus()
    if requested < 1:
        raise ValueError(f"--workers must be at least 1, not {requested}")
    if requested > 1 and sqlite:
        raise ValueError("more than one server process needs PostgreSQL "
                         "(--database-url postgresql://...)")
    return requested


#: Seconds a new worker has to answer uvicorn's health check: a worker imports the engine and
#: loads every study's domain before it can, which takes longer than uvicorn's default (5 s) on
#: a busy machine, and a worker too slow is killed and started again without end.
WORKER_STARTUP_SECONDS = 120


def _worker_patience() -> dict[str, int]:
    """``timeout_worker_healthcheck`` for the uvicorn versions that check workers' health."""
    import inspect

    import uvicorn

    taken = inspect.signature(uvicorn.Config).parameters
    return ({"timeout_worker_healthcheck": WORKER_STARTUP_SECONDS}
            if "timeout_worker_healthcheck" in taken else {})

