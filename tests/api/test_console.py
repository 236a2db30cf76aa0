"""The experimenter console's pages and JSON API: access, participants' lifecycle, deletion."""

from __future__ import annotations

import io

import pandas as pd
from sqlalchemy import func, select

from app.analysis.exports import EXPORT_NAMES
from app.db.models import PARTICIPANT_TABLES, Participant
from tests.api.conftest import ADMIN, AUTH, make_bot, run_to_end

CONSOLE = {"X-Requested-With": "afs-console"}


def _study(client, protocol: str = "vase_pilot", count: int = 2) -> tuple[int, list[dict]]:
    study = client.post("/api/studies", json={"protocol": protocol}, headers=AUTH).json()
    created = client.post(f"/api/studies/{study['id']}/participants",
                          json={"count": count, "label": "room-1"}, headers=AUTH)
    assert created.status_code == 201, created.text
    return study["id"], created.json()


def _pages(study: int, participant: int) -> list[str]:
    return ["/console", f"/console/studies/{study}",
            f"/console/studies/{study}/participants/{participant}",
            f"/console/studies/{study}/report"]


def _admin_routes(study: int, participant: int) -> list[tuple[str, str, dict | None]]:
    base = f"/api/studies/{study}"
    routes = [("get", "/api/protocols", None), ("get", "/api/studies", None),
              ("post", "/api/studies", {"protocol": "vase_pilot"}),
              ("get", base, None), ("get", f"{base}/settings", None),
              ("post", f"{base}/close", None),
              ("post", f"{base}/participants", {"count": 1}),
              ("get", f"{base}/participants/{participant}", None),
              ("patch", f"{base}/participants/{participant}", {"status": "paused"}),
              ("delete", f"{base}/participants/{participant}", None),
              ("get", f"{base}/exports.zip", None), ("get", f"{base}/export/codebook.md", None),
              ("get", f"{base}/analysis", None), ("get", f"{base}/report.html", None),
              ("get", f"{base}/report.zip", None),
              ("post", f"{base}/jobs", {"kind": "exports.zip"}), ("get", "/api/jobs/1", None),
              ("get", "/api/jobs/1/result", None)]
    routes += [("get", f"{base}/export/{name}.csv", None)
               for name in (*EXPORT_NAMES, "participants_private")]
    routes += [("get", "/api/protocols/vase_pilot", None), ("post", "/api/protocols", {}),
               ("post", "/api/protocols/check", {}),
               ("post", "/api/protocols/vase_pilot/preview", None),
               ("delete", f"{base}/participants?external_id=x", None),
               ("delete", f"{base}/test-participants", None)]
    return routes


def _call(client, method: str, url: str, body, **kwargs):
    if body is not None:
        kwargs["json"] = body
    return client.request(method.upper(), url, **kwargs)


def test_console_and_exports_refuse_requests_without_the_admin_token(client):
    study, (p, _) = _study(client)
    participant_token = {"Authorization": f"Bearer {p['token']}"}
    for method, url, body in _admin_routes(study, p["id"]):
        assert _call(client, method, url, body).status_code == 401, url
        wrong = _call(client, method, url, body, headers={"Authorization": "Bearer nope"})
        assert wrong.status_code == 403, url
        assert _call(client, method, url, body, headers=participant_token).status_code == 403, url
        client.cookies.set("afs_admin", p["token"])  # a participant token as the console cookie
        assert _call(client, method, url, body, headers=CONSOLE).status_code == 403, url
        client.cookies.clear()
    for url in _pages(study, p["id"]):
        for headers, cookie in (({}, None), (participant_token, None), ({}, p["token"])):
            if cookie:
                client.cookies.set("afs_admin", cookie)
            response = client.get(url, headers=headers, follow_redirects=False)
            client.cookies.clear()
            assert response.status_code == 303, url
            assert response.headers["location"].startswith("/console/signin?next=")
    # nothing was changed by any of those requests
    assert client.get(f"/api/studies/{study}", headers=AUTH).json()[
        "participants"][0]["status"] == "active"
    assert len(client.get("/api/studies", headers=AUTH).json()) == 1  # no preview study
    assert {p["kind"] for p in client.get("/api/protocols", headers=AUTH).json()} == {"shipped"}


def test_signing_in_sets_a_session_cookie_that_opens_the_console(client):
    study, (p, _) = _study(client)
    assert client.get("/console/signin").status_code == 200
    refused = client.post("/api/console/signin", json={"token": p["token"]})
    assert refused.status_code == 403 and "afs_admin" not in client.cookies
    signed_in = client.post("/api/console/signin", json={"token": ADMIN})
    assert signed_in.status_code == 204
    cookie = signed_in.headers["set-cookie"]
    assert "HttpOnly" in cookie and "SameSite=lax" in cookie and "Max-Age" not in cookie
    for url in _pages(study, p["id"]):
        page = client.get(url)
        assert page.status_code == 200, url
        assert '<script type="application/json" id="page-data">' in page.text
    assert client.get(f"/api/studies/{study}").status_code == 200
    # a cookie-authenticated change needs the console's header (a cross-site form cannot set it)
    assert client.post(f"/api/studies/{study}/participants", json={}).status_code == 403
    assert client.post(f"/api/studies/{study}/participants", json={},
                       headers=CONSOLE).status_code == 201
    assert client.post("/api/console/signout").status_code == 204
    assert client.get("/console", follow_redirects=False).status_code == 303
    assert client.get(f"/api/studies/{study}").status_code == 401


def test_sign_in_only_returns_to_pages_of_this_site(client):
    for target, expected in (("/console/studies/1", "/console/studies/1"),
                             ("https://evil.example/", "/console"), ("//evil.example", "/console")):
        page = client.get("/console/signin", params={"next": target})
        assert f'"next": "{expected}"' in page.text


def test_progress_shows_each_participant_and_the_balance_of_orders(client):
    study, created = _study(client, count=4)
    run_to_end(client, created[0]["token"], make_bot("vase_pilot"))
    progress = client.get(f"/api/studies/{study}", headers=AUTH).json()
    rows = {p["id"]: p for p in progress["participants"]}
    done, waiting = rows[created[0]["id"]], rows[created[1]["id"]]
    assert done["status"] == "completed" and done["kind"] == "done"
    assert done["phase"] == "closing" and done["time_on_task_s"] is not None
    assert done["progress"]["done"] == done["steps_answered"] > 50
    assert waiting["kind"] == "consent" and waiting["steps_answered"] == 0
    assert waiting["url"].endswith(created[1]["token"])
    assert [b["participants"] for b in progress["orders"]] == [1, 1, 1, 1, 1, 1][:len(
        progress["orders"])] or sum(b["participants"] for b in progress["orders"]) == 4
    assert sum(b["completed"] for b in progress["orders"]) == 1
    settings = client.get(f"/api/studies/{study}/settings", headers=AUTH).json()
    assert [c["name"] for c in settings["conditions"]] == ["ri", "afs_random_states", "afs"]


def test_pausing_and_withdrawing_stop_a_participant(client):
    study, (p, other) = _study(client)
    base = f"/api/studies/{study}/participants/{p['id']}"
    token = p["token"]
    assert client.patch(base, json={"status": "paused"}, headers=AUTH).json()["status"] == "paused"
    assert client.post(f"/api/session/{token}/step/1", json={"ack": True}).status_code == 403
    assert client.patch(base, json={"status": "active"}, headers=AUTH).status_code == 200
    assert client.post(f"/api/session/{token}/step/1", json={"ack": True}).status_code == 200
    assert client.patch(base, json={"status": "withdrawn"}, headers=AUTH).status_code == 200
    assert client.post(f"/api/session/{token}/step/2", json={"ack": True}).status_code == 403
    progress = client.get(f"/api/studies/{study}", headers=AUTH).json()
    assert sum(b["withdrawn"] for b in progress["orders"]) == 1
    assert client.patch(base, json={"status": "completed"}, headers=AUTH).status_code == 422
    run_to_end(client, other["token"], make_bot("vase_pilot"))
    other_url = f"/api/studies/{study}/participants/{other['id']}"
    assert client.patch(other_url, json={"status": "paused"}, headers=AUTH).status_code == 409
    missing = f"/api/studies/{study}/participants/999999"
    assert client.patch(missing, json={"status": "paused"}, headers=AUTH).status_code == 404


def test_closing_a_study_refuses_new_participants(client):
    study, _ = _study(client, count=1)
    assert client.post(f"/api/studies/{study}/close", headers=AUTH).status_code == 200
    assert client.post(f"/api/studies/{study}/participants", json={},
                       headers=AUTH).status_code == 409
    assert client.post(f"/api/studies/{study}/close", headers=AUTH).status_code == 409
    assert client.get(f"/api/studies/{study}", headers=AUTH).json()["closed"] is True


def test_participant_detail_has_the_preference_model_queries_and_pictures(client):
    study, (p, _) = _study(client)
    answered = run_to_end(client, p["token"], make_bot("vase_pilot", seed=4))
    detail = client.get(f"/api/studies/{study}/participants/{p['id']}", headers=AUTH).json()
    formats = [f["id"] for f in detail["formats"]]
    assert [x["format"] for x in detail["preferences"]] == formats
    assert all(0 <= x["psi"] <= 1 and x["cost"] > 0 for x in detail["preferences"])
    queries = [a for a in answered if a["step"]["kind"] == "query"]
    learning = [q for c in detail["conditions"] for q in c["queries"]]
    assert len(detail["training"]) + len(learning) == len(queries)
    assert all(q["response_time_s"] is not None for q in learning)
    domain = detail["domain"]
    for c in detail["conditions"]:
        assert c["status"] == "done" and c["result"]["nse_penalty"] >= 0
        assert c["iterations"] and all(set(it["utilities"]) == set(formats)
                                       for it in c["iterations"])
        picture = c["picture"]
        for layer in picture["true"] + picture["learned"]:
            assert len(layer["cells"]) == domain["height"]
            assert all(len(row) == domain["width"] for row in layer["cells"])
        assert picture["rollout"] and 0 <= picture["accuracy"] <= 1
    # the vase map's vases are NSE cells in the true picture
    true = detail["conditions"][0]["picture"]["true"][0]["cells"]
    assert true[2][1] == 1 and true[2][3] == 2  # V on carpet (mild), $ on hard floor (severe)


def test_deleting_a_participant_removes_every_row_of_theirs(client):
    study, (gone, kept) = _study(client)
    for p, seed in ((gone, 1), (kept, 2)):
        run_to_end(client, p["token"], make_bot("vase_pilot", seed=seed))
    before = {name: _csv(client, study, name) for name in EXPORT_NAMES}
    for name in ("participants", "wide", "questionnaires", "responses", "steps", "iterations",
                 "preference_models", "condition_results", "scores"):
        assert (before[name]["participant"] == gone["id"]).any(), name
    url = f"/api/studies/{study}/participants/{gone['id']}"
    assert client.delete(url, headers=AUTH).status_code == 204
    assert client.delete(url, headers=AUTH).status_code == 404
    app = client.app
    with app.state.session_factory() as session:
        assert session.get(Participant, gone["id"]) is None
        for model in PARTICIPANT_TABLES:
            n = session.scalar(select(func.count()).select_from(model)
                               .where(model.participant_id == gone["id"]))
            assert n == 0, model.__tablename__
    for name in EXPORT_NAMES:
        after = _csv(client, study, name)
        if "participant" in after:
            assert not (after["participant"] == gone["id"]).any(), name
            kept_rows = before[name][before[name]["participant"] == kept["id"]]
            assert len(after) == len(kept_rows), name
    assert client.get(f"/api/session/{gone['token']}/step").status_code == 404
    assert client.get(f"/api/session/{kept['token']}/step").json()["kind"] == "done"


def _csv(client, study: int, name: str) -> pd.DataFrame:
    response = client.get(f"/api/studies/{study}/export/{name}.csv", headers=AUTH)
    assert response.status_code == 200, response.text
    return pd.read_csv(io.StringIO(response.text))


def test_the_report_is_served_to_the_experimenter(client):
    """The analysis (JSON with the report's HTML) and the report page, of one finished study."""
    study, (p, q) = _study(client)
    for token, seed in ((p["token"], 1), (q["token"], 2)):
        run_to_end(client, token, make_bot("vase_pilot", seed=seed))
    response = client.get(f"/api/studies/{study}/analysis", headers=AUTH)
    assert response.status_code == 200
    body = response.json()
    assert body["analysis"]["n_participants"] == 2
    assert "<h2>Across learning conditions</h2>" in body["html"]
    assert "data:image/png;base64," in body["html"]
    response = client.get(f"/api/studies/{study}/report.html", headers=AUTH)
    assert response.status_code == 200
    assert response.text.startswith("<!doctype html>")
