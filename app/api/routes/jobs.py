"""Report jobs (admin token): start a report or a large export, follow it, fetch its file.

The job is computed by the host's report process (``app.api.report_runner``), not by the
server process that answers here, so the console can show its progress while it runs.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Body, Path, Query, Request
from fastapi.responses import Response

from app.api import jobs
from app.api.deps import MAX_ID, CurrentAdmin, SessionDep, StudyDep
from app.api.errors import responses
from app.api.files import attachment
from app.api.params import inclusion
from app.api.report_jobs import KINDS
from app.api.schemas import JobCreate, JobPublic

router = APIRouter(tags=["experimenter"], dependencies=[CurrentAdmin],
                   responses=responses(401, 403, 404, 422))

JobId = Annotated[int, Path(ge=1, le=MAX_ID, description="the job's id, as starting it answered")]
#: The longest a status request may wait for news of its job.
MAX_WAIT_SECONDS = 60


def _schema(media_type: str) -> dict[str, str]:
    """A job's file as the API document describes it: the analysis is a JSON object, the other
    files are text or bytes."""
    return {"type": "object"} if media_type == "application/json" else {"type": "string"}


@router.post("/api/studies/{study_id}/jobs", status_code=202, responses=responses(400))
def start_job(study: StudyDep, db: SessionDep, request: Request,
              body: Annotated[JobCreate, Body()]) -> JobPublic:
    """Queue a report or export; follow it with ``GET /api/jobs/{id}``."""
    who = inclusion(body.include_withdrawn, body.include_test)
    job = request.app.state.reports.submit(db, study, body.kind, jobs.job_params(
        who, body.posthoc, body.include_private))
    return JobPublic.model_validate(jobs.public(job))


@router.get("/api/jobs/{job_id}")
def job_status(job_id: JobId, db: SessionDep, request: Request,
               wait: Annotated[float, Query(ge=0, le=MAX_WAIT_SECONDS, description=(
                   "seconds to wait for news: the answer comes as soon as the job's status or "
                   "progress changes (at once if it has ended), else after this long"))] = 0
               ) -> JobPublic:
    """Where the job is: queued, running (with its progress), done or failed."""
    job = jobs.status_of(db, job_id)
    if job.status in ("queued", "running"):  # the process that had it may have ended
        request.app.state.reports.ensure_runner()
        if wait:
            since = jobs.status_mark(job)
            return JobPublic.model_validate(
                request.app.state.reports.next_status(job_id, since, wait))
    return JobPublic.model_validate(jobs.public(job))


@router.get("/api/jobs/{job_id}/result", response_class=Response,
            responses={**responses(409), 200: {
                "description": "the job's file (its media type as the job's status says)",
                "content": {kind.media_type.split(";")[0]: {"schema": _schema(kind.media_type)}
                            for kind in KINDS.values()}}})
def job_result(job_id: JobId, db: SessionDep) -> Response:
    """The finished job's file (409 while it is not done, or if it failed)."""
    job, content = jobs.result_of(db, job_id)
    kind = KINDS[job.kind]
    return attachment(content, kind.filename.format(study=job.study_id), kind.media_type)
