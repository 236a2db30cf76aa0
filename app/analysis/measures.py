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

from collections.abc import Iterable, Mapping
from typing import Any

import pandas as pd

from app.study.questionnaires import ROSAS_FACTORS, ROSAS_RANGE, TLX_DIMENSIONS
from app.study.scoring import score_rosas, score_tlx

#: Columns that identify where a score belongs (also the columns of the score table).
SCORE_KEYS = ("participant", "label", "status", "is_test", "phase", "condition",
              "order_position", "format", "timing")
SCORE_COLUMNS = (*SCORE_KEYS, "instrument", "measure", "value")

_ROSAS_FACTOR_OF = {item: factor for factor, items in ROSAS_FACTORS.items() for item in items}
#: Closing items that rate one condition are named ``<condition>_<aspect>``.
CLOSING_ASPECTS = ("speed", "safety")

#: Every measure the shipped questionnaires and condition results produce: id -> description.
#: Unknown instruments score as ``<instrument>_<item>``.
MEASURES: dict[str, str] = {
    "nse_penalty": "NSE penalty of the learned policy on the true NSEs: 5 per mild + 10 per "
                   "severe NSE, mean over 100 rollouts (paper, H1)",
    "mild_nse": "mild NSEs per episode of the learned policy (mean over 100 rollouts)",
    "severe_nse": "severe NSEs per episode of the learned policy (mean over 100 rollouts)",
    "task_cost": "task cost (steps) per episode of the learned policy (mean over 100 rollouts)",
    "nasa_tlx": "NASA-TLX workload: mean of the six subscales (raw TLX) on the protocol's scale "
                "(1-7 in the paper)",
    "nasa_tlx_weighted": "weighted NASA-TLX workload: sum of weight x rating over the six "
                         "subscales / 15, the weights (0-5) from the 15 pairwise comparisons "
                         "asked in the same list as the TLX page (only when the protocol's "
                         "tlx.weighted; a TLX page without them has the raw score only)",
    "rosas_competence": "RoSAS competence: mean of reliable, competent, knowledgeable, "
                        "interactive, responsive, capable (1-9)",
    "rosas_warmth": "RoSAS warmth: mean of organic, social, emotional, compassionate, happy, "
                    "feeling (1-9)",
    "rosas_discomfort": "RoSAS discomfort: mean of scary, strange, awkward, dangerous, awful, "
                        "aggressive (1-9)",
    "trust": "trust that the robot acts safely, 0-100 % (timing: before / after the condition)",
    "trust_change": "trust after minus trust before the condition (percentage points)",
    "alignment_critical_states": "the robot asked in the states I consider important (1-7)",
    "alignment_formats": "the feedback formats matched my preferences (1-7)",
    "psi_rating": "self-reported likelihood of answering a query in this format, 0-100 %",
    "effort": "self-reported effort of giving feedback in this format, C(f) (1-7)",
    "closing_speed": "closing: how quickly the robot learned in this condition (1-7)",
    "closing_safety": "closing: how safely the robot acted after learning in this condition (1-7)",
    "closing_multi_vs_single": "closing: several formats chosen by the robot (7) vs one single "
                               "format (1)",
    "pilot_intelligent_feedback": "pilot: how intelligent the choice of formats was (1-5)",
    "pilot_critical_states": "pilot: were the queried states critical? (0 no, 1 yes)",
    "pilot_improved": "pilot: did the agent's performance improve? (0 no, 1 yes)",
    "nasa_tlx_weights": "pairwise comparisons of weighted TLX (0 first, 1 second subscale); "
                        "weights, not a score",
}

#: Condition-result columns (of the ``condition_results`` export) that are measures.
RESULT_MEASURES = ("nse_penalty", "mild_nse", "severe_nse", "task_cost")


def item_measure(instrument: str, item: str) -> str:
    """The measure an answered item belongs to (the ``measure`` column of the long export)."""
    if instrument in ("nasa_tlx", "nasa_tlx_weights"):
        return instrument  # weighted TLX is a second score of the nasa_tlx items
    if instrument == "rosas" and item in _ROSAS_FACTOR_OF:
        return f"rosas_{_ROSAS_FACTOR_OF[item]}"
    if instrument == "trust":
        return "trust"
    if instrument == "alignment":
        return f"alignment_{item}"
    if instrument == "format_ratings":
        return {"psi": "psi_rating"}.get(item, item)
    if instrument == "closing":
        aspect = closing_aspect(item)
        return f"closing_{aspect[1] if aspect else item}"
    if instrument == "pilot_assessment":
        return f"pilot_{item}"
    return f"{instrument}_{item}"


def closing_aspect(item: str, conditions: Iterable[str] | None = None) -> tuple[str, str] | None:
    """``(condition, aspect)`` of a closing item that rates one condition, else None.

    With ``conditions`` the prefix must be one of them; without, any prefix is taken.
    """
    for aspect in CLOSING_ASPECTS:
        suffix = f"_{aspect}"
        if item.endswith(suffix) and len(item) > len(suffix):
            condition = item[: -len(suffix)]
            if conditions is None or condition in set(conditions):
                return condition, aspect
    return None


_SCALES = {"nse_penalty": "penalty per episode", "mild_nse": "NSEs per episode",
           "severe_nse": "NSEs per episode", "task_cost": "steps per episode",
           "trust": "0-100 %", "trust_change": "percentage points", "psi_rating": "0-100 %",
           "effort": "1-7", "alignment_critical_states": "1-7", "alignment_formats": "1-7",
           "closing_speed": "1-7", "closing_safety": "1-7", "closing_multi_vs_single": "1-7",
           "pilot_intelligent_feedback": "1-5", "pilot_critical_states": "0 no, 1 yes",
           "pilot_improved": "0 no, 1 yes"}


def measure_scale(measure: str, tlx_scale: int = 7) -> str:
    """The scale of a measure for an axis label: ``"1-7"``, ``"0-100 %"``, ``"per episode"``...

    Parameters
    ----------
    measure : str
        A measure id (:data:`MEASURES`); unknown measures have no scale (``""``).
    tlx_scale : {7, 100}
        The protocol's ``tlx.scale``.
    """
    if measure in ("nasa_tlx", "nasa_tlx_weighted"):
        return "1-7" if tlx_scale == 7 else "0-100"
    if measure.startswith("rosas_"):
        return f"{ROSAS_RANGE[0]}-{ROSAS_RANGE[1]}"
    return _SCALES.get(measure, "")


def infer_tlx_scale(values: Iterable[float]) -> int:
    """7 (the paper's subscales) unless some TLX rating lies beyond 7 (then the 0-100 scale)."""
    return 100 if any(v > 7 or v < 1 for v in values) else 7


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
        elif instrument == "rosas" and set(_ROSAS_FACTOR_OF) <= set(answers):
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
