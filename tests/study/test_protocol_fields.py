"""A name given twice in a protocol: one check, one wording, at the later one's path."""

from __future__ import annotations

import copy

from app.study.protocol.fields import FirstSeen
from tests.study.test_custom_questionnaires import EVERY_TYPE, _data, _problems


def test_first_seen_reports_every_later_copy_against_the_first():
    names = FirstSeen("conditions", "condition name")
    found = [names.duplicate(n, i, f"conditions.{i}.name") for i, n in enumerate("abab")]
    assert found == [None, None,
                     "conditions.2.name: duplicate condition name 'a' (also conditions.0)",
                     "conditions.3.name: duplicate condition name 'b' (also conditions.1)"]
    assert names.first == {"a": 0, "b": 1}


def test_conditions_questionnaires_and_items_given_twice_read_alike_in_order():
    data = _data()
    data["conditions"].append(copy.deepcopy(data["conditions"][0]))
    twin = copy.deepcopy(EVERY_TYPE)
    twin["items"][5] = {**twin["items"][0], "attention": 6}  # a second "comfort", checked too
    data["custom_questionnaires"].append(twin)
    problems = _problems(data)
    last = len(data["conditions"]) - 1
    first_name = data["conditions"][0]["name"]
    assert (f"conditions.{last}.name: duplicate condition name {first_name!r} (also "
            "conditions.0)") in problems
    duplicate_id = ("custom_questionnaires.1.id: duplicate questionnaire id 'experience' (also "
                    "custom_questionnaires.0)")
    duplicate_item = ("custom_questionnaires.1.items.5.id: duplicate item id 'comfort' (also "
                      "custom_questionnaires.1.items.0)")
    assert duplicate_id in problems and duplicate_item in problems
    # The questionnaire's id comes before its items' problems, an item's id before its other
    # problems (the order the checks always had).
    attention = "custom_questionnaires.1.items.5.attention: 6 is not one of the answers 1-5"
    assert problems.index(duplicate_id) < problems.index(duplicate_item) < problems.index(
        attention)
