"""From answered items to the measures the analysis tests (the paper's "Analysis").

Every answered questionnaire item belongs to one *measure*: the six NASA-TLX subscales to
``nasa_tlx``, the six items of a RoSAS factor to ``rosas_<factor>``, a single-item question to
itself. :func:`item_measure` names it (the long export carries it as the ``measure`` column), and
:func:`score_answers` turns the item rows of a long table into one score per participant,
questionnaire page and measure, using the study's scoring functions (``score_tlx``,
``score_rosas``). Raw TLX and RoSAS factors are means of their items, so for them the mean of a
measure's item rows (e.g. ``AnovaRM(..., aggregate_func="mean")`` on the long CSV) equals the
score. ``nasa_tlx`` is always the raw TLX; when the protocol asks the pairwise comparisons
(``tlx.weighted``) every TLX page that has them gets a second score, ``nasa_tlx_weighted``.

The learned policy's NSE penalty and mild/severe NSE counts (the H1 measure) join the same score
table from the condition results (:func:`condition_result_scores`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import pandas as pd

from app.analysis.measure_names import (
    RESULT_MEASURES,
    ROSAS_FACTOR_OF,
    SCORE_COLUMNS,
    SCORE_KEYS,
    closing_aspect,
    infer_tlx_scale,
    item_measure,
)
from app.study.questionnaires import TLX_DIMENSIONS
from app.study.scoring import score_rosas, score_tlx


def score_answers(long: pd.DataFrame, tlx_scale: int | None = None) -> pd.DataFrame:
    """One row per participant, questionnaire page and measure, from the long item table.

    Parameters
    ----------
    long : DataFrame
        The ``questionnaires`` export (one row per answered item; needs ``participant``,
        ``step_id``, ``instrument``, ``item``, ``value`` and the columns of :data:`SCORE_KEYS`).
    tlx_scale : {7, 100}, optional
        The protocol's ``tlx.scale``; inferred from the ratings when omitted.

    Returns
    -------
    DataFrame
        Columns :data:`SCORE_COLUMNS`. ``trust_change`` rows (after minus before) are added for
        every condition with both trust ratings; a TLX page with its pairwise comparisons gives
        ``nasa_tlx`` (raw) and ``nasa_tlx_weighted``.
    """
    if "text" in long:  # choices, multis and texts are described, not scored
        long = long[long["text"].isna() | (long["text"] == "")]
    long = long[long["value"].notna() & (long["instrument"] != "demographics")]
    if long.empty:
        return pd.DataFrame(columns=list(SCORE_COLUMNS))
    long = _normalised(long)
    tlx = long[long["instrument"] == "nasa_tlx"]["value"]
    scale = tlx_scale or infer_tlx_scale(tlx.tolist())
    weights = _tlx_weights(long)
    rows: list[dict[str, Any]] = []
    for _, page in long.groupby(["participant", "step_id", "instrument"], sort=False):
        records = page.to_dict("records")
        first = records[0]
        instrument = first["instrument"]
        answers = {r["item"]: r["value"] for r in records}
        keys = {k: first[k] for k in SCORE_KEYS}
        if instrument == "nasa_tlx" and set(TLX_DIMENSIONS) <= set(answers):
            rows.append({**keys, "instrument": instrument, "measure": "nasa_tlx",
                         "value": score_tlx(answers, scale)})
            comparisons = weights.get(_weight_key(first))
            if comparisons is not None:
                rows.append({**keys, "instrument": instrument, "measure": "nasa_tlx_weighted",
                             "value": score_tlx(answers, scale, comparisons)})
        elif instrument == "rosas" and set(ROSAS_FACTOR_OF) <= set(answers):
            rows += [{**keys, "instrument": instrument, "measure": f"rosas_{factor}",
                      "value": value} for factor, value in score_rosas(answers).items()]
        elif instrument != "nasa_tlx_weights":  # the comparisons weight TLX; not a measure
            # Single-item measures: each row keeps its own keys.
            rows += [{**_item_keys(r), "instrument": instrument,
                      "measure": item_measure(instrument, r["item"]), "value": r["value"]}
                     for r in records]
    scores = pd.DataFrame(rows, columns=list(SCORE_COLUMNS))
    change = _trust_change(scores)
    if not change.empty:
        scores = pd.concat([scores, change], ignore_index=True)
    scores["value"] = scores["value"].astype(float)
    return scores


def condition_result_scores(results: pd.DataFrame) -> pd.DataFrame:
    """The H1 measures of the ``condition_results`` export as rows of the score table."""
    if results.empty:
        return pd.DataFrame(columns=list(SCORE_COLUMNS))
    frames = []
    for measure in RESULT_MEASURES:
        if measure not in results:
            continue
        frame = pd.DataFrame({k: results.get(k) for k in SCORE_KEYS})
        frame["phase"] = "condition"
        frame["instrument"] = "condition_result"
        frame["measure"] = measure
        frame["value"] = results[measure].astype(float)
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)[list(SCORE_COLUMNS)]


def _normalised(long: pd.DataFrame) -> pd.DataFrame:
    """Missing optional key columns added as empty; ``value`` as float."""
    long = long.copy()
    for column in SCORE_KEYS:
        if column not in long:
            long[column] = None
    long["value"] = long["value"].astype(float)
    return long


def _item_keys(row: Mapping[str, Any]) -> dict[str, Any]:
    """The keys of a single-item score; a closing item about one condition belongs to it (the
    export says so already; a long table from elsewhere may not)."""
    keys = {k: row[k] for k in SCORE_KEYS}
    if row["instrument"] == "closing" and pd.isna(keys["condition"]):
        aspect = closing_aspect(row["item"])
        if aspect:
            keys["condition"] = aspect[0]
    return keys


def _weight_key(row: Any) -> tuple:
    # A TLX page and its comparisons match when asked in the same place (same participant,
    # phase, condition, format and timing); the protocol check (_check_tlx) requires them in
    # the same list for that reason.
    return tuple(None if pd.isna(row[k]) else row[k]
                 for k in ("participant", "phase", "condition", "format", "timing"))


def _tlx_weights(long: pd.DataFrame) -> dict[tuple, dict[str, float]]:
    """Weighted TLX: the pairwise comparisons asked with each TLX page (same slot)."""
    comparisons = long[long["instrument"] == "nasa_tlx_weights"]
    out: dict[tuple, dict[str, float]] = {}
    for _, row in comparisons.iterrows():
        out.setdefault(_weight_key(row), {})[row["item"]] = row["value"]
    return out


def _trust_change(scores: pd.DataFrame) -> pd.DataFrame:
    """After minus before, per participant and condition (both ratings needed)."""
    trust = scores[(scores["measure"] == "trust") & scores["timing"].isin(["before", "after"])]
    pairs: dict[tuple, dict[str, Any]] = {}
    for row in trust.to_dict("records"):
        key = (row["participant"], row["phase"], row["condition"])
        pairs.setdefault(key, {"row": row})[row["timing"]] = row["value"]
    rows = [{**pair["row"], "timing": None, "measure": "trust_change",
             "value": pair["after"] - pair["before"]}
            for pair in pairs.values() if "before" in pair and "after" in pair]
    return pd.DataFrame(rows, columns=list(SCORE_COLUMNS))
