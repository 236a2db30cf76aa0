"""A study's data (admin token): each export as CSV, the codebook, everything in one ZIP.

Withdrawn and test participants are left out unless ``include_withdrawn`` / ``include_test``;
the private table of external IDs (``participants_private.csv``) joins the ZIP only with
``include_private``. Every download carries its provenance in the ``X-AFS-Provenance`` header
(``app.api.files``), the ZIP also as ``provenance.json``. One table is made by the server
process that answers (pandas loads in it at the first); the ZIP of all of them is a job of the
host's report process (``app.api.report_jobs``), which the console starts through
``routes/jobs.py`` to show its progress.
"""

from __future__ import annotations

import io
import json
import zipfile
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
            responses=file_response("text/csv", "one table of the study's data",
                                    provenance=True))
def export(study: StudyDep, db: SessionDep, who: InclusionDep,
           table: Annotated[str, Path(description=f"one of {list(EXPORT_NAMES)}, or "
                                      f"{PRIVATE_EXPORT} (the external IDs and completion "
                                      "codes: not research data)")]) -> Response:
    export = console_service.exports(db, study, who)
    return attachment(console_service.export_csv(export, table),
                      f"study{study.id}_{table}.csv", "text/csv", export.provenance)


@router.get("/export/codebook.md", response_class=Response,
            responses=file_response("text/markdown", "every column and code, with wording",
                                    provenance=True))
def export_codebook_markdown(study: StudyDep, db: SessionDep, who: InclusionDep) -> Response:
    export = console_service.exports(db, study, who)
    return attachment(export.codebook_markdown(), f"study{study.id}_codebook.md",
                      "text/markdown; charset=utf-8", export.provenance)


@router.get("/exports.zip", response_class=Response,
            responses={**responses(409, 503), **file_response(
                "application/zip", KINDS["exports.zip"].description, provenance=True)})
def export_all(study: StudyDep, db: SessionDep, request: Request, who: InclusionDep,
               include_private: Annotated[bool, Query(
                   description=f"add {PRIVATE_EXPORT}.csv (external IDs; left out by "
                               "default)")] = False) -> Response:
    """Every research export and the codebook in one ZIP file (made by the report process)."""
    content = wait_for(request, db, study, "exports.zip",
                       job_params(who, include_private=include_private))
    with zipfile.ZipFile(io.BytesIO(content)) as archive:  # the header says what the file says
        provenance = json.loads(archive.read(f"study{study.id}/provenance.json"))
    return attachment(content, KINDS["exports.zip"].filename.format(study=study.id),
                      "application/zip", provenance)
