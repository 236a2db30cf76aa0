"""Database fixtures: SQLite always, PostgreSQL too when AFS_TEST_DATABASE_URL is set.

Migrations run once per backend per test run (per worker under pytest-xdist, each worker on its
own PostgreSQL database ``<name>_gw<N>``); each test then gets a clean database (a copy of the
migrated SQLite file, or the PostgreSQL tables truncated).

Under pytest-xdist (``make test`` runs ``-n 2 --dist loadgroup``), the browser tests run in two
groups (:data:`BROWSER_GROUPS`), each on one worker, and tests marked ``serial`` are left to a
run of their own.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url

from tests.shared import WORKER, file_lock, run_folder

# The tests talk to servers on this machine only: never through a proxy.
os.environ.setdefault("NO_PROXY", "127.0.0.1,localhost")

BACKENDS = ["sqlite"] + (["postgresql"] if os.environ.get("AFS_TEST_DATABASE_URL") else [])


@pytest.fixture(scope="session")
def _migrated_sqlite(tmp_path_factory) -> Path:
    from app.db.engine import run_migrations

    path = tmp_path_factory.mktemp("db") / "template.db"
    run_migrations(f"sqlite:///{path}")
    return path


E2E = Path(__file__).resolve().parent / "e2e"
#: The browser tests run in two groups, each on one worker with its own chromium and servers:
#: the whole-session walks and the German walk (the two that pre-render the 3-D clips), and the
#: rest. A module stays in one group, so its servers and screenshot folder are its worker's.
BROWSER_GROUPS = {"test_walk.py": "browser-walks", "test_language.py": "browser-walks"}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.path.is_relative_to(E2E):
            group = BROWSER_GROUPS.get(item.path.name, "browser")
            item.add_marker(pytest.mark.xdist_group(group))


def _worker_database(url: str, lock: Path) -> str:
    """``url`` itself in a plain run; under pytest-xdist ``<database>_<worker>`` on the same
    server, created if missing (one creation at a time: each copies template1)."""
    if not WORKER:
        return url
    base = make_url(url)
    name = f"{base.database}_{WORKER}"
    engine = create_engine(base.set(drivername="postgresql+psycopg"),
                           isolation_level="AUTOCOMMIT")
    try:
        with file_lock(lock), engine.connect() as conn:
            exists = conn.execute(text("SELECT 1 FROM pg_database WHERE datname = :name"),
                                  {"name": name}).scalar()
            if not exists:
                conn.execute(text(f'CREATE DATABASE "{name}"'))
    finally:
        engine.dispose()
    return base.set(database=name).render_as_string(hide_password=False)


@pytest.fixture(scope="session")
def _migrated_postgresql(tmp_path_factory) -> str:
    from app.db.engine import make_engine, run_migrations

    url = _worker_database(os.environ["AFS_TEST_DATABASE_URL"],
                           run_folder(tmp_path_factory) / "create-database.lock")
    engine = make_engine(url)
    with engine.begin() as conn:  # a clean schema for this run
        conn.execute(text("DROP SCHEMA public CASCADE; CREATE SCHEMA public"))
        # A commit returns before its WAL reaches the disk (3 ms a commit here, 0.3 ms
        # without the wait). A commit is still durable against the app's crashes, which the
        # tests make; only a crash of this PostgreSQL could lose one, and the tests that stop
        # a database start a cluster of their own.
        conn.execute(text(f'ALTER DATABASE "{make_url(url).database}" '
                          "SET synchronous_commit = off"))
    engine.dispose()
    run_migrations(url)
    return url


@pytest.fixture(params=BACKENDS)
def database_url(request, tmp_path) -> Iterator[str]:
    if request.param == "sqlite":
        path = tmp_path / "study.db"
        shutil.copy(request.getfixturevalue("_migrated_sqlite"), path)
        yield f"sqlite:///{path}"
        return
    from app.db.engine import make_engine
    from app.db.models import Base

    url = request.getfixturevalue("_migrated_postgresql")
    yield url
    engine = make_engine(url)
    with engine.begin() as conn:
        tables = ", ".join(t.name for t in Base.metadata.sorted_tables)
        conn.execute(text(f"TRUNCATE {tables} RESTART IDENTITY CASCADE"))
    engine.dispose()
