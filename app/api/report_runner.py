"""The report process: one per host (and database), computing the jobs of the job table.

``python -m app.api.report_runner <database-url>``, started by a server process when it finds
no report process on its host (``app.api.jobs.ReportQueue``). One per host is kept by a file
lock in the host's temporary folder, taken before anything heavy is imported: a second process
started at the same moment finds it held and exits at once. Jobs come from the database, so a
job queued on one host may be computed on another; a process that dies mid-job leaves its job
to the next claim once the job's heartbeat is old (``app.db.jobs``). The process ends when the
server process that started it does (its stdin closes), and the next job starts another.
"""

from __future__ import annotations

import fcntl
import hashlib
import logging
import os
import socket
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import IO, TYPE_CHECKING

if TYPE_CHECKING:  # imported only after the lock is held (main)
    from sqlalchemy.orm import Session, sessionmaker

log = logging.getLogger("afs_study.reports")

#: Seconds between two looks at the job table when nothing is waiting.
POLL_SECONDS = 0.3
#: Seconds between two removals of the jobs finished more than a day ago.
CLEAN_SECONDS = 600.0
#: Seconds between two heartbeats of a running job (``app.db.jobs.STALE_AFTER`` is 60).
BEAT_SECONDS = 5.0


def lock_path(database_url: str) -> Path:
    """The lock file of the report process of ``database_url`` on this host."""
    digest = hashlib.sha256(database_url.encode()).hexdigest()[:16]
    return Path(tempfile.gettempdir()) / f"afs-study-reports-{digest}.lock"


def try_lock(database_url: str) -> IO[bytes] | None:
    """The lock held (keep the file open to keep it), or None if another process holds it."""
    handle = open(lock_path(database_url), "ab")  # noqa: SIM115 (held open for the lifetime)
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.close()
        return None
    return handle


def is_running(database_url: str) -> bool:
    """Whether a report process of ``database_url`` runs on this host now."""
    handle = try_lock(database_url)
    if handle is None:
        return True
    handle.close()  # closing releases it
    return False


def main(argv: list[str]) -> int:
    database_url = argv[1]
    lock = try_lock(database_url)
    if lock is None:
        return 0  # another report process serves this host
    threading.Thread(target=_exit_with_parent, daemon=True).start()
    logging.basicConfig(level=logging.INFO, format="%(levelname)s:     %(message)s")
    from app.api import report_jobs
    from app.db.engine import make_engine, session_factory

    sessions = session_factory(make_engine(database_url, pool_size=2, max_overflow=0))
    worker = f"{socket.gethostname()}:{os.getpid()}"
    report_jobs.import_libraries()
    log.info("report process %s ready", worker)
    cleaned = 0.0
    while True:
        try:
            if _run_next(sessions, worker):
                continue
            if time.monotonic() - cleaned > CLEAN_SECONDS:
                _delete_old_jobs(sessions)
                cleaned = time.monotonic()
            time.sleep(POLL_SECONDS)
        except Exception as exc:  # the database is away: wait, then look again
            log.warning("report process: %s", type(exc).__name__)
            time.sleep(2.0)


def _run_next(sessions: sessionmaker[Session], worker: str) -> bool:
    """Claim and compute one job; False if none is waiting."""
    from app.api import report_jobs
    from app.db import jobs

    with sessions() as session:
        job = jobs.claim_next(session, worker=worker)
        if job is None:
            return False
        job_id, kind, study_id, params = job.id, job.kind, job.study_id, dict(job.params)
    log.info("report job %d (%s) for study %d", job_id, kind, study_id)
    done = threading.Event()
    beats = threading.Thread(target=_beat, args=(sessions, job_id, worker, done), daemon=True)
    beats.start()

    def progress(fraction: float, message: str) -> None:
        with sessions() as session:
            jobs.set_progress(session, job_id=job_id, worker=worker, progress=fraction,
                              message=message)

    try:
        with sessions() as session:
            result = report_jobs.compute(session, kind, study_id, params, progress)
    except Exception as exc:
        log.exception("report job %d failed", job_id)
        done.set()
        with sessions() as session:
            jobs.fail(session, job_id=job_id, worker=worker, error=_reason(exc))
        return True
    done.set()
    with sessions() as session:
        jobs.finish(session, job_id=job_id, worker=worker, result=result)
    return True


def _delete_old_jobs(sessions: sessionmaker[Session]) -> None:
    from app.db import jobs

    with sessions() as session:
        jobs.delete_old_jobs(session)


def _reason(exc: Exception) -> str:
    """What went wrong, in one line for the console (the traceback goes to the log)."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def _beat(sessions: sessionmaker[Session], job_id: int, worker: str,
          done: threading.Event) -> None:
    from app.db import jobs

    while not done.wait(BEAT_SECONDS):
        try:
            with sessions() as session:
                jobs.beat(session, job_id=job_id, worker=worker)
        except Exception:  # noqa: BLE001 (a missed beat is retried; 60 s of them are allowed)
            continue


def _exit_with_parent() -> None:
    """End the process when the server process that started it ends (its stdin closes)."""
    while sys.stdin.buffer.read(1024):
        pass
    os._exit(0)


if __name__ == "__main__":
    sys.exit(main(sys.argv))
