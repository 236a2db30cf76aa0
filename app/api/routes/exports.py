"""A study's data (admin token): each export as CSV, the codebook, everything in one ZIP.

Withdrawn and test participants are left out unless ``include_withdrawn`` / ``include_test``;
the private table of external IDs (``participants_private.csv``) joins the ZIP only with
``include_private``. One table is made by the server process that answers (pandas loads in
it at the first); the ZIP of all of them is a job of the host's report process
(``app.api.report_jobs``), which the console starts through ``routes/jobs.py`` to show its
progress.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Query, Request
from fastapi.responses import Response

from app.analysis.catalogue import EXPORT_NAMES, PRIVATE_EXPORT
from app.api import console_service
from app.api.deps import CurrentAdmin, SessionDep, StudyDep
from app.api.errors import responses
from app.api.files import attachment, file_response
from app.api.jobs import job_params, wait_for
from app.api.params import InclusionDep
from app.api.report_jobs import KINDS

router = APIRouter(prefix="/api/studies/{study_id}", tags=["experimenter"],
                   dependencies=[CurrentAdmin], responses=responses(401, 403, 404, 422))


@router.get("/export/{table}.csv", response_class=Response,
            responses=file_response("text/csv", "one table of the study's data"))
def export(study: StudyDep, db: SessionDep, who: InclusionDep,
           table: Annotated[str, Path(description=f"one of {list(EXPORT_NAMES)}, or "
                                      f"{PRIVATE_EXPORT} (the external IDs and completion "
                                      "codes: not research data)")]) -> Response:
    return attachment(console_service.export_csv(db, study, table, who),
                      f"study{study.id}_{table}.csv", "text/csv")


@router.get("/export/codebook.md", response_class=Response,
            responses=file_response("text/markdown", "every column and code, with wording"))
def export_codebook_markdown(study: StudyDep, db: SessionDep, who: InclusionDep) -> Response:
    return attachment(console_service.exports(db, study, who).codebook_markdown(),
                      f"study{study.id}_codebook.md", "text/markdown; charset=utf-8")


@router.get("/exports.zip", response_class=Response,
            responses={**responses(409, 503), **file_response(
                "application/zip", KINDS["exports.zip"].description)})
def export_all(study: StudyDep, db: SessionDep, request: Request, who: InclusionDep,
               include_private: Annotated[bool, Query(
                   description=f"add {PRIVATE_EXPORT}.csv (external IDs; left out by "
                               "default)")] = False) -> Response:
    """Every research export and the codebook in one ZIP file (made by the report process)."""
    content = wait_for(request, db, study, "exports.zip",
                       job_params(who, include_private=include_private))
    return attachment(content, KINDS["exports.zip"].filename.format(study=study.id),
                      "application/zip")
