"""The exports of a study: CSV tables, one row per observation, and their codebook.

Participants appear by their numeric id (and label), never by their token or external ID: the
token is a credential and the external ID links to a recruitment platform; neither is data.
Every table says each row's participant ``status`` and ``is_test``; withdrawn and test
participants are left out of every table unless the export includes them
(:mod:`app.analysis.inclusion`).

Tables (:data:`EXPORT_NAMES`; every column is described in :mod:`app.analysis.codebook`):

=================  ============================================================================
participants       one row per participant: status, condition order, time on task
questionnaires     the long (tidy) table: one row per answered item, with the measure it scores
scores             one row per participant x measure x condition (or format): the analysis input
wide               one row per participant, a column per condition x measure (SPSS, JASP)
responses          the per-query log: every query answered or skipped, with its response time
steps              every step served and answered (server clock, client timing)
iterations         every learner iteration: format chosen, critical states, V_f, utilities
preference_models  the participant's feedback preference model (psi, C) and RI's beta per format
condition_results  per condition the learned policy on the true NSEs: penalty, mild/severe NSEs
codebook           every column of every table and every code (also as codebook.md)
=================  ============================================================================
"""

from __future__ import annotations

import csv
import io
import json
from datetime import UTC, datetime
from functools import cached_property
from pathlib import Path
from typing import Any

import pandas as pd
from sqlalchemy.orm import Session

from app.analysis import codebook as cb
from app.analysis.catalogue import EXPORT_NAMES, seconds_between
from app.analysis.codebook_markdown import codebook_markdown
from app.analysis.inclusion import Inclusion
from app.analysis.measures import (
    closing_aspect,
    condition_result_scores,
    item_measure,
    score_answers,
)
from app.analysis.participants_table import provenance, provenance_line
from app.analysis.wide import wide_table
from app.db import crud
from app.db.models import (
    ConditionResult,
    Iteration,
    Participant,
    PreferenceEstimate,
    QuestionnaireAnswer,
    Response,
    StepLog,
    Study,
)
from app.study.plan import Stage, session_outline
from app.study.protocol import Protocol, protocol_from_dict


class StudyExport:
    """Every export table of one study, each built once on first use (pandas DataFrames).

    Parameters
    ----------
    session : Session
        An open database session.
    study : Study
        The study to export.
    include_withdrawn : bool
        Include withdrawn participants (default: left out of every table).
    include_test : bool
        Include test participants, ``is_test`` (default: left out of every table).
    """

    def __init__(self, session: Session, study: Study, include_withdrawn: bool = False,
                 include_test: bool = False) -> None:
        self.session = session
        self.study = study
        self.inclusion = Inclusion(include_withdrawn=include_withdrawn, include_test=include_test)
        self._outlines: dict[tuple[str, ...], list[Stage]] = {}

    @cached_property
    def protocol(self) -> Protocol:
        return protocol_from_dict(self.study.protocol, source=self.study.protocol_name)

    @cached_property
    def left_out(self) -> dict[str, list[int]]:
        """The study's participants this export leaves out, by reason (withdrawn, test)."""
        out: dict[str, list[int]] = {}
        for p in sorted(self.study.participants, key=lambda p: p.id):
            for reason in self.inclusion.reasons(p.status, p.is_test):
                out.setdefault(reason, []).append(p.id)
        return out

    def _admitted(self, participant: Participant) -> bool:
        return self.inclusion.admits(participant.status, participant.is_test)

    def table(self, name: str) -> pd.DataFrame:
        """The export ``name`` (one of :data:`EXPORT_NAMES`)."""
        if name not in EXPORT_NAMES:
            raise KeyError(f"unknown export {name!r}; expected one of {list(EXPORT_NAMES)}")
        return getattr(self, name)

    # -- one database table each ----------------------------------------------------------
    def _records(self, model: type) -> list[tuple[Any, Participant]]:
        return [(row, p) for row, p in crud.rows(self.session, model, self.study.id)
                if self._admitted(p)]

    @cached_property
    def _steps(self) -> list[tuple[StepLog, Participant]]:
        return self._records(StepLog)

    @cached_property
    def participants(self) -> pd.DataFrame:
        timing: dict[int, list[str]] = {}
        for row, p in self._steps:
            timing.setdefault(p.id, []).append(row.answered_at)
        rows = []
        for p in sorted(self.study.participants, key=lambda p: p.id):
            if not self._admitted(p):
                continue
            answered = sorted(timing.get(p.id, []))
            rows.append({**_who(p), "order_index": p.order_index,
                         "condition_order": ">".join(p.condition_order),
                         "language": self.protocol.language,
                         "created_at": _iso(p.created_at),
                         "last_activity_at": _iso(p.last_activity_at),
                         "steps_answered": len(answered),
                         "time_on_task_s": seconds_between(answered[0], answered[-1]) if answered
                         else None,
                         "completed": self._reached_end(p),
                         "outcome": self._outcome(p),
                         "attention_failures": int((p.state or {}).get("attention_failures",
                                                                       0))})
        return _frame("participants", rows)

    def _outcome(self, participant: Participant) -> str | None:
        """How the session ended (as the done step says it); empty while it runs."""
        outcome = (participant.state or {}).get("outcome")
        if outcome is None and self._reached_end(participant):
            return "completed"  # a session saved before outcomes were kept
        return outcome

    def _reached_end(self, participant: Participant) -> bool:
        """Whether the session got to its done step; a withdrawal afterwards changes the
        status, not this."""
        if participant.status == "completed":
            return True
        state = participant.state or {}
        if state.get("outcome") is not None:
            return state["outcome"] == "completed"
        if "stage" not in state:
            return False
        order = tuple(participant.condition_order)
        if order not in self._outlines:
            self._outlines[order] = session_outline(self.protocol, list(order))
        outline, stage = self._outlines[order], int(state["stage"])
        return 0 <= stage < len(outline) and outline[stage].kind == "done"

    @cached_property
    def questionnaires(self) -> pd.DataFrame:
        conditions = self.protocol.condition_names
        rows = []
        for row, p in self._records(QuestionnaireAnswer):
            condition, position = row.condition, row.order_position
            if row.instrument == "closing" and (aspect := closing_aspect(row.item, conditions)):
                # A closing item about one condition carries that condition (and its position).
                condition = aspect[0]
                order = list(p.condition_order)
                position = order.index(condition) if condition in order else None
            rows.append({**_base(row, p), "condition": condition, "order_position": position,
                         "format": row.format, "timing": row.timing,
                         "questionnaire": row.questionnaire, "instrument": row.instrument,
                         "item": row.item, "measure": item_measure(row.instrument, row.item),
                         "value": row.value, "text": row.text,
                         "attention_failed": row.attention_failed, "step_id": row.step_id})
        return _frame("questionnaires", rows)

    @cached_property
    def responses(self) -> pd.DataFrame:
        steps = {(p.id, row.step_id): row for row, p in self._steps}
        rows = []
        for row, p in self._records(Response):
            step = steps.get((p.id, row.step_id))
            rows.append({**_base(row, p), "step_id": row.step_id, "iteration": row.iteration,
                         "format": row.format, "state": row.state, "x": row.cell[0],
                         "y": row.cell[1], "robot_action": row.action,
                         "options": " ".join(row.options), "skipped": row.skipped,
                         "answer": json.dumps(row.answer) if row.answer else "",
                         "tie": bool(row.answer and row.answer.get("tie")),
                         "labels": json.dumps(row.labels), "matches_rules": row.matches_rules,
                         **_timing(step)})
        return _frame("responses", rows)

    @cached_property
    def steps(self) -> pd.DataFrame:
        rows = [{**_base(row, p), "step_id": row.step_id, "kind": row.kind, **_timing(row)}
                for row, p in self._steps]
        return _frame("steps", rows)

    @cached_property
    def iterations(self) -> pd.DataFrame:
        rows = []
        for row, p in self._records(Iteration):
            detail = row.detail
            rows.append({**_base(row, p), "t": row.t, "format": row.format,
                         "received": row.received, "budget": row.budget,
                         "n_states": len(detail.get("states", [])),
                         "states": " ".join(str(s) for s in detail.get("states", [])),
                         "kl_omega": detail.get("kl_omega"),
                         "values": json.dumps(detail.get("values")),
                         "utilities": json.dumps(detail.get("utilities"))})
        return _frame("iterations", rows)

    @cached_property
    def preference_models(self) -> pd.DataFrame:
        rows = [{**_who(p), "format": row.format, "psi": row.psi,
                 "cost": row.cost, "beta": row.beta, "source": row.source}
                for row, p in self._records(PreferenceEstimate)]
        return _frame("preference_models", rows)

    @cached_property
    def condition_results(self) -> pd.DataFrame:
        rows = [{**_base(row, p), "strategy": row.strategy, "nse_penalty": row.mean_penalty,
                 "mild_nse": row.mean_mild, "severe_nse": row.mean_severe,
                 "task_cost": row.mean_cost, "budget_used": row.budget_used,
                 "iterations": row.iterations, "queries": row.queries}
                for row, p in self._records(ConditionResult)]
        return _frame("condition_results", rows)

    # -- derived ----------------------------------------------------------------------------
    @cached_property
    def scores(self) -> pd.DataFrame:
        frames = [score_answers(self.questionnaires, self.protocol.tlx.scale),
                  condition_result_scores(self.condition_results)]
        frames = [f for f in frames if not f.empty]
        if not frames:
            return _frame("scores", [])
        return pd.concat(frames, ignore_index=True)[cb.columns("scores")]

    @cached_property
    def wide(self) -> pd.DataFrame:
        return wide_table(self.protocol, self.participants, self.questionnaires, self.scores,
                          self.condition_results, self.preference_models, self.responses)

    @cached_property
    def codebook(self) -> pd.DataFrame:
        return pd.DataFrame(cb.codebook_rows(self.protocol), columns=list(cb.CODEBOOK_COLUMNS))

    def codebook_markdown(self) -> str:
        text = codebook_markdown(self.protocol, title=f"Codebook: study {self.study.id} "
                                                         f"({self.study.protocol_name})",
                                    inclusion=self.inclusion, left_out=self.left_out)
        title, rest = text.split("\n", 1)
        return f"{title}\n\n{provenance_line(self.provenance)}\n{rest}"

    @cached_property
    def provenance(self) -> dict[str, Any]:
        """Where this export comes from (one time of export for all its files)."""
        return provenance(self.study)

    # -- writing ----------------------------------------------------------------------------
    def csv(self, name: str) -> str:
        return to_csv(self.table(name))

    def files(self) -> dict[str, str]:
        """Every export file by its name: each table as ``<name>.csv``, the codebook also as
        ``codebook.md``, and where it comes from as ``provenance.json``."""
        return {**{f"{name}.csv": self.csv(name) for name in EXPORT_NAMES},
                "codebook.md": self.codebook_markdown(),
                "provenance.json": json.dumps(self.provenance, indent=2) + "\n"}

    def write(self, out_dir: str | Path) -> list[Path]:
        """Every export file (:meth:`files`) into ``out_dir``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        written = []
        for name, text in self.files().items():
            path = out / name
            path.write_text(text, encoding="utf-8")
            written.append(path)
        return written


def export_csv(session: Session, study_id: int, table: str, include_withdrawn: bool = False,
               include_test: bool = False) -> str:
    """The CSV text of one export of study ``study_id``.

    Parameters
    ----------
    session : Session
        An open database session.
    study_id : int
        The study.
    table : str
        One of :data:`EXPORT_NAMES`.
    include_withdrawn, include_test : bool
        Include withdrawn / test participants (both left out by default).

    Raises
    ------
    KeyError
        No such study, or no such table.
    """
    study = crud.get_study(session, study_id)
    if study is None:
        raise KeyError(f"no study with id {study_id}")
    return StudyExport(session, study, include_withdrawn=include_withdrawn,
                       include_test=include_test).csv(table)


def to_csv(frame: pd.DataFrame) -> str:
    out = io.StringIO()
    frame.to_csv(out, index=False, quoting=csv.QUOTE_MINIMAL, lineterminator="\n")
    return out.getvalue()


def _who(participant: Participant) -> dict[str, Any]:
    """The columns that say whose row it is (the first four of every table)."""
    return {"participant": participant.id, "label": participant.label,
            "status": participant.status, "is_test": bool(participant.is_test)}


def _base(row: Any, participant: Participant) -> dict[str, Any]:
    # Iterations and condition results are recorded in conditions only (their phase is unset).
    phase = row.phase or ("condition" if row.condition else None)
    return {**_who(participant), "phase": phase, "condition": row.condition,
            "order_position": row.order_position}


def _iso(moment: datetime) -> str:
    """ISO 8601 in UTC (SQLite hands back naive datetimes; they were stored in UTC)."""
    return (moment if moment.tzinfo else moment.replace(tzinfo=UTC)).isoformat()


def _frame(name: str, rows: list[dict[str, Any]]) -> pd.DataFrame:
    """A table with the codebook's columns, in its order, also when it has no rows."""
    columns = cb.columns(name)
    frame = pd.DataFrame(rows, columns=columns)
    for column, kind in cb.column_types(name).items():
        if kind == "integer":  # nullable ints stay ints (pandas would make them floats)
            frame[column] = frame[column].astype("Int64")
    return frame


def _timing(step: StepLog | None) -> dict[str, Any]:
    """When a step was sent and answered, by the server's and by the participant's clock."""
    if step is None:
        return dict.fromkeys(("served_at", "answered_at", "server_response_time_s",
                              "client_shown_at", "client_answered_at", "client_response_time_s",
                              "client_time_ms"))
    return {"served_at": step.served_at, "answered_at": step.answered_at,
            "server_response_time_s": seconds_between(step.served_at, step.answered_at),
            "client_shown_at": step.client_shown_at,
            "client_answered_at": step.client_answered_at,
            "client_response_time_s": seconds_between(step.client_shown_at,
                                                      step.client_answered_at),
            "client_time_ms": step.client_time_ms}
