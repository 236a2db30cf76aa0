"""The wide export's table: one row per participant, in the columns
:func:`app.analysis.wide_names.wide_columns` names (the naming rule and what each cell holds are
described there; that module needs no table library, so the protocol checks use it in every
server process)."""

from __future__ import annotations

import json
from typing import Any

import pandas as pd

from app.analysis.measure_names import item_measure
from app.analysis.wide_names import (
    BASE_COLUMNS,
    ITEMIZED,
    RESULT_TEXTS,
    item_column,
    score_column,
    timed_instruments,
    typed_items,
    typed_names,
    wide_columns,
)
from app.study.protocol import Protocol
from app.study.questionnaires import Item


def _typed_values(item: Item, column: str, row: dict[str, Any]) -> dict[str, Any]:
    """The wide cells of one answered typed item (its long-table ``row``)."""
    if item.type == "choice":
        return {column: row["text"]}
    if item.type == "multi":
        ticked = set(json.loads(row["text"])) if isinstance(row["text"], str) else set()
        _, *ticks = typed_names(column, item)
        return {column: ";".join(o for o in item.options if o in ticked),
                **{tick: int(o in ticked) for tick, o in zip(ticks, item.options, strict=True)}}
    return {column: row["value"]}


def wide_table(protocol: Protocol, participants: pd.DataFrame, questionnaires: pd.DataFrame,
               scores: pd.DataFrame, condition_results: pd.DataFrame,
               preference_models: pd.DataFrame, responses: pd.DataFrame) -> pd.DataFrame:
    """One row per participant of ``participants``; columns :func:`wide_columns` (any column
    the data has beyond them, which a protocol change could cause, is appended)."""
    timed = timed_instruments(protocol)
    typed = typed_items(protocol)
    # A typed number item is also a single-item score; its column comes from the long table.
    typed_measures = {(i, item_measure(i, item)) for i, item in typed}
    rows: dict[int, dict[str, Any]] = {}
    for p in participants.to_dict("records"):
        rows[p["participant"]] = {name: p[name] for name, _, _ in BASE_COLUMNS}
    for r in scores.to_dict("records"):
        if r["participant"] in rows and (r["instrument"], r["measure"]) not in typed_measures:
            rows[r["participant"]][score_column(r, timed)] = r["value"]
    for r in questionnaires.to_dict("records"):
        if r["participant"] not in rows:
            continue
        item = typed.get((r["instrument"], r["item"]))
        if r["instrument"] in ITEMIZED:
            rows[r["participant"]][item_column(r, timed)] = r["value"]
        elif item is not None and item.type != "text":
            rows[r["participant"]].update(_typed_values(item, item_column(r, timed), r))
    for r in condition_results.to_dict("records"):
        if r["participant"] in rows:
            row, c = rows[r["participant"]], r["condition"]
            row[f"{c}_position"] = r["order_position"]
            row.update({f"{c}_{k}": r[k] for k in RESULT_TEXTS})
    for r in preference_models.to_dict("records"):
        if r["participant"] in rows:
            rows[r["participant"]].update({f"pref_{r['format']}_{k}": r[k]
                                           for k in ("psi", "cost", "beta")})
    practice = responses[(responses["phase"] == "training") & ~responses["skipped"].astype(bool)]
    for (pid, fmt), n in practice.groupby(["participant", "format"]).size().items():
        if pid in rows:
            rows[pid][f"train_{fmt}_answered"] = int(n)
    for row in rows.values():  # a participant with a preference model answered 0 or more
        for f in protocol.formats:
            if f"pref_{f}_psi" in row:
                row.setdefault(f"train_{f}_answered", 0)
    columns = [c for c, _, _ in wide_columns(protocol)]
    extra = sorted({k for row in rows.values() for k in row} - set(columns))
    frame = pd.DataFrame(list(rows.values()), columns=columns + extra)
    for name, kind, _ in wide_columns(protocol):
        if kind == "integer":
            frame[name] = frame[name].astype("Int64")
    return frame
