"""Protocols (admin token): the shipped ones and the stored versions; store a new version,
check one, read one as text (a template for the editor), preview one as a test participant."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Path, Query, Request, status

from app.api import protocol_service, service
from app.api.deps import CurrentAdmin, RuntimeDep, SessionDep
from app.api.errors import responses
from app.api.schemas import (
    PROTOCOL_REF,
    Preview,
    ProtocolCheck,
    ProtocolDocument,
    ProtocolSummary,
)
from app.study.protocol import Protocol

router = APIRouter(prefix="/api/protocols", tags=["experimenter"], dependencies=[CurrentAdmin],
                   responses=responses(401, 403))

#: The largest protocol text taken (the shipped ones are about 8 KB).
MAX_PROTOCOL_BYTES = 256 * 1024
YAML_TYPES = ("application/yaml", "application/x-yaml", "text/yaml", "text/x-yaml")
JSON_TYPE = "application/json"
_SCHEMA = {"schema": {"$ref": "#/components/schemas/Protocol"}}
#: The body as documented: the protocol, as YAML or as JSON.
PROTOCOL_BODY = {"required": True, "description": "the protocol (study_protocols/*.yaml shows "
                 "every field), as YAML or as JSON",
                 "content": {"application/yaml": _SCHEMA, JSON_TYPE: _SCHEMA}}

Ref = Annotated[str, Path(max_length=110, pattern=PROTOCOL_REF,
                          description="a shipped protocol's name or <name>.v<n>")]


async def protocol_text(request: Request) -> tuple[str, bool]:
    """The body's text and whether it is JSON (YAML otherwise)."""
    media = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if media not in (JSON_TYPE, *YAML_TYPES):
        raise HTTPException(status.HTTP_415_UNSUPPORTED_MEDIA_TYPE,
                            "send the protocol as YAML (Content-Type: application/yaml) or as "
                            "JSON (application/json)")
    raw = await request.body()
    if len(raw) > MAX_PROTOCOL_BYTES:
        raise HTTPException(status.HTTP_413_CONTENT_TOO_LARGE,
                            f"a protocol has at most {MAX_PROTOCOL_BYTES // 1024} KiB")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise HTTPException(status.HTTP_400_BAD_REQUEST, "the body is not UTF-8 text") from None
    return text, media == JSON_TYPE


ProtocolText = Annotated[tuple[str, bool], Depends(protocol_text)]
_BODY_ERRORS = responses(400, 413, 415, 422)


@router.get("")
def list_protocols(db: SessionDep, runtime: RuntimeDep) -> list[ProtocolSummary]:
    """The shipped protocols, then every stored version."""
    return [ProtocolSummary(**p) for p in protocol_service.listing(db, runtime)]


@router.post("", status_code=status.HTTP_201_CREATED, openapi_extra={"requestBody": PROTOCOL_BODY},
             responses={**_BODY_ERRORS, **responses(404)})
def store_protocol(body: ProtocolText, db: SessionDep, runtime: RuntimeDep,
                   based_on: Annotated[str | None, Query(
                       max_length=110, pattern=PROTOCOL_REF,
                       description="the protocol this one was edited from")] = None,
                   ) -> ProtocolSummary:
    """Validate a protocol and store it as the next version of its ``id``; a protocol with
    problems is a 422 listing every one at its field path (``loc``) and line (``line``)."""
    text, json_body = body
    row = protocol_service.store(db, runtime, text, json_body, based_on)
    return ProtocolSummary(**protocol_service.stored_summary(row))


@router.post("/check", openapi_extra={"requestBody": PROTOCOL_BODY}, responses=_BODY_ERRORS)
def check_protocol(body: ProtocolText) -> ProtocolCheck:
    """Validate a protocol without storing it (the same 422 as storing it)."""
    protocol: Protocol = protocol_service.check(*body)
    return ProtocolCheck(name=protocol.id, title=protocol.title, domain=protocol.domain.name,
                         conditions=list(protocol.condition_names),
                         formats=list(protocol.formats),
                         condition_orders=[list(o) for o in protocol.condition_orders()])


@router.get("/{protocol_id}", responses=responses(404, 422))
def get_protocol(protocol_id: Ref, db: SessionDep, runtime: RuntimeDep) -> ProtocolDocument:
    """A protocol with its text: the start of an edited version."""
    return ProtocolDocument(**protocol_service.document(db, runtime, protocol_id))


@router.post("/{protocol_id}/preview", status_code=status.HTTP_201_CREATED,
             responses=responses(404, 422))
def preview_protocol(protocol_id: Ref, db: SessionDep, runtime: RuntimeDep) -> Preview:
    """A test participant in the protocol's preview study: walk the study as a participant
    would, without a real study (nothing of it enters a real study's data)."""
    study, participant = service.preview(db, runtime, protocol_id)
    return Preview(study_id=study.id, participant_id=participant.id,
                   url=runtime.participant_url(participant))
