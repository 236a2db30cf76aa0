"""The participant's HTML pages: the shell, its data block, static files, unknown links."""

from __future__ import annotations

import csv
import io
import json
import re

from app.study.protocol import PROTOCOL_DIR
from tests.api.conftest import AUTH, make_bot, new_participant


def _page_data(html: str) -> dict:
    match = re.search(r'<script type="application/json" id="page-data">(.*?)</script>', html,
                      re.S)
    assert match, "the page has no data block"
    return json.loads(match.group(1))


def test_participant_page_carries_its_data_in_a_json_block(client):
    p = new_participant(client, "kinova_delivery")
    response = client.get(f"/s/{p['token']}")
    assert response.status_code == 200
    assert response.headers["cache-control"] == "no-store"
    assert response.headers["referrer-policy"] == "no-referrer"
    html = response.text
    assert '<script type="module" src="/static/js/participant.js"></script>' in html
    for kind in ("consent", "instructions", "query", "questionnaire", "rollout", "done"):
        assert f'id="tpl-{kind}"' in html
    data = _page_data(html)
    assert data["step_url"] == f"/api/session/{p['token']}/step"
    assert data["sessions"] == {c: f"Session {i + 1}" for i, c in
                                enumerate(p["condition_order"])}
    scene = data["scene"]
    assert (scene["domain"], scene["width"], scene["height"]) == ("delivery", 6, 5)
    kinds = {c["kind"] for c in scene["cells"]}
    assert {"glass_vase", "bowl", "cardboard_box", "block", "bin"} <= kinds
    assert {o["name"] for o in scene["objects"]} == {"toy", "box"}
    assert scene["actions"]["up"] == {"label": "Up", "dx": 0, "dy": -1}
    assert scene["actions"]["place"] == {"label": "Put down"}


def test_grid_domain_scene_lists_walls_and_features(client):
    p = new_participant(client, "vase_pilot")
    scene = _page_data(client.get(f"/s/{p['token']}").text)["scene"]
    assert (scene["width"], scene["height"]) == (7, 7)
    kinds = {c["kind"] for c in scene["cells"]}
    assert {"wall", "vase", "vase_carpet", "goal"} <= kinds
    assert scene["start"] == [1, 1]


def test_unknown_token_gets_a_page_not_a_blank(client):
    response = client.get("/s/not-a-token")
    assert response.status_code == 404
    assert "does not open a study session" in response.text


def test_landing_page_and_static_files(client):
    assert "Robot feedback studies" in client.get("/").text
    for path in ("/static/css/app.css", "/static/js/participant.js",
                 "/static/js/participant_query.js", "/static/js/participant_grid.js"):
        assert client.get(path).status_code == 200, path


def _stored_study(client, language: str) -> dict:
    text = (PROTOCOL_DIR / "kinova_delivery.yaml").read_text().replace(
        "id: kinova_delivery", f"id: kinova_{language}", 1) + f"language: {language}\n"
    stored = client.post("/api/protocols", content=text,
                         headers={**AUTH, "Content-Type": "application/yaml"})
    return stored


def test_a_study_in_german_has_german_pages(client):
    stored = _stored_study(client, "de")
    assert stored.status_code == 201, stored.text
    p = new_participant(client, stored.json()["id"])
    html = client.get(f"/s/{p['token']}").text
    assert '<html lang="de">' in html and "Zum Inhalt springen" in html
    assert "Skip to the content" not in html and "I agree to take part" not in html
    data = _page_data(html)
    assert data["messages"]["retry"] == "Erneut versuchen"
    assert data["sessions"] == {c: f"Durchgang {i + 1}" for i, c in
                                enumerate(p["condition_order"])}
    assert data["scene"]["actions"]["up"]["label"] == "Nach oben"
    # The console stays in English.
    assert '<html lang="en">' in client.get("/console/signin").text


def test_an_unsupported_language_is_a_422_naming_the_field(client):
    response = _stored_study(client, "fr")
    assert response.status_code == 422, response.text
    assert any(e["field"] == "language" and "'fr'" in e["msg"]
               for e in response.json()["errors"]), response.json()


def test_a_german_study_says_why_it_stops_and_what_a_link_lacks_in_german(client):
    stored = _stored_study(client, "de")
    assert stored.status_code == 201, stored.text
    p = new_participant(client, stored.json()["id"])
    base = f"/api/studies/{p['study']['id']}/participants/{p['id']}"
    for status, words in (("paused", "pausiert"), ("withdrawn", "beendet")):
        assert client.patch(base, json={"status": status}, headers=AUTH).status_code == 200
        response = client.get(f"/api/session/{p['token']}/step")
        assert response.status_code == 403 and words in response.json()["detail"]
    html = {"Accept": "text/html"}
    page = client.get(f"/join/{p['study']['code']}", headers=html)
    assert page.status_code == 422 and '<html lang="de">' in page.text
    assert "Teilnehmer-ID" in page.text and "participant ID" not in page.text
    assert "Zum Inhalt springen" in page.text
    unknown = client.get("/join/nosuchcode", headers=html)  # no study: no language to read
    assert unknown.status_code == 404 and '<html lang="en">' in unknown.text


def test_a_german_study_refuses_a_questionnaire_answer_in_german_and_stores_english_options(
        client):
    stored = _stored_study(client, "de")
    p = new_participant(client, stored.json()["id"])
    bot = make_bot("kinova_delivery", seed=4)
    step = client.get(f"/api/session/{p['token']}/step").json()
    while step["kind"] != "questionnaire" or step["questionnaire"]["id"] != "demographics":
        step = client.post(f"/api/session/{p['token']}/step/{step['step_id']}",
                           json=bot.answer(step)).json()
    items = {i["id"]: i for i in step["questionnaire"]["items"]}
    assert items["gender"]["options"][:2] == ["Frau", "Mann"]
    url = f"/api/session/{p['token']}/step/{step['step_id']}"
    answers = {"age": 150, "gender": "Frau", "robot_experience": items[
        "robot_experience"]["options"][1]}
    refused = client.post(url, json={"answers": answers})
    assert refused.status_code == 422
    assert "außerhalb des Bereichs" in refused.json()["errors"][0]["msg"]
    assert client.post(url, json={"answers": {**answers, "age": 30}}).status_code == 200
    rows = [r for r in csv.DictReader(io.StringIO(client.get(
        f"/api/studies/{p['study']['id']}/export/questionnaires.csv", headers=AUTH).text))
        if r["instrument"] == "demographics"]
    by_item = {r["item"]: r for r in rows}
    assert (by_item["gender"]["value"], by_item["gender"]["text"]) == ("1.0", "Woman")
    assert by_item["robot_experience"]["text"] == \
        "General awareness of similar robot products"
