"""The participant's HTML pages: the shell, its data block, static files, unknown links."""

from __future__ import annotations

import json
import re

from tests.api.conftest import new_participant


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
