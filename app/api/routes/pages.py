"""The participant's pages: a landing page at ``/`` and the study page at ``/s/{token}``.

The study page is one HTML shell; its script asks the step API for the current step and draws
it, so a reload or a reopened tab lands on the same step. What the script needs from the server
(the token's API address, the picture of the layout, the session names) is in a
``<script type="application/json">`` block.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request, status
from fastapi.responses import HTMLResponse

from app.api import service
from app.api.deps import RuntimeDep, SessionDep
from app.api.frontend import templates
from app.study.i18n import gettext_for
from app.study.page_messages import page_messages
from app.study.scene import scene_view

router = APIRouter(tags=["pages"], include_in_schema=False)

#: The token is in the address: keep it out of Referer headers and shared caches.
_PRIVATE = {"Cache-Control": "no-store", "Referrer-Policy": "no-referrer"}


@router.get("/", response_class=HTMLResponse)
def landing(request: Request) -> HTMLResponse:
    return templates.TemplateResponse(request, "landing.html", {})


@router.get("/s/{token}", response_class=HTMLResponse)
def participant_page(token: str, request: Request, db: SessionDep,
                     runtime: RuntimeDep) -> HTMLResponse:
    participant = service.find_participant(db, token)
    if participant is None:
        return templates.TemplateResponse(request, "participant_missing.html", {},
                                          status_code=status.HTTP_404_NOT_FOUND,
                                          headers=_PRIVATE)
    ctx = runtime.participant_context(participant)
    language = ctx.protocol.language
    _ = gettext_for(language)
    page: dict[str, Any] = {
        "step_url": f"/api/session/{token}/step",
        "title": ctx.protocol.title,
        "scene": scene_view(ctx.mdp, _),
        # Participants know the conditions only as numbered sessions, in the order they meet
        # them (the names the closing questionnaire uses too).
        "sessions": {name: _("Session {n}").format(n=i + 1)
                     for i, name in enumerate(participant.condition_order)},
        "messages": page_messages(language),
        "n_sessions": len(participant.condition_order),
        "rules": ctx.protocol.rules,  # the "Rules" panel of every tutorial and question
        # Where the clips' board has each side (the page writes its name there); {} when the
        # pictures are top-down or the page draws them.
        "board_sides": dict(ctx.clips.sides),
    }
    return templates.TemplateResponse(request, "participant.html",
                                      {"title": ctx.protocol.title, "page": page,
                                       "lang": language, "_": _},
                                      headers=_PRIVATE)
