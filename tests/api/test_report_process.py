"""One report process per host: whichever server process starts it, the others find it running;
a job is claimed by exactly one process, and a job whose process died is claimed again."""

from __future__ import annotations

import os
import select
import subprocess
import sys
from datetime import UTC, datetime, timedelta

import pytest
from sqlalchemy import update

from app.api import report_runner
from app.api.jobs import ReportQueue
from app.db import jobs
from app.db.engine import make_engine, session_factory
from app.db.models import ReportJob, Study
from tests.server import ROOT


@pytest.fixture
def sessions(database_url):
    engine = make_engine(database_url)
    yield session_factory(engine)
    engine.dispose()


def _study(sessions) -> int:
    from app.api.runtime import Runtime
    from app.api.service import create_study

    with sessions() as session:
        return create_study(session, Runtime(), "vase_pilot").id


def _wait_until_one_runs(processes: list[subprocess.Popen]) -> None:
    """Return once at most one of ``processes`` runs: woken by their exits (pidfds), not by a
    clock; the bound only ends a wait for a process that never exits."""
    exits = [os.pidfd_open(process.pid) for process in processes]
    try:
        while sum(process.poll() is None for process in processes) > 1:
            ready, _, _ = select.select(exits, [], [], 300)
            assert ready, "no report process ended although only one may run"
    finally:
        for fd in exits:
            os.close(fd)


def _alive(queue: ReportQueue) -> bool:
    return queue._process is not None and queue._process.poll() is None


def test_two_server_processes_leave_one_report_process(database_url, sessions):
    first, second = ReportQueue(database_url, sessions), ReportQueue(database_url, sessions)
    try:
        first.ensure_runner()
        second.ensure_runner()  # may start one too, before the first holds the lock
        started = [q for q in (first, second) if q._process is not None]
        # Whichever lost the lock ends by itself, at once: wait for that exit. (Had the second
        # found the first's running, it would have started none.)
        _wait_until_one_runs([q._process for q in started])
        assert report_runner.is_running(database_url)
        assert sum(_alive(q) for q in started) == 1
        assert all(q._process.returncode == 0 for q in started if not _alive(q))
        # A third one started by hand finds the lock held and exits.
        third = subprocess.run([sys.executable, "-m", "app.api.report_runner", database_url],
                               cwd=ROOT, stdin=subprocess.DEVNULL, timeout=120)
        assert third.returncode == 0
        (holder,) = [q for q in started if _alive(q)]
        other = second if holder is first else first
        # Its server process ends: so does it, and the next job starts another.
        holder.stop()
        assert not report_runner.is_running(database_url)
        study = _study(sessions)
        with sessions() as session:
            job = other.submit(session, session.get(Study, study), "exports.zip", {})
        assert other.wait(job.id, timeout=600)[:2] == b"PK"
        assert _alive(other)
    finally:
        first.stop()
        second.stop()


def test_a_job_is_claimed_once_and_again_after_its_process_died(sessions):
    study = _study(sessions)
    with sessions() as session:
        job_id = jobs.add_job(session, study_id=study, kind="analysis", params={}).id
    with sessions() as a, sessions() as b:
        claimed = [jobs.claim_next(a, worker="host-a:1"), jobs.claim_next(b, worker="host-b:2")]
    assert [c.id if c else None for c in claimed] == [job_id, None]
    with sessions() as session:  # running, with a fresh heartbeat: nobody takes it
        assert jobs.claim_next(session, worker="host-b:2") is None
        old = datetime.now(UTC) - jobs.STALE_AFTER - timedelta(seconds=1)
        session.execute(update(ReportJob).values(heartbeat_at=old))
        session.commit()
        again = jobs.claim_next(session, worker="host-b:2")
        assert again is not None and again.id == job_id and again.claimed_by == "host-b:2"
        # The first process's late writes no longer touch it.
        jobs.finish(session, job_id=job_id, worker="host-a:1", result=b"late")
        assert jobs.get_job(session, job_id).status == jobs.RUNNING
        jobs.finish(session, job_id=job_id, worker="host-b:2", result=b"ok")
        session.expire_all()
        assert jobs.get_job(session, job_id).status == jobs.DONE
        assert jobs.claim_next(session, worker="host-a:1") is None  # done stays done


def test_the_lock_is_per_database(tmp_path):
    a, b = f"sqlite:///{tmp_path / 'a.db'}", f"sqlite:///{tmp_path / 'b.db'}"
    assert report_runner.lock_path(a) != report_runner.lock_path(b)
    held = report_runner.try_lock(a)
    try:
        assert report_runner.is_running(a) and not report_runner.is_running(b)
    finally:
        held.close()
    assert not report_runner.is_running(a)
