"""``afs-study migrate``: the schema in one step, and again as a no-op; on PostgreSQL under the
advisory lock that lets hosts started together migrate one at a time."""

from __future__ import annotations

import threading

from sqlalchemy import inspect, text

from app.cli import main
from app.db.engine import make_engine
from app.db.migrate import MIGRATION_LOCK_KEY, one_host_at_a_time

_WAITING = text("SELECT count(*) FROM pg_locks WHERE locktype = 'advisory' AND NOT granted "
                "AND objid = :low")


def test_migrate_makes_the_schema_and_a_second_run_does_nothing(tmp_path, capsys):
    url = f"sqlite:///{tmp_path / 'm.db'}"
    assert main(["migrate", "--database-url", url]) == 0
    assert main(["migrate", "--database-url", url]) == 0
    assert "newest schema" in capsys.readouterr().out
    engine = make_engine(url)
    assert {"studies", "participants", "rate_limits"} <= set(inspect(engine).get_table_names())
    engine.dispose()


def test_a_second_host_waits_for_the_first(database_url):
    second_in = threading.Event()

    def second() -> None:
        with one_host_at_a_time(database_url):
            second_in.set()

    with one_host_at_a_time(database_url):
        waiter = threading.Thread(target=second)
        waiter.start()
        if database_url.startswith("sqlite"):  # one process's file: nothing to wait for
            waiter.join(timeout=60)
            assert second_in.is_set()
            return
        engine = make_engine(database_url)
        with engine.connect() as connection:  # wait until the second host queues on the lock
            for _ in range(100_000):
                if connection.execute(_WAITING, {"low": MIGRATION_LOCK_KEY & 0xFFFFFFFF}
                                      ).scalar():
                    break
                connection.rollback()
            else:
                raise AssertionError("the second host never waited on the lock")
        engine.dispose()
        assert not second_in.is_set()
    waiter.join(timeout=60)
    assert second_in.is_set()
