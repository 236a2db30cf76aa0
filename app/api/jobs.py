"""Report jobs as a server process sees them: queue one, follow it, hand out its file.

A server process never computes a report: it writes a row to the job table, makes sure a report
process runs on its host (``app.api.report_runner``: one per host, whichever server process
started it), and reads the row back for the job's progress and file.
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from typing import Any, TypeVar

from fastapi import HTTPException, Request
from sqlalchemy.orm import Session, sessionmaker

from app.analysis.inclusion import Inclusion
from app.api import report_runner
from app.api.report_jobs import KINDS
from app.db import jobs
from app.db.models import ReportJob, Study
from app.study.errors import ConflictError, NotFoundError

log = logging.getLogger("afs_study.reports")
T = TypeVar("T")

#: Seconds between two looks at a job a request waits for.
WAIT_POLL_SECONDS = 0.2
#: Seconds a request waits for its report before it answers 503 (the job goes on).
WAIT_SECONDS = 300.0


class JobFailedError(Exception):
    """The report process could not compute the job (its reason is the message)."""


class ReportQueue:
    """The job table of one database, and the report process this server process started."""

    def __init__(self, database_url: str, sessions: sessionmaker[Session]) -> None:
        self.database_url = database_url
        self._sessions = sessions
        self._lock = threading.Lock()
        self._process: subprocess.Popen[bytes] | None = None

    def submit(self, session: Session, study: Study, kind: str,
               params: dict[str, Any]) -> ReportJob:
        """Queue a job of ``kind`` for ``study`` (its report process started if need be)."""
        if kind not in KINDS:
            raise NotFoundError(f"there is no job {kind!r}; expected one of {list(KINDS)}")
        job = jobs.add_job(session, study_id=study.id, kind=kind, params=params)
        self.ensure_runner()
        return job

    def ensure_runner(self) -> None:
        """Start a report process unless one runs on this host (a cheap lock test when one
        does; two server processes starting one at once leave one, ``report_runner.main``)."""
        with self._lock:
            if self._process is not None and self._process.poll() is None:
                return
            if report_runner.is_running(self.database_url):
                return
            self._process = subprocess.Popen(
                [sys.executable, "-m", "app.api.report_runner", self.database_url],
                stdin=subprocess.PIPE, env=os.environ.copy())
            log.info("started report process %d", self._process.pid)

    def next_status(self, job_id: int, since: tuple[str, float], timeout: float
                    ) -> dict[str, Any]:
        """The job (as :func:`public` shows it) once its (status, progress) differs from
        ``since`` or it has ended, else as it is after ``timeout`` seconds: a long poll, so that
        whoever follows a job asks again when there is news, not on a clock of theirs."""
        return self._watch(job_id, timeout, lambda job: (
            _ended(job) or status_mark(job) != since), public)[0]

    def _watch(self, job_id: int, timeout: float, settled: Callable[[ReportJob], bool],
               read: Callable[[ReportJob], T]) -> tuple[T, bool]:
        """``read`` of the job (inside its session: the file is loaded on access) once
        ``settled`` says so, or as it is after ``timeout`` seconds; and whether it settled."""
        deadline = time.monotonic() + timeout
        while True:
            with self._sessions() as session:
                job = status_of(session, job_id)
                done = settled(job)
                if done or time.monotonic() >= deadline:
                    return read(job), done
            self.ensure_runner()  # the process that had it may have ended with its server
            time.sleep(WAIT_POLL_SECONDS)

    def stop(self) -> None:
        """End the report process this server process started (its stdin closes)."""
        with self._lock:
            process, self._process = self._process, None
        if process is None:
            return
        if process.stdin:
            process.stdin.close()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()

    def wait(self, job_id: int, timeout: float) -> bytes:
        """The file of the job once it is done (``JobFailedError`` if it failed, ``TimeoutError`` if
        it takes longer than ``timeout`` seconds; it goes on in the report process then)."""
        (status, result, error), ended = self._watch(
            job_id, timeout, _ended, lambda job: (job.status, job.result, job.error))
        if not ended:
            raise TimeoutError(job_id)
        if status == jobs.FAILED:
            raise JobFailedError(error or "the report could not be computed")
        return result or b""


def _ended(job: ReportJob) -> bool:
    return job.status in (jobs.DONE, jobs.FAILED)


def status_mark(job: ReportJob) -> tuple[str, float]:
    """What a long poll compares: the status and the progress as the API shows it."""
    return job.status, round(job.progress, 3)


def wait_for(request: Request, session: Session, study: Study, kind: str,
             params: dict[str, Any]) -> bytes:
    """Queue a job and wait for its file: for the routes that answer with the report itself.
    A job that failed is a 409 with its reason; one that takes too long a 503."""
    queue: ReportQueue = request.app.state.reports
    job = queue.submit(session, study, kind, params)
    try:
        return queue.wait(job.id, WAIT_SECONDS)
    except JobFailedError as exc:
        raise ConflictError(f"the report could not be computed: {exc}") from None
    except TimeoutError:
        raise HTTPException(503, f"job {job.id} is still being computed; follow it at "
                                 f"/api/jobs/{job.id}", headers={"Retry-After": "30"}) from None


def job_params(who: Inclusion, posthoc: str | None = None,
               include_private: bool = False) -> dict[str, Any]:
    """A job's parameters as stored (and read back by ``report_jobs.compute``)."""
    return {"include_withdrawn": who.include_withdrawn, "include_test": who.include_test,
            "posthoc": posthoc, "include_private": include_private}


def public(job: ReportJob) -> dict[str, Any]:
    """The job as the jobs API shows it (``JobPublic``)."""
    from app.api.runtime import iso

    kind = KINDS[job.kind]
    return {"id": job.id, "study_id": job.study_id, "kind": job.kind, "status": job.status,
            "progress": round(job.progress, 3), "message": job.message, "error": job.error,
            "params": job.params, "created_at": iso(job.created_at),
            "finished_at": iso(job.finished_at) if job.finished_at else None,
            "filename": kind.filename.format(study=job.study_id),
            "media_type": kind.media_type,
            "result_url": f"/api/jobs/{job.id}/result" if job.status == jobs.DONE else None}


def status_of(session: Session, job_id: int) -> ReportJob:
    job = jobs.get_job(session, job_id)
    if job is None:
        raise NotFoundError(f"there is no job {job_id}")
    return job


def result_of(session: Session, job_id: int) -> tuple[ReportJob, bytes]:
    """A finished job and its file (409 while it runs or after it failed)."""
    job = status_of(session, job_id)
    if job.status == jobs.FAILED:
        raise ConflictError(f"job {job_id} failed: {job.error}")
    if job.status != jobs.DONE:
        raise ConflictError(f"job {job_id} is {job.status} ({round(100 * job.progress)} %); "
                            "its file is there once its status is done")
    return job, job.result or b""
