"""Database fixtures: SQLite always, PostgreSQL too when AFS_TEST_DATABASE_URL is set.

Migrations run once per backend per test run; each test then gets a clean database (a copy of
the migrated SQLite file, or the PostgreSQL tables truncated).
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import text

# The tests talk to servers on this machine only: never through a proxy.
os.environ.setdefault("NO_PROXY", "127.0.0.1,localhost")

BACKENDS = ["sqlite"] + (["postgresql"] if os.environ.get("AFS_TEST_DATABASE_URL") else [])


@pytest.fixture(scope="session")
def _migrated_sqlite(tmp_path_factory) -> Path:
    from app.db.engine import run_migrations

    path = tmp_path_factory.mktemp("db") / "template.db"
    run_migrations(f"sqlite:///{path}")
    return path


@pytest.fixture(scope="session")
def _migrated_postgresql() -> str:
    from app.db.engine import make_engine, run_migrations

    url = os.environ["AFS_TEST_DATABASE_URL"]
    engine = make_engine(url)
    with engine.begin() as conn:  # a clean schema for this run
        conn.execute(text("DROP SCHEMA public CASCADE; CREATE SCHEMA public"))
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
