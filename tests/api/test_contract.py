"""The step API's contract: idempotency, stale steps, bad bodies, tokens and the admin token."""

from __future__ import annotations

import pytest

from tests.api.conftest import AUTH, make_bot, new_participant


def _advance_to(client, token, kind, bot):
    step = client.get(f"/api/session/{token}/step").json()
    while step["kind"] != kind:
        step = client.post(f"/api/session/{token}/step/{step['step_id']}",
                           json=bot.answer(step)).json()
    return step


def test_reposting_the_same_answer_returns_the_same_step_and_writes_nothing(client):
    p = new_participant(client)
    token = p["token"]
    step = client.get(f"/api/session/{token}/step").json()
    first = client.post(f"/api/session/{token}/step/{step['step_id']}", json={"ack": True})
    again = client.post(f"/api/session/{token}/step/{step['step_id']}", json={"ack": True})
    assert first.status_code == again.status_code == 200
    assert first.json() == again.json()
    steps = client.get(f"/api/studies/{p['study']['id']}/export/steps.csv", headers=AUTH).text
    assert len(steps.strip().splitlines()) == 2  # header + one answered step


def test_a_stale_step_is_a_409_with_the_current_step(client):
    p = new_participant(client)
    token = p["token"]
    step = client.get(f"/api/session/{token}/step").json()
    client.post(f"/api/session/{token}/step/{step['step_id']}", json={"ack": True})
    stale = client.post(f"/api/session/{token}/step/{step['step_id']}", json={"ack": False})
    assert stale.status_code == 409
    assert stale.json()["current_step_id"] == step["step_id"] + 1
    ahead = client.post(f"/api/session/{token}/step/{step['step_id'] + 5}", json={"ack": True})
    assert ahead.status_code == 409


@pytest.mark.parametrize(("body", "field"), [
    ({}, "approve"),
    ({"approve": "yes"}, "approve"),
    ({"skip": True}, "skip"),
    ([1, 2], "body"),
])
def test_bad_query_answers_are_422_naming_the_field_and_change_nothing(client, body, field):
    p = new_participant(client)
    token = p["token"]
    step = _advance_to(client, token, "query", make_bot("kinova_delivery"))
    assert step["query"]["format"] == "approval" and not step["query"]["skippable"]
    response = client.post(f"/api/session/{token}/step/{step['step_id']}", json=body)
    assert response.status_code == 422
    assert response.json()["errors"][0]["field"] == field
    assert client.get(f"/api/session/{token}/step").json() == step


def test_questionnaire_answers_out_of_range_are_refused(client):
    p = new_participant(client)
    token = p["token"]
    bot = make_bot("kinova_delivery")
    step = _advance_to(client, token, "questionnaire", bot)
    if step["questionnaire"]["id"] == "demographics":  # after consent: on to a rating scale
        step = client.post(f"/api/session/{token}/step/{step['step_id']}",
                           json=bot.answer(step)).json()
        step = _advance_to(client, token, "questionnaire", bot)
    items = step["questionnaire"]["items"]
    answers = {item["id"]: item["min"] for item in items}
    answers[items[0]["id"]] = items[0]["max"] + 1
    response = client.post(f"/api/session/{token}/step/{step['step_id']}",
                           json={"answers": answers})
    assert response.status_code == 422
    assert items[0]["id"] in response.json()["errors"][0]["field"]
    missing = client.post(f"/api/session/{token}/step/{step['step_id']}", json={"answers": {}})
    assert missing.status_code == 422


def test_experimenter_routes_need_the_admin_token(client):
    p = new_participant(client)
    study = p["study"]["id"]
    for method, url in (("post", "/api/studies"), ("get", f"/api/studies/{study}"),
                        ("post", f"/api/studies/{study}/participants"),
                        ("get", f"/api/studies/{study}/export/responses.csv")):
        assert getattr(client, method)(url).status_code == 401
        wrong = {"Authorization": "Bearer nope"}
        assert getattr(client, method)(url, headers=wrong).status_code == 403
        as_participant = {"Authorization": f"Bearer {p['token']}"}
        assert getattr(client, method)(url, headers=as_participant).status_code == 403


def test_a_token_reaches_only_its_own_session(client):
    first = new_participant(client)
    second = client.post(f"/api/studies/{first['study']['id']}/participants", json={},
                         headers=AUTH).json()[0]
    step = client.get(f"/api/session/{first['token']}/step").json()
    client.post(f"/api/session/{first['token']}/step/{step['step_id']}", json={"ack": True})
    other = client.get(f"/api/session/{second['token']}/step").json()
    assert other["step_id"] == 1  # untouched by the first participant's answer
    assert client.get("/api/session/not-a-token/step").status_code == 404
    assert "token" not in client.get(f"/api/studies/{first['study']['id']}/export/"
                                     "responses.csv", headers=AUTH).text.splitlines()[0]


@pytest.mark.parametrize("name", ["/etc/shadow", "../study_protocols/vase_pilot",
                                  "vase_pilot.yaml", "no_such_protocol"])
def test_a_study_is_created_only_from_a_shipped_protocol_by_name(client, name):
    response = client.post("/api/studies", json={"protocol": name}, headers=AUTH)
    assert response.status_code in (404, 422), response.text
    body = response.json()
    assert "root" not in response.text  # nothing of a file is echoed
    if response.status_code == 422:
        assert body["errors"][0]["field"] == "protocol"
    listed = client.get("/api/studies", headers=AUTH).json()
    assert listed == []


def test_a_protocol_of_the_protocol_folder_is_found_by_name(database_url, tmp_path):
    from fastapi.testclient import TestClient

    from app.api.main import create_app
    from app.study.protocol import PROTOCOL_DIR
    from tests.api.conftest import ADMIN

    text = (PROTOCOL_DIR / "vase_pilot.yaml").read_text().replace("id: vase_pilot", "id: mine")
    (tmp_path / "mine.yaml").write_text(text)
    app = create_app(database_url, ADMIN, protocol_dir=tmp_path)
    with TestClient(app) as client:
        names = [p["name"] for p in client.get("/api/protocols", headers=AUTH).json()]
        assert "mine" in names and "vase_pilot" in names
        created = client.post("/api/studies", json={"protocol": "mine"}, headers=AUTH)
        assert created.status_code == 201 and created.json()["protocol"] == "mine"
    app.state.engine.dispose()


def test_recruitment_link_creates_once_and_resumes(client):
    p = new_participant(client)
    code = p["study"]["code"]
    first = client.get(f"/join/{code}?PROLIFIC_PID=abc123", follow_redirects=False)
    again = client.get(f"/join/{code}?PROLIFIC_PID=abc123", follow_redirects=False)
    other = client.get(f"/join/{code}?PROLIFIC_PID=zzz", follow_redirects=False)
    assert first.status_code == 303 and first.headers["location"] == again.headers["location"]
    assert other.headers["location"] != first.headers["location"]
    missing = client.get(f"/join/{code}")
    assert missing.status_code == 422 and missing.json()["errors"][0]["field"] == "PROLIFIC_PID"
    overview = client.get(f"/api/studies/{p['study']['id']}", headers=AUTH).json()
    assert len(overview["participants"]) == 3


def test_orders_stay_balanced_as_participants_join(client):
    p = new_participant(client)
    client.post(f"/api/studies/{p['study']['id']}/participants", json={"count": 7},
                headers=AUTH)
    overview = client.get(f"/api/studies/{p['study']['id']}", headers=AUTH).json()
    counts = [o["participants"] for o in overview["orders"]]
    assert sum(counts) == 8 and max(counts) - min(counts) <= 1
