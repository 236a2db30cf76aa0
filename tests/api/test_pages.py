"""The participant's HTML pages: the shell, its data block, static files, unknown links."""

from __future__ import annotations

import json
import re

from app.study.protocol import PROTOCOL_DIR
from tests.api.conftest import AUTH, new_participant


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
