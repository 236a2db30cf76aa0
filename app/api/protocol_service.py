"""The protocols studies are created from: the shipped files and the versions experimenters
store, in plain functions (the routes map errors to HTTP).

A protocol is named by its **reference**: a shipped one by its file name (``kinova_delivery``,
also those of ``AFS_PROTOCOL_DIR``), a stored one by its name and version (``my_pilot.v2``:
protocol ids have no dots, so the two never collide). Stored versions are never changed:
saving an edited protocol stores the next version of its name, and a study keeps a snapshot of
the version it was created from.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.analysis.wide_clashes import wide_column_problems
from app.api.runtime import Runtime, iso, now
from app.db import crud
from app.db.models import ProtocolVersion
from app.study.errors import NotFoundError
from app.study.protocol import (
    Protocol,
    ProtocolError,
    list_protocols,
    load_protocol,
    protocol_path,
)
from app.study.protocol_source import ProtocolTextError, locate, read_protocol_text

#: ``<name>.v<version>``: a stored protocol version.
STORED_REF = re.compile(r"([a-z0-9][a-z0-9_-]{0,79})\.v([1-9][0-9]{0,8})")


@dataclass(frozen=True)
class Resolved:
    """A protocol found by its reference; ``row`` is its stored version (None: shipped)."""

    ref: str
    protocol: Protocol
    row: ProtocolVersion | None
    text: str


def resolve(session: Session, runtime: Runtime, ref: str) -> Resolved:
    """The protocol a reference names (a shipped file's problems raise ``ProtocolError``)."""
    match = STORED_REF.fullmatch(ref)
    if match:
        row = crud.get_protocol_version(session, match.group(1), int(match.group(2)))
        if row is None:
            raise NotFoundError(f"there is no stored protocol {ref!r}")
        protocol = Protocol.model_validate(row.data)
        return Resolved(ref, protocol, row, row.source)
    path = protocol_path(ref, runtime.protocol_dir)
    if path is None:
        raise NotFoundError(f"there is no protocol {ref!r}; there are "
                            f"{[p['id'] for p in listing(session, runtime)]}")
    return Resolved(ref, _load_file(path), None, Path(path).read_text(encoding="utf-8"))


def _load_file(path: str | Path) -> Protocol:
    """A protocol file, checked as a protocol text is (its wide columns too)."""
    protocol = load_protocol(path)
    problems = wide_column_problems(protocol)
    if problems:
        raise ProtocolError(problems, source=str(path))
    return protocol


def summary(protocol: Protocol) -> dict[str, Any]:
    return {"title": protocol.title, "domain": protocol.domain.name,
            "conditions": list(protocol.condition_names), "formats": list(protocol.formats)}


def stored_summary(row: ProtocolVersion) -> dict[str, Any]:
    return {"id": f"{row.name}.v{row.version}", "kind": "stored", "name": row.name,
            "version": row.version, "based_on": row.based_on, "created_at": iso(row.created_at),
            **summary(Protocol.model_validate(row.data))}


def listing(session: Session, runtime: Runtime) -> list[dict[str, Any]]:
    """Every protocol a study can be created from: the shipped ones, then the stored ones."""
    out = []
    for name in list_protocols(runtime.protocol_dir):
        entry: dict[str, Any] = {"id": name, "kind": "shipped", "name": name}
        try:
            protocol = _load_file(protocol_path(name, runtime.protocol_dir))
        except ValueError as exc:  # a broken protocol file is listed, not hidden
            out.append({**entry, "title": name, "error": str(exc)})
            continue
        out.append({**entry, **summary(protocol)})
    out.extend(stored_summary(row) for row in crud.list_protocol_versions(session))
    return out


def document(session: Session, runtime: Runtime, ref: str) -> dict[str, Any]:
    """A protocol with the text it was written as (a template for the editor)."""
    found = resolve(session, runtime, ref)
    head = (stored_summary(found.row) if found.row is not None
            else {"id": ref, "kind": "shipped", "name": ref, **summary(found.protocol)})
    return {**head, "text": found.text, "protocol": found.protocol.model_dump(mode="json")}


def check(text: str, json_body: bool = False) -> Protocol:
    """Validate a protocol text; raises ``ProtocolTextError`` listing every problem (those of
    its wide columns once the rest is valid: they are found in the protocol it makes)."""
    protocol = read_protocol_text(text, json_body=json_body)[0]
    problems = wide_column_problems(protocol)
    if problems:
        raise ProtocolTextError(locate(text, problems, json_body))
    return protocol


def store(session: Session, runtime: Runtime, text: str, json_body: bool = False,
          based_on: str | None = None) -> ProtocolVersion:
    """Validate ``text`` and store it as the next version of its protocol's name."""
    if based_on is not None:
        based_on = resolve(session, runtime, based_on).ref  # 404 for an unknown template
    protocol = check(text, json_body)
    for attempt in range(3):
        try:
            return crud.add_protocol_version(
                session, name=protocol.id, title=protocol.title, based_on=based_on, source=text,
                data=protocol.model_dump(mode="json"), now=now())
        except IntegrityError:  # another version of this name was stored at the same moment
            session.rollback()
            if attempt == 2:
                raise
    raise AssertionError("unreachable")
