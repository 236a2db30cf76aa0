"""A protocol's own questionnaires: the schema's problems at their paths, each item type's
answer checks, attention checks, the shipped demographics, and how a session ends."""

from __future__ import annotations

import copy
from datetime import datetime, timedelta

import pytest

from app.study.context import SessionContext
from app.study.errors import InvalidError
from app.study.items import QuestionnaireError, validate_answers
from app.study.machine import answer_step, current_step, new_session, seconds_left, time_out
from app.study.protocol import ProtocolError, load_protocol, protocol_from_dict
from app.study.questionnaires import get_questionnaire
from app.study.wording import PREFER_NOT_TO_SAY, ROBOT_EXPERIENCE

EVERY_TYPE = {
    "id": "experience", "title": "About your experience", "text": "Optional instructions.",
    "items": [
        {"id": "comfort", "type": "likert", "text": "I felt comfortable.", "points": 5,
         "anchors": ["Strongly disagree", "Strongly agree"]},
        {"id": "effort", "type": "slider", "text": "Effort?", "min": 0, "max": 10, "step": 0.5},
        {"id": "check_1", "type": "choice", "text": 'Choose "Rarely".',
         "options": ["Never", "Rarely", "Often", "Always"], "attention": "Rarely"},
        {"id": "liked", "type": "multi", "text": "What did you like?",
         "options": ["Clips", "Questions", "Robot"]},
        {"id": "hours", "type": "number", "text": "Hours a week with computers?", "min": 0,
         "max": 168},
        {"id": "remarks", "type": "text", "text": "Anything else?", "required": False,
         "max_length": 20},
    ],
}


def _data(**changes) -> dict:
    data = load_protocol("kinova_delivery").model_dump(mode="json")
    data["custom_questionnaires"] = [copy.deepcopy(EVERY_TYPE)]  # instead of its own
    data["questionnaires"]["closing"] = ["closing"]
    data["questionnaires"] = {**data["questionnaires"],
                              "after_consent": ["demographics", "experience"]}
    data.update(changes)
    return data


def _problems(data) -> list[str]:
    with pytest.raises(ProtocolError) as info:
        protocol_from_dict(data)
    return info.value.problems


def _has(problems: list[str], path: str, *words: str) -> bool:
    return any(p.startswith(f"{path}: ") and all(w in p for w in words) for p in problems)


def test_every_item_type_loads_and_is_asked_where_scheduled() -> None:
    protocol = protocol_from_dict(_data())
    q = get_questionnaire("experience", protocol)
    assert [i.type for i in q.items] == ["likert", "slider", "choice", "multi", "number", "text"]
    assert (q.items[0].min, q.items[0].max, q.items[0].step) == (1, 5, 1)
    assert q.items[2].attention == "Rarely"
    ctx = SessionContext(protocol, protocol.domain.load())
    outline = ctx.outline(list(protocol.condition_names))
    assert [(s.kind, s.questionnaire) for s in outline[:3]] == [
        ("consent", None), ("questionnaire", "demographics"), ("questionnaire", "experience")]


@pytest.mark.parametrize(("change", "path", "words"), [
    (lambda q: q["items"][0].update(type="rating"), "custom_questionnaires.0.items.0",
     ("likert",)),
    (lambda q: q["items"][2].pop("options"), "custom_questionnaires.0.items.2.options",
     ("required",)),
    (lambda q: q["items"][2].update(options=["Only"]), "custom_questionnaires.0.items.2.options",
     ("at least 2",)),
    (lambda q: q["items"][2].update(attention="Sometimes"),
     "custom_questionnaires.0.items.2.attention", ("not one of the options",)),
    (lambda q: q["items"][0].update(attention=6), "custom_questionnaires.0.items.0.attention",
     ("1-5",)),
    (lambda q: q["items"][1].update(attention=3), "custom_questionnaires.0.items.1.attention",
     ("not permitted",)),
    (lambda q: q["items"][5].update(id="comfort"), "custom_questionnaires.0.items.5.id",
     ("duplicate",)),
    (lambda q: q["items"][0].update(points=12), "custom_questionnaires.0.items.0.points",
     ("12",)),
    (lambda q: q["items"][1].update(min=10), "custom_questionnaires.0.items.1.max",
     ("greater than min",)),
    (lambda q: q["items"][1].update(step=3), "custom_questionnaires.0.items.1.step",
     ("does not divide",)),
    # A step too small to count the positions (schemathesis found a 500 here).
    (lambda q: q["items"][1].update(step=5e-324), "custom_questionnaires.0.items.1.step",
     ("too small",)),
    (lambda q: q["items"][1].update(min=-1e308, max=1e308), "custom_questionnaires.0.items.1.step",
     ("too small",)),
    (lambda q: q["items"][5].update(max_length=6000),
     "custom_questionnaires.0.items.5.max_length", ("5000",)),
    (lambda q: q.update(id="trust"), "custom_questionnaires.0.id", ("shipped",)),
    (lambda q: q["items"][3].update(options=["A", "A"]),
     "custom_questionnaires.0.items.3.options", ("more than once",)),
])
def test_each_problem_is_at_its_field_path(change, path, words) -> None:
    data = _data()
    change(data["custom_questionnaires"][0])
    problems = _problems(data)
    assert _has(problems, path, *words), problems


def test_a_slot_naming_an_unknown_questionnaire_and_duplicate_ids() -> None:
    data = _data()
    data["questionnaires"]["after_condition"] = ["trust", "experiance"]
    data["custom_questionnaires"].append(copy.deepcopy(EVERY_TYPE))
    problems = _problems(data)
    assert _has(problems, "questionnaires.after_condition.1", "unknown questionnaire",
                "'experiance'"), problems
    assert _has(problems, "custom_questionnaires.1.id", "duplicate"), problems
    data = _data()
    data["questionnaires"]["after_consent"] = ["nasa_tlx"]
    assert _has(_problems(data), "questionnaires.after_consent", "cannot be asked here")


def test_demographics_asks_age_gender_and_the_papers_robot_experience() -> None:
    q = get_questionnaire("demographics", load_protocol("kinova_delivery"))
    items = {i.id: i for i in q.items}
    assert (items["age"].type, items["age"].min, items["age"].max) == ("number", 18, 100)
    assert PREFER_NOT_TO_SAY in items["gender"].options
    assert "I describe myself another way" in items["gender"].options
    assert items["gender_self"].type == "text" and not items["gender_self"].required
    assert items["robot_experience"].options[:4] == ROBOT_EXPERIENCE
    good = {"age": 30, "gender": "Woman", "robot_experience": ROBOT_EXPERIENCE[1]}
    assert validate_answers(q, good) == {"age": 30.0, "gender": "Woman",
                                         "robot_experience": ROBOT_EXPERIENCE[1]}
    for age in (17, 101, 30.5, "30", True):
        with pytest.raises(QuestionnaireError) as info:
            validate_answers(q, {**good, "age": age})
        assert info.value.field == "answers.age"


@pytest.mark.parametrize(("item", "value"), [
    ("comfort", 0), ("comfort", 2.5), ("comfort", "3"), ("effort", 10.25), ("effort", 11),
    ("check_1", "rarely"), ("check_1", 2), ("liked", "Clips"), ("liked", ["Clips", "Clips"]),
    ("liked", ["Sound"]), ("hours", 1.5), ("hours", -1), ("remarks", "x" * 21),
    ("remarks", 5), ("remarks", "   "),
])
def test_each_wrong_answer_is_refused_naming_its_item(item, value) -> None:
    q = get_questionnaire("experience", protocol_from_dict(_data()))
    answers = {"comfort": 3, "effort": 2.5, "check_1": "Rarely", "liked": [], "hours": 10,
               item: value}
    with pytest.raises(QuestionnaireError) as info:
        validate_answers(q, answers)
    assert info.value.field == f"answers.{item}"


def test_optional_items_may_be_left_out_required_ones_not() -> None:
    q = get_questionnaire("experience", protocol_from_dict(_data()))
    answers = {"comfort": 3, "effort": 2.5, "check_1": "Rarely", "liked": ["Robot"],
               "hours": 10}
    assert validate_answers(q, answers)["liked"] == ["Robot"]
    with pytest.raises(QuestionnaireError, match="must be answered"):
        validate_answers(q, {k: v for k, v in answers.items() if k != "hours"})


# -- the step machine's outcomes --------------------------------------------------------------
NOW = datetime(2027, 1, 1, 12, 0)


def _session(**changes):
    protocol = protocol_from_dict(_data(**changes))
    ctx = SessionContext(protocol, protocol.domain.load())
    state = new_session(ctx, list(protocol.condition_names), 1, NOW.isoformat())
    return ctx, state


def _answer(ctx, state, body):
    return answer_step(ctx, state, state["step_id"], body, NOW.isoformat())


def test_declining_consent_ends_as_no_consent_with_its_code() -> None:
    ctx, state = _session(completion={"code": "DONE1", "no_consent": {
        "code": "NOCONSENT", "url": "https://example.org/no"}})
    out = _answer(ctx, state, {"decline": True})
    assert out.step.kind == "done" and out.step.outcome == "no_consent"
    assert (out.step.completion_code, out.step.completion_url) == ("NOCONSENT",
                                                                   "https://example.org/no")
    assert [type(r).__name__ for r in out.records] == ["StepRecord"]  # only the decline
    with pytest.raises(InvalidError):
        _answer(ctx, state, {"decline": False})


def _demographics(ctx, state):
    state = _answer(ctx, state, {"ack": True}).state
    return _answer(ctx, state, {"answers": {"age": 40, "gender": PREFER_NOT_TO_SAY,
                                            "robot_experience": ROBOT_EXPERIENCE[0]}}).state


GOOD = {"comfort": 3, "effort": 2.5, "liked": ["Robot"], "hours": 10, "remarks": "Fine."}


def test_failed_attention_checks_are_recorded_and_screen_out_after_n() -> None:
    ctx, state = _session(screening={"screen_out_after": 1},
                          completion={"screened_out": {"code": "SCREENED"}})
    state = _demographics(ctx, state)
    with pytest.raises(InvalidError) as info:  # a wrong answer: 422 naming the item
        _answer(ctx, state, {"answers": {**GOOD, "check_1": "Sometimes"}})
    assert "answers.check_1" in str(info.value.detail if hasattr(info.value, "detail")
                                    else info.value)
    out = _answer(ctx, state, {"answers": {**GOOD, "check_1": "Often"}})
    check = [r for r in out.records if getattr(r, "item", None) == "check_1"][0]
    assert check.attention_failed is True and check.text == "Often" and check.value == 3
    liked = [r for r in out.records if getattr(r, "item", None) == "liked"][0]
    assert liked.text == '["Robot"]' and liked.value == 1 and liked.attention_failed is None
    assert out.step.kind == "done" and out.step.outcome == "screened_out"
    assert out.step.completion_code == "SCREENED" and out.state["attention_failures"] == 1


def test_without_screening_a_failure_is_only_counted() -> None:
    ctx, state = _session()
    state = _demographics(ctx, state)
    out = _answer(ctx, state, {"answers": {**GOOD, "check_1": "Never"}})
    assert out.step.kind != "done" and out.state["attention_failures"] == 1
    passed = _answer(ctx, state, {"answers": {**GOOD, "check_1": "Rarely"}})
    assert passed.state["attention_failures"] == 0


def test_a_session_past_its_time_limit_times_out() -> None:
    ctx, state = _session(recruitment={"time_limit_minutes": 30},
                          completion={"timed_out": {"code": "LATE"}})
    assert seconds_left(ctx, state, NOW + timedelta(minutes=25)) == 5 * 60
    assert time_out(ctx, state, NOW + timedelta(minutes=29)) is None
    ended = time_out(ctx, state, NOW + timedelta(minutes=31))
    assert ended is not None and ended["outcome"] == "timed_out"
    step = current_step(ctx, ended)
    assert (step.kind, step.outcome, step.completion_code) == ("done", "timed_out", "LATE")
    assert time_out(ctx, ended, NOW + timedelta(minutes=60)) is None  # ended once
    assert seconds_left(*_session()[:2], NOW + timedelta(days=9)) is None  # no limit
