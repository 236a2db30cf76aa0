"""The API's documented contract cannot drift: ``/openapi.json`` equals the committed snapshot.

A deliberate change of the contract updates the snapshot:
``AFS_UPDATE_OPENAPI=1 .venv/bin/pytest tests/api/test_openapi.py`` writes it and fails (so that
a run with the variable set never passes by rewriting what it checks); review its diff, then run
the test again without the variable.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from app.study.stages import STEP_KINDS
from tests.api.conftest import AUTH

SNAPSHOT = Path(__file__).with_name("openapi.json")


def test_openapi_matches_the_committed_snapshot(client):
    schema = client.get("/openapi.json").json()
    if os.environ.get("AFS_UPDATE_OPENAPI"):
        old = SNAPSHOT.read_text() if SNAPSHOT.exists() else ""
        new = json.dumps(schema, indent=1, sort_keys=True) + "\n"
        SNAPSHOT.write_text(new)
        pytest.fail(f"AFS_UPDATE_OPENAPI is set: {SNAPSHOT} was rewritten "
                    f"({'changed' if new != old else 'unchanged'}); review its diff and run "
                    "the test again without the variable", pytrace=False)
    assert schema == json.loads(SNAPSHOT.read_text()), (
        "the API's contract changed; if that is meant, update the snapshot (see this module)")


def test_the_step_contract_is_documented_whole(client):
    schema = client.get("/openapi.json").json()
    components = schema["components"]["schemas"]
    step = schema["paths"]["/api/session/{token}/step"]["get"]["responses"]["200"]
    mapping = step["content"]["application/json"]["schema"]["discriminator"]["mapping"]
    assert sorted(mapping) == sorted(STEP_KINDS)
    body = schema["paths"]["/api/session/{token}/step/{step_id}"]["post"]["requestBody"]
    answers = {ref["$ref"].rsplit("/", 1)[1]
               for ref in body["content"]["application/json"]["schema"]["oneOf"]}
    assert {"Ack", "QuestionnaireAnswers", "Skip", "ApprovalBody", "RankingBody"} <= answers
    assert answers <= set(components)
    assert "outcomes" in components["QueryView"]["properties"]
    for path in schema["paths"].values():  # every route documents its errors with one body
        for operation in path.values():
            for code, response in operation["responses"].items():
                if code.startswith(("4", "5")):
                    assert response["content"]["application/json"]["schema"] == {
                        "$ref": "#/components/schemas/ErrorBody"}, (code, operation)


def test_files_are_documented_with_their_media_types(client):
    paths = client.get("/openapi.json").json()["paths"]
    content = paths["/api/studies/{study_id}/export/{table}.csv"]["get"]["responses"]["200"][
        "content"]
    assert list(content) == ["text/csv"]
    assert list(paths["/api/studies/{study_id}/exports.zip"]["get"]["responses"]["200"][
        "content"]) == ["application/zip"]
    response = client.get("/api/studies/1/export/nothing.csv", headers=AUTH)
    assert response.status_code == 404 and response.json()["detail"]
