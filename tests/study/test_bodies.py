"""The answer bodies: validated once, at the edge, into the engine's typed answers."""

from __future__ import annotations

import pytest

from app.afs.domains.base import TabularMDP
from app.afs.domains.grid import build_grid_domain
from app.afs.formats import AnswerError, CorrectionAnswer, LabelAnswer, Query, RankingAnswer
from app.afs.labels import Label
from app.study.bodies import FORMAT_BODIES, validate
from app.study.errors import InvalidError
from tests.afs.conftest import TINY_VASE


@pytest.fixture(scope="module")
def tiny_vase() -> TabularMDP:
    return build_grid_domain("vase", TINY_VASE, instance="tiny")


def _query(name: str) -> Query:
    return Query(name, 0, None, (1, 3)) if name == "ranking" else Query(name, 0, 3, (0, 1, 2, 3))


@pytest.mark.parametrize(("name", "body", "field"), [
    ("approval", {}, "approve"),
    ("approval", {"approve": "yes"}, "approve"),
    ("annotated_approval", {"label": "terrible"}, "label"),
    ("correction", {"accept": False}, "accept"),
    ("annotated_correction", {"correction": "up", "severity": "safe"}, "severity"),
    ("dam", {"demo": "up"}, "demo"),
    ("ranking", {"tie": "yes"}, "tie"),
    ("ranking", {"tie": True, "tie_break": "up"}, "tie_break"),  # the server breaks ties
])
def test_a_bad_body_is_refused_at_its_field(name, body, field):
    with pytest.raises(InvalidError) as info:
        validate(FORMAT_BODIES[name], body)
    assert any(field in problem.field for problem in info.value.problems)


def test_a_body_with_both_a_tie_and_a_preference_is_refused():
    with pytest.raises(InvalidError, match="either the preferred action or tie"):
        validate(FORMAT_BODIES["ranking"], {"tie": True, "preferred": "right"})


@pytest.mark.parametrize(("name", "body", "typed"), [
    ("annotated_approval", {"label": "mild"}, LabelAnswer(Label.MILD)),
    ("annotated_correction", {"correction": "down", "severity": "mild"},
     CorrectionAnswer(1, Label.MILD)),
    ("ranking", {"tie": True}, RankingAnswer(None, tie=True)),
    ("ranking", {"preferred": "right"}, RankingAnswer(3)),
])
def test_a_valid_body_builds_its_typed_answer_whose_json_is_the_body(tiny_vase, name, body,
                                                                     typed):
    answer = validate(FORMAT_BODIES[name], body).to_answer(_query(name), tiny_vase)
    assert answer == typed
    assert answer.to_json(tiny_vase) == body


def test_an_action_not_offered_is_refused_when_the_answer_is_built(tiny_vase):
    body = validate(FORMAT_BODIES["ranking"], {"preferred": "up"})
    with pytest.raises(AnswerError) as info:
        body.to_answer(_query("ranking"), tiny_vase)
    assert info.value.field == "preferred"
