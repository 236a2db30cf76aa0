"""Alembic environment: the URL comes from the caller or from the app settings."""

from __future__ import annotations

from alembic import context

from app.config import get_settings
from app.db import models  # noqa: F401  (every model module, so autogenerate sees them)
from app.db.models import Base
from app.db.engine import make_engine

config = context.config
url = config.attributes.get("database_url") or get_settings().resolved_database_url()
engine = make_engine(url)
with engine.connect() as connection:
    if url.startswith("sqlite"):
        # A batch migration copies a table and drops the old one; with foreign keys on, dropping
        # a parent table would delete every child row (ON DELETE CASCADE). The pragma takes
        # effect only outside a transaction, hence the commit.
        connection.exec_driver_sql("PRAGMA foreign_keys=OFF")
        connection.commit()
    context.configure(connection=connection, target_metadata=Base.metadata,
                      render_as_batch=url.startswith("sqlite"))
    with context.begin_transaction():
        context.run_migrations()
    if url.startswith("sqlite"):
        broken = connection.exec_driver_sql("PRAGMA foreign_key_check").fetchall()
        if broken:
            raise RuntimeError(f"the migration left rows without their parent: {broken[:5]}")
engine.dispose()
