"""The report job table: queued by any server process, claimed by one report process.

A claim is a conditional update (``... WHERE id = :id AND status = :seen``): of several processes
that saw the same job, on one host or many, exactly one changes a row, and that one runs it. A
running job whose process stopped writing its heartbeat goes back to whoever claims next.
"""

from __future__ import annotations

from datetime import UTC, datetime, timedelta
from typing import Any

from sqlalchemy import delete, or_, select, update
from sqlalchemy.orm import Session

from app.db.models import ReportJob

QUEUED, RUNNING, DONE, FAILED = "queued", "running", "done", "failed"
#: A running job without a heartbeat for this long has lost its process (beats come every few s).
STALE_AFTER = timedelta(seconds=60)
#: Finished jobs (and their files) are kept this long for the console to fetch.
KEPT_FOR = timedelta(days=1)


def _now() -> datetime:
    return datetime.now(UTC)


def add_job(session: Session, *, study_id: int, kind: str, params: dict[str, Any]) -> ReportJob:
    job = ReportJob(study_id=study_id, kind=kind, params=params, status=QUEUED, progress=0.0,
                    message="waiting for the report process", created_at=_now())
    session.add(job)
    session.commit()
    return job


def get_job(session: Session, job_id: int) -> ReportJob | None:
    return session.get(ReportJob, job_id)


def claim_next(session: Session, *, worker: str) -> ReportJob | None:
    """The oldest job waiting (or left by a process that died), now running for ``worker``."""
    stale = _now() - STALE_AFTER
    claimable = or_(ReportJob.status == QUEUED,
                    (ReportJob.status == RUNNING) & (ReportJob.heartbeat_at < stale))
    candidates = session.scalars(select(ReportJob.id).where(claimable)
                                 .order_by(ReportJob.id).limit(5)).all()
    for job_id in candidates:
        claimed = session.execute(
            update(ReportJob)
            .where(ReportJob.id == job_id, claimable)
            .values(status=RUNNING, claimed_by=worker, heartbeat_at=_now(), progress=0.0,
                    message="starting")).rowcount
        session.commit()
        if claimed == 1:
            return session.get(ReportJob, job_id, populate_existing=True)
    return None


def set_progress(session: Session, *, job_id: int, worker: str, progress: float,
                 message: str) -> None:
    """How far the job is (0..1) and what it does now; also its heartbeat."""
    session.execute(update(ReportJob).where(ReportJob.id == job_id,
                                            ReportJob.claimed_by == worker)
                    .values(progress=progress, message=message[:200], heartbeat_at=_now()))
    session.commit()


def beat(session: Session, *, job_id: int, worker: str) -> None:
    session.execute(update(ReportJob).where(ReportJob.id == job_id,
                                            ReportJob.claimed_by == worker)
                    .values(heartbeat_at=_now()))
    session.commit()


def finish(session: Session, *, job_id: int, worker: str, result: bytes) -> None:
    session.execute(update(ReportJob).where(ReportJob.id == job_id,
                                            ReportJob.claimed_by == worker)
                    .values(status=DONE, progress=1.0, message="done", result=result,
                            finished_at=_now()))
    session.commit()


def fail(session: Session, *, job_id: int, worker: str, error: str) -> None:
    session.execute(update(ReportJob).where(ReportJob.id == job_id,
                                            ReportJob.claimed_by == worker)
                    .values(status=FAILED, message="failed", error=error[:2000],
                            finished_at=_now()))
    session.commit()


def delete_old_jobs(session: Session) -> None:
    session.execute(delete(ReportJob).where(ReportJob.finished_at < _now() - KEPT_FOR))
    session.commit()
