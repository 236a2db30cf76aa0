"""CSV exports of a study, one row per observation.

Participants appear by their numeric id (and label), never by their token: the token is a
credential, not data.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable
from typing import Any

from sqlalchemy.orm import Session

from app.db import crud
from app.db.models import (
    ConditionResult,
    Iteration,
    PreferenceEstimate,
    QuestionnaireAnswer,
    Response,
    StepLog,
)


def _base(row: Any, participant: Any) -> dict[str, Any]:
    return {"participant": participant.id, "label": participant.label,
            "phase": row.phase, "condition": row.condition, "order_position": row.order_position}


def _questionnaire(row: QuestionnaireAnswer, p: Any) -> dict[str, Any]:
    return {**_base(row, p), "format": row.format, "timing": row.timing,
            "questionnaire": row.questionnaire, "instrument": row.instrument,
            "item": row.item, "value": row.value, "step_id": row.step_id}


def _response(row: Response, p: Any) -> dict[str, Any]:
    return {**_base(row, p), "step_id": row.step_id, "iteration": row.iteration,
            "format": row.format, "state": row.state, "x": row.cell[0], "y": row.cell[1],
            "robot_action": row.action, "options": " ".join(row.options),
            "skipped": row.skipped, "answer": json.dumps(row.answer) if row.answer else "",
            "labels": json.dumps(row.labels)}


def _preference(row: PreferenceEstimate, p: Any) -> dict[str, Any]:
    return {"participant": p.id, "label": p.label, "format": row.format, "psi": row.psi,
            "cost": row.cost, "beta": row.beta, "source": row.source}


def _step(row: StepLog, p: Any) -> dict[str, Any]:
    return {**_base(row, p), "step_id": row.step_id, "kind": row.kind,
            "served_at": row.served_at, "answered_at": row.answered_at,
            "client_time_ms": row.client_time_ms}


def _iteration(row: Iteration, p: Any) -> dict[str, Any]:
    detail = row.detail
    return {**_base(row, p), "t": row.t, "format": row.format, "received": row.received,
            "budget": row.budget, "n_states": len(detail.get("states", [])),
            "kl_omega": detail.get("kl_omega"), "values": json.dumps(detail.get("values")),
            "utilities": json.dumps(detail.get("utilities"))}


def _condition_result(row: ConditionResult, p: Any) -> dict[str, Any]:
    return {**_base(row, p), "strategy": row.strategy, "nse_penalty": row.mean_penalty,
            "mild_nse": row.mean_mild, "severe_nse": row.mean_severe, "task_cost": row.mean_cost,
            "budget_used": row.budget_used, "iterations": row.iterations,
            "queries": row.queries}


#: table name -> (model, row function); the header of each CSV comes from ``export_columns``.
EXPORT_TABLES: dict[str, tuple[type, Callable[[Any, Any], dict[str, Any]]]] = {
    "questionnaires": (QuestionnaireAnswer, _questionnaire),
    "responses": (Response, _response),
    "preference_models": (PreferenceEstimate, _preference),
    "steps": (StepLog, _step),
    "iterations": (Iteration, _iteration),
    "condition_results": (ConditionResult, _condition_result),
}


def export_rows(session: Session, study_id: int, table: str) -> list[dict[str, Any]]:
    model, to_row = EXPORT_TABLES[table]
    return [to_row(row, participant) for row, participant in crud.rows(session, model, study_id)]


def export_columns(table: str) -> list[str]:
    """The columns of a table's CSV (also when it has no rows yet)."""
    model, to_row = EXPORT_TABLES[table]
    blank = _Blank()
    return list(to_row(blank, blank))


class _Blank:
    """Stands in for a row and a participant to read the column names off a row function."""

    cell = (None, None)
    options: tuple = ()
    answer = None
    labels = None
    detail: dict = {}

    def __getattr__(self, name: str) -> None:
        return None


def export_csv(session: Session, study_id: int, table: str) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=export_columns(table))
    writer.writeheader()
    writer.writerows(export_rows(session, study_id, table))
    return out.getvalue()
