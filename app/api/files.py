"""Responses that are files (CSV, Markdown, HTML, ZIP), and how routes document them.

A study's export says where it came from in the ``X-AFS-Provenance`` header: the same JSON
object as the ZIP's ``provenance.json`` (``app.analysis.participants_table.provenance``). A header
and not a first line, so that every CSV reader still reads the file as it is.
"""

from __future__ import annotations

import json
from typing import Any

from fastapi.responses import Response

PROVENANCE_HEADER = "X-AFS-Provenance"
_PROVENANCE_DOC = {PROVENANCE_HEADER: {
    "description": "where the export came from, as JSON: study, protocol, protocol_version, "
                   "protocol_sha256, package, package_version, seed, exported_at (the same "
                   "object as provenance.json in the ZIP)",
    "schema": {"type": "string"}}}


def attachment(content: bytes | str, filename: str, media_type: str,
               provenance: dict[str, Any] | None = None) -> Response:
    headers = {"Content-Disposition": f'attachment; filename="{filename}"'}
    if provenance is not None:
        # ASCII JSON: a header is Latin-1, and the object's strings are the study's own.
        headers[PROVENANCE_HEADER] = json.dumps(provenance, separators=(",", ":"),
                                                ensure_ascii=True)
    return Response(content, media_type=media_type, headers=headers)


def file_response(media_type: str, description: str,
                  provenance: bool = False) -> dict[int | str, dict[str, Any]]:
    """The ``responses=`` entry of a route that answers with a file of ``media_type``
    (``provenance``: with the provenance header)."""
    response: dict[str, Any] = {"description": description,
                                "content": {media_type: {"schema": {"type": "string"}}}}
    if provenance:
        response["headers"] = _PROVENANCE_DOC
    return {200: response}
