"""The questionnaire scores the analysis reports: NASA-TLX (raw or weighted) and RoSAS."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from app.study.questionnaires import (
    ROSAS_FACTORS,
    ROSAS_RANGE,
    TLX_DIMENSIONS,
    TLX_PAIRS,
    TLX_RANGES,
)


def tlx_weights(comparisons: Mapping[str, float]) -> dict[str, int]:
    """The weight of each TLX subscale: how often it was picked in the 15 comparisons (0-5).

    ``comparisons`` holds the ``nasa_tlx_weights`` answers: ``<a>_vs_<b>`` -> 0 (a) or 1 (b).
    The weights sum to 15.
    """
    weights = dict.fromkeys(TLX_DIMENSIONS, 0)
    for a, b in TLX_PAIRS:
        key = f"{a}_vs_{b}"
        if key not in comparisons:
            raise ValueError(f"missing pairwise comparison {key!r}")
        choice = comparisons[key]
        if choice not in (0, 1):
            raise ValueError(f"comparison {key!r} must be 0 ({a}) or 1 ({b}), got {choice!r}")
        weights[b if choice == 1 else a] += 1
    return weights


def score_tlx(answers: Mapping[str, float], scale: int,
              weights: Mapping[str, float] | None = None) -> float:
    """The NASA-TLX workload score, on the scale of the ratings (1-7 or 0-100).

    Raw TLX (the default; Hart 2006, "NASA-TLX; 20 years later") is the mean of the six ratings.
    Weighted TLX (Hart & Staveland 1988) is sum_d w_d * r_d / 15, where w_d is how often
    subscale d was judged the larger contributor in the 15 pairwise comparisons.

    Parameters
    ----------
    answers : mapping
        The six ratings by subscale id (``mental``, ``physical``, ``temporal``, ``performance``,
        ``effort``, ``frustration``); other keys are ignored.
    scale : {7, 100}
        The protocol's ``tlx.scale``; ratings outside it are refused.
    weights : mapping, optional
        The ``nasa_tlx_weights`` answers (pair id -> 0/1); weighted TLX when given.
    """
    if scale not in TLX_RANGES:
        raise ValueError(f"scale must be one of {list(TLX_RANGES)}, got {scale!r}")
    lo, hi, _ = TLX_RANGES[scale]
    ratings = _ratings(answers, TLX_DIMENSIONS, lo, hi, "TLX")
    if weights is None:
        return sum(ratings.values()) / len(ratings)
    w = tlx_weights(weights)
    return sum(w[d] * ratings[d] for d in TLX_DIMENSIONS) / len(TLX_PAIRS)


def score_rosas(answers: Mapping[str, float]) -> dict[str, float]:
    """RoSAS factor scores: the mean of each factor's six items (1-9), by factor name."""
    items = tuple(i for words in ROSAS_FACTORS.values() for i in words)
    ratings = _ratings(answers, items, *ROSAS_RANGE, "RoSAS")
    return {factor: sum(ratings[i] for i in words) / len(words)
            for factor, words in ROSAS_FACTORS.items()}


def _ratings(answers: Mapping[str, float], ids: Sequence[str], lo: float, hi: float,
             what: str) -> dict[str, float]:
    missing = [i for i in ids if i not in answers]
    if missing:
        raise ValueError(f"{what} answers are missing {missing}")
    out = {}
    for i in ids:
        value = answers[i]
        if isinstance(value, bool) or not isinstance(value, int | float) or not lo <= value <= hi:
            raise ValueError(f"{what} item {i!r} must be a number in [{lo}, {hi}], got {value!r}")
        out[i] = float(value)
    return out
