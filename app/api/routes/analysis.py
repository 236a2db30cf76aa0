"""A study's analysis (admin token): as data with its HTML, as a report page, as an archive.

Each is computed in the report process (``app.api.report_jobs``), so that no server process
imports the statistics and plotting libraries."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import Response

from app.analysis.options import DEFAULT_POSTHOC
from app.api import report_jobs
from app.api.deps import CurrentAdmin, StudyDep
from app.api.errors import responses
from app.api.files import attachment, file_response
from app.api.params import InclusionDep, Posthoc

router = APIRouter(prefix="/api/studies/{study_id}", tags=["experimenter"],
                   dependencies=[CurrentAdmin], responses=responses(401, 403, 404, 422))


@router.get("/analysis")
def analysis(study: StudyDep, request: Request, who: InclusionDep,
             posthoc: Posthoc = DEFAULT_POSTHOC) -> dict[str, Any]:
    """The analysis as data, and as the HTML fragment the console's report page shows."""
    return report_jobs.run("analysis", request.app.state.database_url, study.id, who, posthoc)


@router.get("/report.html", response_class=Response,
            responses=file_response("text/html", "the report as one HTML page"))
def report_page(study: StudyDep, request: Request, who: InclusionDep,
                posthoc: Posthoc = DEFAULT_POSTHOC) -> Response:
    page = report_jobs.run("page", request.app.state.database_url, study.id, who, posthoc)
    return attachment(page, f"study{study.id}_report.html", "text/html; charset=utf-8")


@router.get("/report.zip", response_class=Response,
            responses=file_response("application/zip", "report.md with its figures, "
                                    "report.html, analysis.json and the result tables"))
def report_archive(study: StudyDep, request: Request, who: InclusionDep,
                   posthoc: Posthoc = DEFAULT_POSTHOC) -> Response:
    archive = report_jobs.run("archive", request.app.state.database_url, study.id, who,
                              posthoc)
    return attachment(archive, f"study{study.id}_report.zip", "application/zip")
