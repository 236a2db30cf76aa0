"""The exports' names and the time helper the console shares with them, without pandas.

A server process imports this module, not :mod:`app.analysis.exports`: the tables themselves are
pandas DataFrames, and pandas (~30 MB) loads only where an export or a report is computed.
"""

from __future__ import annotations

from datetime import datetime

EXPORT_NAMES = ("participants", "questionnaires", "scores", "wide", "responses", "steps",
                "iterations", "preference_models", "condition_results", "codebook")
#: The table of external IDs and completion codes (``app.analysis.private``): not research data.
PRIVATE_EXPORT = "participants_private"


def seconds_between(start: str | None, end: str | None) -> float | None:
    """Seconds from one ISO timestamp to another (None unless both are there)."""
    if not start or not end:
        return None
    return round((datetime.fromisoformat(end) - datetime.fromisoformat(start)).total_seconds(),
                 3)
