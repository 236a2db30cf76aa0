"""Kill the server process mid-condition, start it again: the participant finishes exactly as an
uninterrupted run with the same seed does."""

from __future__ import annotations

import csv
import io

import httpx
from fastapi.testclient import TestClient

from app.api.main import create_app
from tests.api.conftest import ADMIN, AUTH, make_bot, run_to_end
from tests.server import ServerProcess


def _outcome(client, study_id: int) -> dict:
    def table(name):
        return client.get(f"/api/studies/{study_id}/export/{name}.csv", headers=AUTH).text

    results = table("condition_results").splitlines()
    # What was answered, without who (participant, label) and when (the server's clock).
    clock = {"participant", "label", "served_at", "answered_at", "server_response_time_s",
             "client_shown_at", "client_answered_at", "client_response_time_s", "client_time_ms"}
    responses = [{k: v for k, v in row.items() if k not in clock}
                 for row in csv.DictReader(io.StringIO(table("responses")))]
    return {"results": results, "responses": responses}


def test_kill_and_restart_mid_condition_loses_nothing(database_url, tmp_path):
    server = ServerProcess(database_url, tmp_path, ADMIN)
    server.start()
    try:
        with httpx.Client(base_url=server.url, timeout=30) as client:
            study = client.post("/api/studies", json={"protocol": "kinova_delivery"},
                                headers=AUTH).json()
            token = client.post(f"/api/studies/{study['id']}/participants", json={},
                                headers=AUTH).json()[0]["token"]
            bot = make_bot("kinova_delivery", seed=11)
            step = client.get(f"/api/session/{token}/step").json()
            kills = 0
            while step["kind"] != "done":
                body = bot.answer(step)
                in_condition = step["phase"] == "condition" and step["kind"] == "query"
                if in_condition and kills < 2 and step.get("query", {}).get("iteration") == 2:
                    server.kill()  # mid-condition, after acknowledged answers
                    kills += 1
                    server.start()
                response = client.post(f"/api/session/{token}/step/{step['step_id']}",
                                       json=body)
                assert response.status_code == 200, response.text
                step = response.json()
            assert kills == 2
            interrupted = _outcome(client, study["id"])
    finally:
        server.kill()

    # The same participant (same study seed, first to join) without interruption.
    fresh = tmp_path / "fresh.db"
    from app.db.engine import run_migrations

    run_migrations(f"sqlite:///{fresh}")
    app = create_app(f"sqlite:///{fresh}", ADMIN)
    with TestClient(app) as client:
        study = client.post("/api/studies", json={"protocol": "kinova_delivery"},
                            headers=AUTH).json()
        token = client.post(f"/api/studies/{study['id']}/participants", json={},
                            headers=AUTH).json()[0]["token"]
        run_to_end(client, token, make_bot("kinova_delivery", seed=11))
        uninterrupted = _outcome(client, study["id"])
    app.state.engine.dispose()

    assert interrupted["results"] == uninterrupted["results"]
    assert interrupted["responses"] == uninterrupted["responses"]
