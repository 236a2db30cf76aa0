"""Open recruitment links: /join/{code}?PROLIFIC_PID=... creates or resumes a participant.

New participants are limited per client address and per study (``AFS_JOIN_PER_ADDRESS_PER_HOUR``,
``AFS_JOIN_PER_STUDY_PER_MINUTE``), so a script cannot fill a study and its counterbalancing with
made-up IDs; resuming is never limited.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Query, Request, status
from fastapi.responses import RedirectResponse, Response
from pydantic import AfterValidator

from app.api import service
from app.api.deps import RuntimeDep, SessionDep
from app.api.errors import responses, status_of
from app.api.frontend import templates
from app.api.ratelimit import RateLimited, client_address
from app.api.schemas import EXTERNAL_ID_LENGTH
from app.study.errors import InvalidError, StudyError
from app.study.i18n import gettext_for
from app.study.notices import JOIN_PROBLEMS
from app.study.text import NO_NUL_SCHEMA, check_text

router = APIRouter(tags=["participant"])


def _documented() -> dict:
    documented = {303: {"description": "to the participant's page"},
                  **responses(404, 409, 422, 429)}
    for code in JOIN_PROBLEMS:  # a browser is answered with a page that says it in words
        documented[code]["content"] = {"application/json": {"schema": {
            "$ref": "#/components/schemas/ErrorBody"}}, "text/html": {"schema": {
                "type": "string"}}}
    return documented


@router.get("/join/{code}", status_code=status.HTTP_303_SEE_OTHER,
            response_class=RedirectResponse, responses=_documented())
def join(code: Annotated[str, Path(min_length=1, max_length=32)], request: Request,
         db: SessionDep, runtime: RuntimeDep,
         PROLIFIC_PID: Annotated[str | None, Query(  # noqa: N803 - the platform's name
             max_length=EXTERNAL_ID_LENGTH, description="the participant's ID on the "
             "recruitment platform (the parameter's name is the protocol's "
             "recruitment.id_parameter)", json_schema_extra=NO_NUL_SCHEMA),
             AfterValidator(check_text)] = None,
         ) -> Response:
    """Create the participant of a platform ID, or resume the one created before.

    A browser (``Accept: text/html``) that cannot be let in gets a page saying why in words.
    """
    language = None  # the study's, once the link names one
    try:
        study = service.study_by_code(db, code)
        language = runtime.context(study).protocol.language
        parameter = runtime.context(study).protocol.recruitment.id_parameter
        external_id = (request.query_params.get(parameter) or "").strip()
        if not external_id:
            raise InvalidError.at(parameter, f"the recruitment link needs the query parameter "
                                             f"{parameter}", "missing", where="query")
        service.check_external_id(parameter, external_id)
        kept = service.kept_parameters(runtime.context(study).protocol, request.query_params)
        limits = request.app.state.limits
        participant = service.join(
            db, runtime, study, external_id, kept,
            before_creating=lambda: limits.admit_participant(client_address(request), study.id))
    except (StudyError, RateLimited) as exc:
        if "text/html" not in request.headers.get("accept", ""):
            raise
        code = exc.status_code if isinstance(exc, RateLimited) else status_of(exc)
        title, message = JOIN_PROBLEMS.get(code, JOIN_PROBLEMS[status.HTTP_404_NOT_FOUND])
        _ = gettext_for(language)
        return templates.TemplateResponse(
            request, "join_problem.html",
            {"title": _(title), "message": _(message), "lang": language or "en", "_": _},
            status_code=code, headers=exc.headers if isinstance(exc, RateLimited) else None)
    return RedirectResponse(f"/s/{participant.token}", status_code=status.HTTP_303_SEE_OTHER)
