"""The names of the measures the analysis tests, and their scales (no table library: the
protocol checks and the wide export's column names use them in every server process).

Every answered questionnaire item belongs to one *measure* (:func:`item_measure`); the scores
themselves are computed in :mod:`app.analysis.measures`.
"""

from __future__ import annotations

from collections.abc import Iterable

from app.study.questionnaires import ROSAS_FACTORS, ROSAS_RANGE

#: Columns that identify where a score belongs (also the columns of the score table).
SCORE_KEYS = ("participant", "label", "status", "is_test", "phase", "condition",
              "order_position", "format", "timing")
SCORE_COLUMNS = (*SCORE_KEYS, "instrument", "measure", "value")

ROSAS_FACTOR_OF = {item: factor for factor, items in ROSAS_FACTORS.items() for item in items}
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
    if instrument == "rosas" and item in ROSAS_FACTOR_OF:
        return f"rosas_{ROSAS_FACTOR_OF[item]}"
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
