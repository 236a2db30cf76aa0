"""``afs-study serve``: migrate, create the demo study on an empty database, run uvicorn."""

from __future__ import annotations

import argparse
import os

from app.config import Settings

DEMO_PROTOCOL = "kinova_delivery"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=8000)
    parser.add_argument("--database-url", default=None,
                        help="SQLAlchemy URL; default: SQLite file var/afs-study.db "
                             "(or AFS_DATABASE_URL)")
    parser.add_argument("--no-demo", action="store_true",
                        help="do not create the demo study on an empty database")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from app.api.main import create_app
    from app.api.service import add_participants, create_study
    from app.db import crud
    from app.db.session import run_migrations

    settings = Settings()
    if args.database_url:
        settings.database_url = args.database_url
    if "AFS_BASE_URL" not in os.environ:
        host = "127.0.0.1" if args.host in ("0.0.0.0", "::") else args.host
        settings.base_url = f"http://{host}:{args.port}"
    url = settings.resolved_database_url()
    token, generated = settings.resolved_admin_token()
    run_migrations(url)
    app = create_app(url, token, settings.base_url)
    runtime = app.state.runtime
    with app.state.session_factory() as session:
        studies = crud.list_studies(session)
        if not studies and not args.no_demo:
            study = create_study(session, runtime, DEMO_PROTOCOL)
            participant = add_participants(session, runtime, study, label="demo")[0]
            print(f"Created the demo study {study.id} ({DEMO_PROTOCOL}).")
            print(f"Participant link:  {runtime.participant_url(participant)}")
        for study in crud.list_studies(session):
            print(f"Study {study.id} ({study.protocol_name}): recruitment link "
                  f"{settings.base_url}/join/{study.code}?PROLIFIC_PID=<id>")
    where = f" generated and saved in {settings.data_dir / 'admin_token'}" if generated else ""
    print(f"Experimenter console: {settings.base_url}/console (admin token{where}: {token})")
    print(f"Experimenter API:     {settings.base_url}/docs  (Authorization: Bearer <token>)")
    uvicorn.run(app, host=args.host, port=args.port, log_level="info")
    return 0
