"""Reports and the full export as jobs (admin token): started, followed with their progress,
fetched when done; computed by the host's report process, not by the server process."""

from __future__ import annotations

import io
import json
import os
import time
import zipfile

from app.analysis.catalogue import EXPORT_NAMES
from app.db import jobs as job_table
from tests.api.conftest import AUTH, make_bot, new_participant, run_to_end

#: Seconds a job may take on a busy machine (the report process starts and imports first).
PATIENCE = 600


def _follow(client, job: dict) -> list[dict]:
    """Every status of the job until it is done or failed: each request waits for news."""
    seen = [job]
    deadline = time.monotonic() + PATIENCE
    while seen[-1]["status"] in ("queued", "running"):
        assert time.monotonic() < deadline, f"job {job['id']} did not end: {seen[-1]}"
        response = client.get(f"/api/jobs/{job['id']}", params={"wait": 30}, headers=AUTH)
        assert response.status_code == 200, response.text
        seen.append(response.json())
    return seen


def _finished_study(client) -> int:
    p = new_participant(client, "vase_pilot")
    run_to_end(client, p["token"], make_bot("vase_pilot"))
    return p["study"]["id"]


def test_an_export_job_reports_progress_then_hands_out_its_zip(client):
    study = _finished_study(client)
    started = client.post(f"/api/studies/{study}/jobs", json={"kind": "exports.zip"},
                          headers=AUTH)
    assert started.status_code == 202, started.text
    job = started.json()
    assert job["status"] == "queued" and job["progress"] == 0 and job["result_url"] is None
    seen = _follow(client, job)
    done = seen[-1]
    assert done["status"] == "done", done
    progress = [s["progress"] for s in seen]
    assert progress == sorted(progress) and done["progress"] == 1.0
    assert done["filename"] == f"study{study}_exports.zip"
    result = client.get(done["result_url"], headers=AUTH)
    assert result.status_code == 200
    assert result.headers["content-type"] == "application/zip"
    names = zipfile.ZipFile(io.BytesIO(result.content)).namelist()
    assert {f"study{study}/{name}.csv" for name in EXPORT_NAMES} <= set(names)
    assert f"study{study}/participants_private.csv" not in names  # only when asked for
    # Computed by the report process, not by this one: the job's row says which.
    with client.app.state.session_factory() as session:
        row = job_table.get_job(session, done["id"])
        assert row.claimed_by and not row.claimed_by.endswith(f":{os.getpid()}")


def test_an_analysis_job_gives_the_analysis_as_data(client):
    study = _finished_study(client)
    job = client.post(f"/api/studies/{study}/jobs", headers=AUTH,
                      json={"kind": "analysis", "posthoc": "holm"}).json()
    done = _follow(client, job)[-1]
    assert done["status"] == "done", done
    assert done["params"]["posthoc"] == "holm"
    body = json.loads(client.get(done["result_url"], headers=AUTH).content)
    assert body["analysis"]["n_participants"] == 1
    assert "<h2>" in body["html"]


def test_a_job_not_done_has_no_file_yet_and_a_failed_one_says_why(client):
    study = _finished_study(client)
    with client.app.state.session_factory() as session:
        # Queued directly, with no report process asked to start: it stays queued.
        waiting = job_table.add_job(session, study_id=study, kind="report.html",
                                    params={"posthoc": "tukey"})
    status = client.get(f"/api/jobs/{waiting.id}", headers=AUTH).json()
    assert status["status"] == "queued" and status["progress"] == 0
    early = client.get(f"/api/jobs/{waiting.id}/result", headers=AUTH)
    assert early.status_code == 409 and "queued" in early.json()["detail"]
    # A job the report process cannot compute (parameters no route would write: here they
    # lack the post hoc method) ends as failed, with its reason.
    with client.app.state.session_factory() as session:
        broken = job_table.add_job(session, study_id=study, kind="report.html", params={})
    client.app.state.reports.ensure_runner()
    jobs = {j: _follow(client, client.get(f"/api/jobs/{j}", headers=AUTH).json())[-1]
            for j in (waiting.id, broken.id)}
    assert jobs[waiting.id]["status"] == "done"
    assert jobs[broken.id]["status"] == "failed" and jobs[broken.id]["error"]
    failed = client.get(f"/api/jobs/{broken.id}/result", headers=AUTH)
    assert failed.status_code == 409 and "failed" in failed.json()["detail"]


def test_bad_job_requests_are_refused_with_a_reason(client):
    study = _finished_study(client)
    unknown = client.post(f"/api/studies/{study}/jobs", json={"kind": "everything"},
                          headers=AUTH)
    assert unknown.status_code == 422 and unknown.json()["errors"][0]["field"] == "kind"
    extra = client.post(f"/api/studies/{study}/jobs", headers=AUTH,
                        json={"kind": "analysis", "posthoc": "holm", "colour": "red"})
    assert extra.status_code == 422
    assert client.post("/api/studies/999/jobs", json={"kind": "analysis"},
                       headers=AUTH).status_code == 404
    assert client.get("/api/jobs/999", headers=AUTH).status_code == 404
    assert client.get("/api/jobs/999/result", headers=AUTH).status_code == 404
    assert client.get("/api/jobs/1").status_code == 401
    for wait in (-1, 61, "soon"):
        response = client.get("/api/jobs/1", params={"wait": wait}, headers=AUTH)
        assert response.status_code == 422, (wait, response.text)
        assert response.json()["errors"][0]["field"].endswith("wait"), response.text


def test_a_job_id_out_of_range_and_a_body_that_is_not_json_are_refused(client):
    """Found by schemathesis: an id past the database's integer range was a 500, and a body of
    bytes that are not UTF-8 an undocumented 400 (now documented, as on every other body)."""
    for path in ("/api/jobs/202141778736214889890167390208", "/api/jobs/0",
                 "/api/jobs/202141778736214889890167390208/result"):
        response = client.get(path, headers=AUTH)
        assert response.status_code == 422, (path, response.text)
        assert response.json()["errors"][0]["field"].endswith("job_id"), response.text
    study = new_participant(client, "vase_pilot")["study"]["id"]
    response = client.post(f"/api/studies/{study}/jobs", content=b"k\xff\xfe\x1f",
                           headers={**AUTH, "Content-Type": "application/json"})
    assert response.status_code == 400, response.text
    documented = client.get("/openapi.json").json()["paths"][
        "/api/studies/{study_id}/jobs"]["post"]["responses"]
    assert "400" in documented
