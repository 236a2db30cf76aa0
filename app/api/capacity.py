"""How many server processes and database connections fit where the server runs.

``os.cpu_count()`` counts the machine's cores, not those this process may use: in a container
limited to two CPUs on a 16-core host it says 16, and two workers per core would then be 32
processes of ``pool_size + max_overflow`` connections each, far past PostgreSQL's default
``max_connections`` (100). The count here is the smaller of the CPUs the scheduler lets the
process run on (its affinity) and the cgroup's quota (``cpu.max``, cgroup v2, or
``cpu.cfs_quota_us``/``cpu.cfs_period_us``, v1), and ``serve`` warns at start when the
workers' pools could open more connections than the server takes.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass
from pathlib import Path

from sqlalchemy import Engine, text

from app.config import Settings
from app.db.engine import make_engine

log = logging.getLogger("afs_study")

CGROUP = Path("/sys/fs/cgroup")


def usable_cpus(cgroup: Path = CGROUP) -> int:
    """The CPUs this process may use: its affinity, capped by the cgroup's CPU quota."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        cpus = os.cpu_count() or 1
    quota = cgroup_cpu_quota(cgroup)
    if quota is not None:
        cpus = min(cpus, max(1, math.ceil(quota)))
    return max(1, cpus)


def cgroup_cpu_quota(cgroup: Path = CGROUP) -> float | None:
    """CPUs' worth of time the cgroup may use per period, or None if unlimited or unknown."""
    try:
        quota, period = (cgroup / "cpu.max").read_text().split()[:2]  # v2: "max 100000"
    except (OSError, ValueError):
        try:
            quota = (cgroup / "cpu" / "cpu.cfs_quota_us").read_text().strip()  # v1
            period = (cgroup / "cpu" / "cpu.cfs_period_us").read_text().strip()
        except OSError:
            return None
    if quota in ("max", "-1"):
        return None
    try:
        return int(quota) / int(period)
    except (ValueError, ZeroDivisionError):
        return None


@dataclass(frozen=True)
class Pool:
    """One server process's database pool (``AFS_DB_POOL_SIZE``, ``AFS_DB_MAX_OVERFLOW``,
    ``AFS_DB_POOL_TIMEOUT``, ``AFS_DB_CONNECT_TIMEOUT``)."""

    size: int
    max_overflow: int
    timeout: float
    connect_timeout: int

    @classmethod
    def of(cls, settings: Settings) -> Pool:
        return cls(settings.db_pool_size, settings.db_max_overflow, settings.db_pool_timeout,
                   settings.db_connect_timeout)

    @property
    def most(self) -> int:
        """The most connections one process opens."""
        return self.size + self.max_overflow

    def engine(self, url: str) -> Engine:
        return make_engine(url, pool_size=self.size, max_overflow=self.max_overflow,
                           pool_timeout=self.timeout, connect_timeout=self.connect_timeout)


def connection_warning(workers: int, pool: Pool, max_connections: int) -> str | None:
    """What to warn about when the workers' pools can open more than the server takes."""
    wanted = workers * pool.most
    if wanted <= max_connections:
        return None
    return (f"{workers} server processes x {pool.most} connections each (AFS_DB_POOL_SIZE "
            f"{pool.size} + AFS_DB_MAX_OVERFLOW {pool.max_overflow}) = {wanted} may be opened, "
            f"more than the database's max_connections ({max_connections}), and every other "
            f"host on it needs its share too: lower AFS_WORKERS or the pool settings")


def check_connections(engine: Engine, workers: int, pool: Pool) -> str | None:
    """Ask PostgreSQL its ``max_connections`` and warn (logged and returned) if short."""
    if engine.dialect.name != "postgresql":
        return None
    with engine.connect() as connection:
        max_connections = int(connection.execute(text("SHOW max_connections")).scalar_one())
    warning = connection_warning(workers, pool, max_connections)
    if warning:
        log.warning(warning)
    return warning
