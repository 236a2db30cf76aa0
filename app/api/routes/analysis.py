"""A study's analysis (admin token): as data with its HTML, as a report page, as an archive.

Each is a job computed by the host's report process (``app.api.report_jobs``), so that no
server process imports the statistics and plotting libraries; these routes wait for it. The
console starts the same jobs through ``routes/jobs.py`` to show their progress.
"""

from __future__ import annotations

import json
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import Response

from app.analysis.inclusion import Inclusion
from app.analysis.options import DEFAULT_POSTHOC
from app.api.deps import CurrentAdmin, SessionDep, StudyDep
from app.api.errors import responses
from app.api.files import attachment, file_response
from app.api.jobs import job_params, wait_for
from app.api.params import InclusionDep, Posthoc
from app.api.report_jobs import KINDS
from app.db.models import Study

router = APIRouter(prefix="/api/studies/{study_id}", tags=["experimenter"],
                   dependencies=[CurrentAdmin],
                   responses=responses(401, 403, 404, 409, 422, 503))


@router.get("/analysis")
def analysis(study: StudyDep, db: SessionDep, request: Request, who: InclusionDep,
             posthoc: Posthoc = DEFAULT_POSTHOC) -> dict[str, Any]:
    """The analysis as data, and as the HTML fragment the console's report page shows."""
    return json.loads(wait_for(request, db, study, "analysis", job_params(who, posthoc)))


@router.get("/report.html", response_class=Response,
            responses=file_response("text/html", KINDS["report.html"].description))
def report_page(study: StudyDep, db: SessionDep, request: Request, who: InclusionDep,
                posthoc: Posthoc = DEFAULT_POSTHOC) -> Response:
    return _file(request, db, study, "report.html", who, posthoc)


@router.get("/report.zip", response_class=Response,
            responses=file_response("application/zip", KINDS["report.zip"].description))
def report_archive(study: StudyDep, db: SessionDep, request: Request, who: InclusionDep,
                   posthoc: Posthoc = DEFAULT_POSTHOC) -> Response:
    return _file(request, db, study, "report.zip", who, posthoc)


def _file(request: Request, db: SessionDep, study: Study, kind: str, who: Inclusion,
          posthoc: str) -> Response:
    content = wait_for(request, db, study, kind, job_params(who, posthoc))
    return attachment(content, KINDS[kind].filename.format(study=study.id),
                      KINDS[kind].media_type)
