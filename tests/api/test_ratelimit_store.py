"""Shared rate limits: two processes' limits (two instances here) share one count in
PostgreSQL; the ``limits`` library's counter (Redis in production, its in-memory storage here,
through the same code); SQLite counts in the process."""

from __future__ import annotations

from app.api.ratelimit import RateLimit
from app.api.ratelimit_store import DatabaseRateLimit, RedisRateLimit, shared_limits
from app.db.engine import make_engine


def _admitted(limits: list[RateLimit], hits: int, key: object = "k") -> list[bool]:
    return [limits[i % len(limits)].hit(key) is None for i in range(hits)]


def test_two_processes_share_one_count(database_url):
    engine = make_engine(database_url)
    a, b = (shared_limits(4, 100, 3, engine) for _ in range(2))
    if engine.dialect.name == "postgresql":
        assert isinstance(a.signin, DatabaseRateLimit)
        seen = _admitted([a.signin, b.signin], 10)
        # The window is the database clock's minute: 10 hits may straddle two of them.
        assert seen.count(True) in (4, 5, 6, 7, 8) and seen[:4] == [True] * 4
        assert seen.count(False) >= 2
        assert _admitted([a.join_per_study, b.join_per_study], 3, key=7) == [True] * 3
    else:  # one process: the count is its own
        assert type(a.signin) is RateLimit
        assert _admitted([a.signin], 6) == [True] * 4 + [False] * 2
    engine.dispose()


def test_the_limits_library_counts_and_says_how_long_to_wait():
    # memory:// is the library's in-process storage; redis://... is the same code on Redis.
    limits = shared_limits(3, 100, 2, make_engine("sqlite://"), "memory://")
    assert isinstance(limits.signin, RedisRateLimit)
    seen = [limits.signin.hit("addr") for _ in range(5)]
    assert seen[:3] == [None] * 3
    assert all(w is not None and 1 <= w <= 60 for w in seen[3:])
    assert limits.signin.hit("another address") is None
    assert [limits.join_per_study.hit(1) for _ in range(3)][:2] == [None, None]


def test_no_limit_is_never_counted(database_url):
    engine = make_engine(database_url)
    limits = shared_limits(0, 0, 0, engine)
    assert all(limits.signin.hit("x") is None for _ in range(20))
    engine.dispose()
