"""``/metrics`` behind the admin token, by route template never by token; request ids; JSON
log lines; a database out of reach is a 503 that is counted and logged once."""

from __future__ import annotations

import json
import logging

from fastapi.testclient import TestClient

from app.api.main import create_app
from app.api.observability import JsonFormatter, request_id
from tests.api.conftest import ADMIN, AUTH, make_bot, new_participant, run_to_end
from tests.server import free_port


def _sample(text: str, name: str, **labels: str) -> float:
    for line in text.splitlines():
        if line.startswith(name) and all(f'{k}="{v}"' in line for k, v in labels.items()):
            return float(line.rsplit(" ", 1)[1])
    return 0.0


def test_metrics_count_requests_by_route_template(client):
    participant = new_participant(client)
    assert client.get("/metrics").status_code == 401
    before = client.get("/metrics", headers=AUTH).text
    route = "/api/session/{token}/step"
    for _ in range(3):
        assert client.get(f"/api/session/{participant['token']}/step").status_code == 200
    text = client.get("/metrics", headers=AUTH).text
    counted = _sample(text, "afs_requests_total", method="GET", route=route, status="200")
    assert counted - _sample(before, "afs_requests_total", method="GET", route=route,
                             status="200") == 3
    assert _sample(text, "afs_request_seconds_count", method="GET", route=route) >= 3
    assert participant["token"] not in text
    assert _sample(text, "afs_active_participants") >= 0


def test_retraining_time_is_observed_for_the_answers_that_end_a_round(client):
    participant = new_participant(client, "vase_pilot")
    before = _sample(client.get("/metrics", headers=AUTH).text, "afs_retrain_seconds_count")
    answered = run_to_end(client, participant["token"], make_bot("vase_pilot", seed=3))
    after = _sample(client.get("/metrics", headers=AUTH).text, "afs_retrain_seconds_count")
    queries = sum(a["step"]["kind"] == "query" for a in answered)
    assert 1 <= after - before < queries  # some answers end a round, not every one


def test_a_request_id_is_kept_or_made_and_sent_back(client):
    kept = client.get("/healthz", headers={"X-Request-ID": "abc-123"})
    assert kept.headers["X-Request-ID"] == "abc-123"
    made = client.get("/healthz", headers={"X-Request-ID": "not a token; " + "x" * 80})
    assert len(made.headers["X-Request-ID"]) == 32
    assert made.headers["X-Request-ID"] != client.get("/healthz").headers["X-Request-ID"]


def test_json_log_lines_carry_the_request_id():
    token = request_id.set("rid-7")
    try:
        record = logging.LogRecord("afs_study", logging.WARNING, __file__, 1, "lost %s",
                                   ("db",), None)
        entry = json.loads(JsonFormatter().format(record))
    finally:
        request_id.reset(token)
    assert entry["message"] == "lost db" and entry["request_id"] == "rid-7"
    assert entry["level"] == "WARNING"


def test_an_unreachable_database_is_a_counted_503(caplog):
    url = f"postgresql://postgres@127.0.0.1:{free_port()}/nowhere"  # nothing listens there
    app = create_app(url, ADMIN)
    with TestClient(app) as client, caplog.at_level(logging.WARNING, "afs_study.db"):
        before = _sample(client.get("/metrics", headers=AUTH).text,
                         "afs_database_errors_total")
        listed = client.get("/api/studies", headers=AUTH)
        assert listed.status_code == 503
        assert listed.headers["Retry-After"] == "2"
        assert "database" in listed.json()["detail"]
        assert client.get("/readyz").status_code == 503
        assert client.get("/healthz").status_code == 200
        after = _sample(client.get("/metrics", headers=AUTH).text, "afs_database_errors_total")
    assert after - before == 1
    lines = [r for r in caplog.records if "database unavailable" in r.getMessage()]
    assert len(lines) == 1 and "/api/studies" in lines[0].getMessage()
    assert lines[0].exc_info is None
    app.state.engine.dispose()
