"""Tests of the questionnaires: their items, answer validation, and TLX / RoSAS scoring."""

from __future__ import annotations

import math

import pytest

from app.afs.formats import AnswerError
from app.study.items import Item, Questionnaire, QuestionnaireError, validate_answers
from app.study.protocol import Protocol, load_protocol
from app.study.questionnaires import (
    INSTRUMENT_SOURCES,
    QUESTIONNAIRE_IDS,
    ROSAS_FACTORS,
    TLX_DIMENSIONS,
    TLX_PAIRS,
    get_questionnaire,
)
from app.study.scoring import score_rosas, score_tlx, tlx_weights


@pytest.fixture(scope="module")
def kinova() -> Protocol:
    return load_protocol("kinova_delivery")


def _with_tlx(protocol: Protocol, **tlx) -> Protocol:
    return protocol.model_copy(update={"tlx": protocol.tlx.model_copy(update=tlx)})


def test_every_instrument_builds(kinova: Protocol) -> None:
    weighted = _with_tlx(kinova, weighted=True)
    for qid in QUESTIONNAIRE_IDS:
        q = get_questionnaire(qid, weighted, {"format": "dam"})
        assert q.id == qid and q.items and q.instrument
        assert len(set(q.item_ids)) == len(q.items)
        d = q.to_dict()
        assert set(d) >= {"id", "title", "instrument", "items"}
        assert set(d["items"][0]) == {"id", "text", "type", "min", "max", "step", "anchors",
                                      "options", "required", "max_length", "lines"}
        assert "attention" not in d["items"][0]  # the expected answer is never sent


def test_nasa_tlx_follows_the_protocol_scale(kinova: Protocol) -> None:
    seven = get_questionnaire("nasa_tlx", kinova, {})
    assert seven.item_ids == ("mental", "physical", "temporal", "performance", "effort",
                              "frustration")
    assert {(i.min, i.max, i.step) for i in seven.items} == {(1, 7, 1)}
    perf = next(i for i in seven.items if i.id == "performance")
    assert perf.anchors == ("Perfect", "Failure")  # good -> poor
    hundred = get_questionnaire("nasa_tlx", _with_tlx(kinova, scale=100), {})
    assert {(i.min, i.max, i.step) for i in hundred.items} == {(0, 100, 5)}


def test_tlx_weights_has_15_pairs_only_when_weighted(kinova: Protocol) -> None:
    with pytest.raises(ValueError, match="weighted"):
        get_questionnaire("nasa_tlx_weights", kinova, {})
    q = get_questionnaire("nasa_tlx_weights", _with_tlx(kinova, weighted=True), {})
    assert len(q.items) == 15
    assert {(i.min, i.max, i.step) for i in q.items} == {(0, 1, 1)}
    assert q.items[0].id == "mental_vs_physical"
    assert q.items[0].anchors == ("Mental Demand", "Physical Demand")


def test_rosas_has_18_nine_point_items_in_three_factors(kinova: Protocol) -> None:
    q = get_questionnaire("rosas", kinova, {})
    assert len(q.items) == 18 and {(i.min, i.max) for i in q.items} == {(1, 9)}
    assert set(q.item_ids) == {i for items in ROSAS_FACTORS.values() for i in items}
    assert "competent" in ROSAS_FACTORS["competence"]
    assert "social" in ROSAS_FACTORS["warmth"]
    assert "awkward" in ROSAS_FACTORS["discomfort"]


def test_trust_and_alignment_scales(kinova: Protocol) -> None:
    (trust,) = get_questionnaire("trust", kinova, {}).items
    assert (trust.min, trust.max, trust.step) == (0, 100, 10)
    assert "act safely" in trust.text
    alignment = get_questionnaire("alignment", kinova, {})
    assert alignment.item_ids == ("critical_states", "formats")
    assert {(i.min, i.max, i.step) for i in alignment.items} == {(1, 7, 1)}


def test_format_ratings_name_the_format(kinova: Protocol) -> None:
    q = get_questionnaire("format_ratings", kinova, {"format": "dam"})
    psi, effort = q.items
    assert psi.id == "psi" and "Show the robot" in psi.text  # the participant's name of it
    assert not any(word in item.text.lower() for item in q.items
                   for word in ("query", "format", "demo-action"))  # plain words
    assert (psi.min, psi.max, psi.step) == (0, 100, 10)
    assert effort.id == "effort" and (effort.min, effort.max) == (1, 7)
    with pytest.raises(ValueError, match="format"):
        get_questionnaire("format_ratings", kinova, {})
    with pytest.raises(ValueError, match="format"):
        get_questionnaire("format_ratings", kinova, {"format": "annotated_approval"})


def test_closing_compares_the_participants_conditions_in_order(kinova: Protocol) -> None:
    q = get_questionnaire("closing", kinova, {"conditions": ["afs", "ri"]})
    assert q.item_ids == ("afs_speed", "afs_safety", "ri_speed", "ri_safety", "multi_vs_single")
    assert q.items[0].text.startswith("Session 1:") and q.items[2].text.startswith("Session 2:")
    default = get_questionnaire("closing", kinova, {})
    assert len(default.items) == 2 * len(kinova.conditions) + 1


def test_unknown_questionnaire_is_refused(kinova: Protocol) -> None:
    with pytest.raises(ValueError, match="unknown questionnaire 'sus'"):
        get_questionnaire("sus", kinova, {})


# -- validation -----------------------------------------------------------------------------
Q = Questionnaire("q", "Q", "custom", (Item("a", "A?", 1, 7, 1), Item("b", "B?", 0, 100, 5)))


def test_valid_answers_come_back_as_floats_in_item_order() -> None:
    assert validate_answers(Q, {"b": 35, "a": 7}) == {"a": 7.0, "b": 35.0}


@pytest.mark.parametrize("answers, field, words", [
    ({"a": 3}, "answers.b", "missing"),
    ({"a": 3, "b": 10, "c": 1}, "answers.c", "unknown item"),
    ({"a": "3", "b": 10}, "answers.a", "expected a number"),
    ({"a": True, "b": 10}, "answers.a", "expected a number"),
    ({"a": math.nan, "b": 10}, "answers.a", "expected a number"),
    ({"a": 8, "b": 10}, "answers.a", "out of range"),
    ({"a": 0, "b": 10}, "answers.a", "out of range"),
    ({"a": 2.5, "b": 10}, "answers.a", "not on the scale"),
    ({"a": 2, "b": 12}, "answers.b", "not on the scale"),
])
def test_bad_answers_name_the_field(answers, field: str, words: str) -> None:
    with pytest.raises(QuestionnaireError) as info:
        validate_answers(Q, answers)
    assert info.value.field == field
    assert words in info.value.message
    assert isinstance(info.value, AnswerError)  # the web layer maps both to one 422


def test_non_mapping_answers_are_refused() -> None:
    with pytest.raises(QuestionnaireError) as info:
        validate_answers(Q, [1, 2])
    assert info.value.field == "answers"


# -- scoring --------------------------------------------------------------------------------
RATINGS = {"mental": 6, "physical": 1, "temporal": 3, "performance": 2, "effort": 5,
           "frustration": 4}


def test_raw_tlx_is_the_mean_of_the_six() -> None:
    assert score_tlx(RATINGS, 7) == pytest.approx(21 / 6)
    assert score_tlx({d: 50 for d in TLX_DIMENSIONS}, 100) == 50


def test_weighted_tlx_by_hand() -> None:
    # mental beats everything (5), effort beats all but mental (4), temporal 3, frustration 2,
    # performance 1, physical 0: weighted = (6*5 + 5*4 + 3*3 + 4*2 + 2*1 + 1*0) / 15 = 69 / 15.
    rank = ["mental", "effort", "temporal", "frustration", "performance", "physical"]
    comparisons = {f"{a}_vs_{b}": int(rank.index(b) < rank.index(a)) for a, b in TLX_PAIRS}
    assert tlx_weights(comparisons) == {"mental": 5, "effort": 4, "temporal": 3,
                                        "frustration": 2, "performance": 1, "physical": 0}
    assert score_tlx(RATINGS, 7, weights=comparisons) == pytest.approx(69 / 15)


def test_tlx_scoring_refuses_bad_input() -> None:
    with pytest.raises(ValueError, match="missing"):
        score_tlx({"mental": 3}, 7)
    with pytest.raises(ValueError, match="mental"):
        score_tlx({**RATINGS, "mental": 50}, 7)
    with pytest.raises(ValueError, match="scale"):
        score_tlx(RATINGS, 10)
    with pytest.raises(ValueError, match="missing pairwise"):
        score_tlx(RATINGS, 7, weights={"mental_vs_physical": 0})


def test_rosas_factor_is_the_mean_of_its_items() -> None:
    answers = {i: 9 for i in ROSAS_FACTORS["competence"]}
    answers |= dict(zip(ROSAS_FACTORS["warmth"], [1, 2, 3, 4, 5, 6], strict=True))
    answers |= {i: 2 for i in ROSAS_FACTORS["discomfort"]}
    assert score_rosas(answers) == {"competence": 9.0, "warmth": 3.5, "discomfort": 2.0}
    with pytest.raises(ValueError, match="missing"):
        score_rosas({"reliable": 5})


def test_every_instrument_has_a_documented_source() -> None:
    assert set(INSTRUMENT_SOURCES) == set(QUESTIONNAIRE_IDS)
