"""The experimenter console: HTML pages behind the admin token, and signing in and out.

Signing in checks the admin token (at most ``AFS_SIGNIN_PER_MINUTE`` tries per client address)
and starts a console session whose random id goes in an HttpOnly cookie (``console_auth``;
``deps.require_admin`` accepts it as it accepts the bearer header). A page requested without a
valid session redirects to the sign-in page, which returns only to a page of this site. Pages
get their data in a ``<script type="application/json">`` block and from the JSON API
(``routes/admin.py``, ``routes/studies.py``); their scripts poll it so progress updates
without reloading.
"""

from __future__ import annotations

from typing import Annotated, Any
from urllib.parse import quote, unquote, urlsplit

from fastapi import APIRouter, HTTPException, Query, Request, status
from fastapi.responses import HTMLResponse, RedirectResponse, Response

from app.analysis.catalogue import EXPORT_NAMES, PRIVATE_EXPORT
from app.analysis.options import DEFAULT_POSTHOC, POSTHOC_METHODS
from app.api import console_auth, console_service, protocol_service, service
from app.api.deps import (
    ADMIN_COOKIE,
    ParticipantId,
    RuntimeDep,
    SessionDep,
    StudyId,
    admin_token_valid,
    is_admin,
)
from app.api.errors import responses
from app.api.frontend import templates
from app.api.ratelimit import client_address
from app.api.schemas import PROTOCOL_REF, SignIn
from app.study.protocol_reference import protocol_reference

router = APIRouter(tags=["console"])


def _to_signin(request: Request) -> Response:
    """A page asked for without the admin token: off to the sign-in page, then back."""
    target = request.url.path + (f"?{request.url.query}" if request.url.query else "")
    return RedirectResponse(f"/console/signin?next={quote(target)}",
                            status_code=status.HTTP_303_SEE_OTHER)


def _page(request: Request, template: str, title: str, data: dict[str, Any]) -> Response:
    response = templates.TemplateResponse(request, template,
                                          {"title": title, "data": data, "signed_in": True})
    response.headers["Cache-Control"] = "no-store"
    return response


@router.get("/console/signin", response_class=HTMLResponse, include_in_schema=False)
def signin_page(request: Request,
                next: Annotated[str, Query(max_length=2000)] = "/console") -> Response:
    return templates.TemplateResponse(request, "console_signin.html",
                                      {"title": "Sign in", "signed_in": False,
                                       "data": {"next": _local(next)}})


@router.post("/api/console/signin", status_code=status.HTTP_204_NO_CONTENT,
             response_class=Response, responses=responses(400, 403, 422, 429))
def signin(body: SignIn, request: Request, db: SessionDep) -> Response:
    """Sign the console in with the admin token: a session, its id in an HttpOnly cookie."""
    request.app.state.limits.signin.check(client_address(request), "sign-ins from this address")
    if not admin_token_valid(request, body.token):
        raise HTTPException(status.HTTP_403_FORBIDDEN, "this is not the admin token")
    policy = request.app.state.console_session
    response = Response(status_code=status.HTTP_204_NO_CONTENT)
    response.set_cookie(ADMIN_COOKIE, console_auth.start(db, policy), httponly=True,
                        samesite="lax", path="/", secure=policy.cookie_secure(request))
    return response


@router.post("/api/console/signout", status_code=status.HTTP_204_NO_CONTENT,
             response_class=Response)
def signout(request: Request, db: SessionDep) -> Response:
    """End the console session: its cookie no longer opens anything, wherever it was copied."""
    console_auth.end(db, request.cookies.get(ADMIN_COOKIE))
    response = Response(status_code=status.HTTP_204_NO_CONTENT)
    response.delete_cookie(ADMIN_COOKIE, path="/")
    return response


@router.get("/console", response_class=HTMLResponse, include_in_schema=False)
def studies_page(request: Request, db: SessionDep, runtime: RuntimeDep) -> Response:
    if not is_admin(request, db):
        return _to_signin(request)
    return _page(request, "console_studies.html", "Studies",
                 {"studies": console_service.list_studies(db),
                  "protocols": protocol_service.listing(db, runtime)})


@router.get("/console/protocols/new", response_class=HTMLResponse, include_in_schema=False)
def new_protocol_page(request: Request, db: SessionDep, runtime: RuntimeDep,
                      template: Annotated[str, Query(alias="from", max_length=110,
                                                     pattern=PROTOCOL_REF)] = "kinova_delivery",
                      ) -> Response:
    """The protocol editor, starting from a template (a shipped protocol or a stored one)."""
    if not is_admin(request, db):
        return _to_signin(request)
    return _page(request, "console_protocol.html", "New protocol",
                 {"protocol": protocol_service.document(db, runtime, template),
                  "reference": protocol_reference()})


@router.get("/console/studies/{study_id}", response_class=HTMLResponse,
            include_in_schema=False)
def study_page(study_id: StudyId, request: Request, db: SessionDep,
               runtime: RuntimeDep) -> Response:
    if not is_admin(request, db):
        return _to_signin(request)
    study = service.get_study(db, study_id)
    return _page(request, "console_study.html", f"Study {study.id}",
                 {"study_id": study.id, "settings": console_service.study_settings(runtime, study),
                  "progress": service.progress(db, runtime, study),
                  "exports": list(_export_links(study.id)),
                  "private_export": f"/api/studies/{study.id}/export/{PRIVATE_EXPORT}.csv"})


@router.get("/console/studies/{study_id}/participants/{participant_id}",
            response_class=HTMLResponse, include_in_schema=False)
def participant_page(study_id: StudyId, participant_id: ParticipantId, request: Request,
                     db: SessionDep) -> Response:
    if not is_admin(request, db):
        return _to_signin(request)
    study = service.get_study(db, study_id)
    console_service.participant(db, study, participant_id)
    return _page(request, "console_participant.html",
                 f"Participant {participant_id} (study {study.id})",
                 {"study_id": study.id, "participant_id": participant_id})


@router.get("/console/studies/{study_id}/report", response_class=HTMLResponse,
            include_in_schema=False)
def report_page(study_id: StudyId, request: Request, db: SessionDep) -> Response:
    if not is_admin(request, db):
        return _to_signin(request)
    study = service.get_study(db, study_id)
    return _page(request, "console_report.html", f"Analysis of study {study.id}",
                 {"study_id": study.id, "posthoc": list(POSTHOC_METHODS),
                  "default_posthoc": DEFAULT_POSTHOC})


def _export_links(study_id: int):
    """The research exports (the page adds the chosen inclusion to each address)."""
    base = f"/api/studies/{study_id}"
    for name in EXPORT_NAMES:
        yield {"name": f"{name}.csv", "url": f"{base}/export/{name}.csv"}
    yield {"name": "codebook.md", "url": f"{base}/export/codebook.md"}
    yield {"name": "all (zip)", "url": f"{base}/exports.zip"}


def _local(target: str) -> str:
    """Only paths on this site may be the target after signing in (no open redirect).

    Browsers read ``/\\host`` as ``//host`` and drop tabs and newlines from an address, so
    a backslash or a control character (also percent-encoded) anywhere is refused, as are
    ``//host`` and any scheme."""
    for text in (target, unquote(target)):
        parts = urlsplit(text)
        if (not text.startswith("/") or text.startswith("//") or "\\" in text
                or parts.scheme or parts.netloc
                or any(ord(c) < 0x20 or 0x7f <= ord(c) < 0xa0 for c in text)):
            return "/console"
    return target
