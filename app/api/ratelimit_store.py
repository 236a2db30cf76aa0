"""Rate limits counted where every server process and host sees the same count.

In one process (SQLite) :class:`app.api.ratelimit.RateLimit` counts in memory. With several
processes or hosts each would count alone, and a limit of 6 would let 6 per process through.
Here the count lives in a shared store:

- PostgreSQL (the default): one row per limit, key and fixed window in ``rate_limits``,
  counted by one atomic ``INSERT ... ON CONFLICT DO UPDATE ... RETURNING`` per hit; the
  window is cut from the database's clock, so hosts whose clocks differ still agree.
- Redis (``AFS_REDIS_URL``): the ``limits`` library's fixed-window counter.

A hit past the limit is refused with the seconds until the window ends, as in memory.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Hashable
from typing import Any

from sqlalchemy import Engine, text

from app.api.ratelimit import Limits, RateLimit

#: One hit in so many (per process) also deletes the ended windows of its limit.
PRUNE_EVERY = 200

_UPSERT = text("""
WITH now AS (SELECT extract(epoch FROM clock_timestamp()) AS t)
INSERT INTO rate_limits (name, key, window_start, hits)
SELECT :name, :key, CAST(floor(t / :window) * :window AS bigint), 1 FROM now
ON CONFLICT (name, key, window_start) DO UPDATE SET hits = rate_limits.hits + 1
RETURNING hits, window_start, (SELECT t FROM now) AS now
""")
_PRUNE = text("DELETE FROM rate_limits WHERE name = :name AND window_start < "
              "extract(epoch FROM clock_timestamp()) - :window")


class DatabaseRateLimit(RateLimit):
    """A :class:`RateLimit` whose counts are rows of PostgreSQL's ``rate_limits``."""

    def __init__(self, name: str, limit: int, window: int, engine: Engine) -> None:
        super().__init__(limit, window)
        self.name = name
        self._engine = engine
        self._hits = itertools.count(1)

    def hit(self, key: Hashable) -> int | None:
        if self.limit == 0:
            return None
        params = {"name": self.name, "key": str(key)[:200], "window": int(self.window)}
        with self._engine.begin() as connection:
            hits, start, now = connection.execute(_UPSERT, params).one()
            if next(self._hits) % PRUNE_EVERY == 0:
                connection.execute(_PRUNE, params)
        if hits <= self.limit:
            return None
        return max(1, math.ceil(start + self.window - float(now)))


class RedisRateLimit(RateLimit):
    """A :class:`RateLimit` counted in Redis by the ``limits`` library (fixed windows)."""

    def __init__(self, name: str, limit: int, window: int, limiter: Any) -> None:
        from limits import RateLimitItemPerSecond

        super().__init__(limit, window)
        self.name = name
        self._limiter = limiter
        self._item = RateLimitItemPerSecond(max(limit, 1), window)

    def hit(self, key: Hashable) -> int | None:
        if self.limit == 0:
            return None
        if self._limiter.hit(self._item, self.name, str(key)):
            return None
        reset, _ = self._limiter.get_window_stats(self._item, self.name, str(key))
        return max(1, math.ceil(reset - time.time()))


def shared_limits(signin_per_minute: int, join_per_address_per_hour: int,
                  join_per_study_per_minute: int, engine: Engine,
                  redis_url: str = "") -> Limits:
    """The app's limits in the store its deployment shares: Redis if ``redis_url``, else
    PostgreSQL; SQLite (one process) counts in memory."""
    settings = (("signin", signin_per_minute, 60),
                ("join_per_address", join_per_address_per_hour, 3600),
                ("join_per_study", join_per_study_per_minute, 60))
    if redis_url:
        from limits.storage import storage_from_string
        from limits.strategies import FixedWindowRateLimiter

        limiter = FixedWindowRateLimiter(storage_from_string(redis_url))
        return Limits(*(RedisRateLimit(n, limit, w, limiter) for n, limit, w in settings))
    if engine.dialect.name == "postgresql":
        return Limits(*(DatabaseRateLimit(n, limit, w, engine) for n, limit, w in settings))
    return Limits.of(signin_per_minute, join_per_address_per_hour, join_per_study_per_minute)
