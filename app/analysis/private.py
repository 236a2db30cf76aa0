"""The private export: who the participants are on the recruitment platform.

``participants_private`` is the one table with external IDs (a Prolific ID links a person to an
account, so it is not research data): what an experimenter needs to approve and pay
submissions, and to honour a withdrawal asked for by external ID. It is never part of the
research data unless asked for, and it follows the same inclusion as the other exports
(withdrawn and test participants left out by default).

Columns: ``participant`` (the numeric id of every other export), ``external_id``, one column
per ``recruitment.keep_parameters`` (e.g. Prolific's ``STUDY_ID`` and ``SESSION_ID``, as the
join link carried them), ``label``, ``status``, ``is_test``, ``completed`` (reached the end),
``outcome`` (how it ended), ``completion_code`` (the code the done page showed for that outcome;
empty before the end or when the protocol sets none), ``created_at``, ``last_activity_at``.
"""

from __future__ import annotations

import pandas as pd

from app.analysis.catalogue import PRIVATE_EXPORT  # noqa: F401 (its home for callers)
from app.analysis.exports import StudyExport
from app.study.protocol import Protocol

PRIVATE_COLUMNS = ("participant", "external_id", "label", "status", "is_test", "completed",
                   "outcome", "completion_code", "created_at", "last_activity_at")


def private_columns(protocol: Protocol) -> list[str]:
    """The private export's columns: the kept join-link parameters after ``external_id``."""
    kept = list(protocol.recruitment.keep_parameters)
    return [*PRIVATE_COLUMNS[:2], *kept, *PRIVATE_COLUMNS[2:]]


def private_participants(export: StudyExport) -> pd.DataFrame:
    """One row per participant the export includes, with their external ID."""
    table = export.participants
    by_id = {p.id: p for p in export.study.participants}
    completion = export.protocol.completion
    kept = {name: table["participant"].map(
        lambda i, n=name: (by_id[i].recruitment_parameters or {}).get(n))
        for name in export.protocol.recruitment.keep_parameters}
    frame = table.assign(
        external_id=table["participant"].map({i: p.external_id for i, p in by_id.items()}),
        completion_code=[completion.of(o)[0] if isinstance(o, str) else None
                         for o in table["outcome"]], **kept)
    return pd.DataFrame(frame, columns=private_columns(export.protocol))
