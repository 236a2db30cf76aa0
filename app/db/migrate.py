"""Migrations that any number of hosts may start at once, and ``afs-study migrate``.

Alembic's ``upgrade`` is not safe to run twice at the same time on one database: two hosts
started together both see the old revision, both create the same tables, and the second dies
on ``alembic_version``'s unique key. On PostgreSQL the upgrade therefore runs while holding a
session-level advisory lock: the first host migrates, the others wait for the lock and then
find nothing left to do. SQLite is one process's file and needs no lock.
"""

from __future__ import annotations

import argparse
import logging
from collections.abc import Iterator
from contextlib import contextmanager

from sqlalchemy import text

from app.config import Settings
from app.db.engine import make_engine, run_migrations

log = logging.getLogger("afs_study")

#: The advisory lock's key (any 64-bit number no other part of the app uses): "afsmigr".
MIGRATION_LOCK_KEY = 0x6166736D696772


def migrate(url: str) -> None:
    """Bring the database at ``url`` to the newest schema, one host at a time."""
    with one_host_at_a_time(url):
        run_migrations(url)


@contextmanager
def one_host_at_a_time(url: str) -> Iterator[None]:
    """Hold the migration lock (PostgreSQL) while the block runs: the migrations and what a
    host does once at start on an empty database (``serve``'s demo study) run on one host at a
    time, so two hosts started together make one demo study, not two."""
    if url.startswith("sqlite"):
        yield
        return
    engine = make_engine(url)
    try:
        with engine.connect() as lock:
            lock.execute(text("SELECT pg_advisory_lock(:key)"), {"key": MIGRATION_LOCK_KEY})
            lock.commit()  # the lock is the session's: it outlives this transaction
            try:
                yield
            finally:
                lock.execute(text("SELECT pg_advisory_unlock(:key)"),
                             {"key": MIGRATION_LOCK_KEY})
                lock.commit()
    finally:
        engine.dispose()


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--database-url", default=None,
                        help="SQLAlchemy URL; default: AFS_DATABASE_URL, else the SQLite file")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """The one-shot command a deployment runs before it starts the app hosts."""
    settings = Settings()
    url = args.database_url or settings.resolved_database_url()
    migrate(url)
    print("The database is at the newest schema.")
    return 0
