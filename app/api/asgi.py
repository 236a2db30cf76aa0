"""The app as uvicorn's workers build it: configured from ``AFS_*`` variables, warmed, frozen.

``afs-study serve`` sets the variables and points uvicorn here (``factory=True``), so one worker
or several (``--workers``, PostgreSQL only) run the same app. Directly:
``AFS_DATABASE_URL=... uvicorn app.api.asgi:app_from_settings --factory``.
"""

from __future__ import annotations

import contextlib
import ctypes
import gc
import json
import logging
import os
import signal
import sys
from pathlib import Path

from fastapi import FastAPI

from app.api.logs import install_access_log_redaction
from app.api.main import create_app
from app.config import Settings, weak_admin_token_warning
from app.db import crud


def app_from_settings() -> FastAPI:
    """An app for the database, admin token and base URL the environment gives."""
    _die_with_supervisor()
    install_access_log_redaction()
    settings = Settings()
    token = settings.resolved_admin_token().token
    warning = weak_admin_token_warning(token)
    if warning and "AFS_SUPERVISOR_PID" not in os.environ:  # ``serve`` has warned already
        logging.getLogger("uvicorn.error").warning(warning)
    app = create_app(settings.resolved_database_url(), token, settings.base_url,
                     settings=settings)
    schema = os.environ.get("AFS_OPENAPI_FILE")  # ``serve`` built it (its docstrings kept)
    if schema:
        app.openapi_schema = json.loads(Path(schema).read_text(encoding="utf-8"))
    warm_up(app)
    return app


def warm_up(app: FastAPI) -> None:
    """Load every study's protocol and domain now, then take all of it out of the GC's passes.

    What is loaded by now (libraries, domains: ~270k objects) lives as long as the worker.
    Frozen, it is no longer walked by the cyclic garbage collector's full passes, each of which
    otherwise takes 110-280 ms here and stalls every request of the worker while it runs.
    """
    runtime = app.state.runtime
    with app.state.session_factory() as session:
        for study in crud.list_studies(session):
            runtime.context(study)
    app.state.reports.ensure_runner()  # its libraries load before the first report asks
    gc.collect()
    gc.freeze()
    _trim_heap()


def _trim_heap() -> None:
    """Hand the heap's free pages back to the system (glibc keeps them after the imports and
    the loads above freed their temporaries: ~5 MB of a worker's resident memory)."""
    with contextlib.suppress(OSError, AttributeError):  # not glibc: nothing to trim so
        ctypes.CDLL("libc.so.6").malloc_trim(0)


def _die_with_supervisor() -> None:
    """A worker of several must not outlive uvicorn's supervisor process (Linux).

    Left behind, it would go on answering on the old socket: a killed server would not be dead,
    and the one started after it could not bind its port. The kernel kills the worker with its
    parent instead, which is what a crash of the server should mean.
    """
    supervisor = os.environ.get("AFS_SUPERVISOR_PID")
    if not supervisor or not sys.platform.startswith("linux"):
        return
    pr_set_pdeathsig = 1
    ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGKILL)
    if os.getppid() != int(supervisor):  # the supervisor died before the call took effect
        os._exit(1)
