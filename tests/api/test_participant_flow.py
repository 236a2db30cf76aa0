"""A simulated participant completes both shipped protocols through the HTTP API."""

from __future__ import annotations

import csv
import io

import pytest

from app.study.protocol import load_protocol
from tests.api.conftest import AUTH, make_bot, new_participant, run_to_end


def _csv(client, study_id: int, table: str) -> list[dict]:
    response = client.get(f"/api/studies/{study_id}/export/{table}.csv", headers=AUTH)
    assert response.status_code == 200, response.text
    return list(csv.DictReader(io.StringIO(response.text)))


@pytest.mark.parametrize(("protocol", "skip_rate"), [("kinova_delivery", 0.0),
                                                     ("vase_pilot", 0.3)])
def test_simulated_participant_completes_the_protocol(client, protocol, skip_rate):
    p = new_participant(client, protocol)
    answered = run_to_end(client, p["token"], make_bot(protocol, skip_rate=skip_rate))
    kinds = {a["step"]["kind"] for a in answered}
    assert {"consent", "query", "questionnaire"} <= kinds
    phases = {a["step"]["phase"] for a in answered}
    has_closing = bool(load_protocol(protocol).questionnaires.closing)
    assert phases == {"training", "condition"} | ({"closing"} if has_closing else set())
    conditions = [a["step"]["condition"] for a in answered if a["step"]["condition"]]
    assert list(dict.fromkeys(conditions)) == p["condition_order"]

    study_id = p["study"]["id"]
    responses = _csv(client, study_id, "responses")
    queries = [a for a in answered if a["step"]["kind"] == "query"]
    assert len(responses) == len(queries)
    assert sum(r["skipped"] == "True" for r in responses) == sum(
        a["body"].get("skip", False) for a in queries)
    items = _csv(client, study_id, "questionnaires")
    # One row per item answered: an optional item the participant left out has none.
    expected_items = sum(len(a["body"]["answers"]) for a in answered
                         if a["step"]["kind"] == "questionnaire")
    assert len(items) == expected_items
    for row in items:  # the long format the analysis needs
        assert row["participant"] and row["instrument"] and row["item"] and row["value"]
    prefs = _csv(client, study_id, "preference_models")
    assert sorted(r["format"] for r in prefs) == sorted(load_protocol(protocol).formats)
    results = _csv(client, study_id, "condition_results")
    assert [r["condition"] for r in results] == p["condition_order"]
    steps = _csv(client, study_id, "steps")
    assert len(steps) == len(answered)
    done = client.get(f"/api/session/{p['token']}/step").json()
    assert done["kind"] == "done" and done["progress"]["done"] == len(answered)


def test_condition_results_measure_the_learned_policy_on_the_true_nses(client):
    p = new_participant(client, "kinova_delivery")
    run_to_end(client, p["token"], make_bot("kinova_delivery", seed=3))
    results = _csv(client, p["study"]["id"], "condition_results")
    protocol = load_protocol("kinova_delivery")
    assert {r["strategy"] for r in results} == {c.strategy for c in protocol.conditions}
    for row in results:  # penalty = 5 per mild + 10 per severe NSE (H1 measure)
        expected = 5 * float(row["mild_nse"]) + 10 * float(row["severe_nse"])
        assert abs(float(row["nse_penalty"]) - expected) < 1e-9
        assert float(row["budget_used"]) >= 40 and int(row["queries"]) > 0
