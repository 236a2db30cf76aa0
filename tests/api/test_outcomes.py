"""Every way a session ends, over the API: a declined consent, a screen-out after failed
attention checks, a time-out at the next request, and completion; each with its code, rejoining,
the kept recruitment parameters in the private export only, and the outcome columns."""

from __future__ import annotations

import copy
import io
from datetime import timedelta

import pandas as pd
import pytest
import yaml

from app.api import service
from app.study.protocol import PROTOCOL_DIR
from app.study.wording import PREFER_NOT_TO_SAY, ROBOT_EXPERIENCE
from tests.api.conftest import AUTH, make_bot, run_to_end
from tests.study.test_custom_questionnaires import EVERY_TYPE

YAML = {**AUTH, "Content-Type": "application/yaml"}
GOOD = {"comfort": 3, "effort": 2.5, "liked": ["Robot"], "hours": 10, "remarks": "Fine."}
DEMOGRAPHICS = {"age": 40, "gender": PREFER_NOT_TO_SAY, "robot_experience": ROBOT_EXPERIENCE[0]}


def _protocol(**changes) -> dict:
    data = yaml.safe_load((PROTOCOL_DIR / "vase_pilot.yaml").read_text())
    data["id"] = "outcomes_pilot"
    data["training"]["practice_queries"] = 1
    for condition in data["conditions"]:
        condition["budget"] = 3
    data["custom_questionnaires"] = [copy.deepcopy(EVERY_TYPE)]
    data["questionnaires"]["after_consent"] = ["demographics", "experience"]
    data["screening"] = {"screen_out_after": 1}
    data["recruitment"] = {"time_limit_minutes": 60}
    data["completion"] = {"code": "DONE", "no_consent": {"code": "NOCONSENT"},
                          "screened_out": {"code": "SCREENED"}, "timed_out": {"code": "LATE"}}
    data.update(changes)
    return data


def _study(client, **changes) -> dict:
    stored = client.post("/api/protocols", content=yaml.safe_dump(_protocol(**changes)),
                         headers=YAML)
    assert stored.status_code == 201, stored.text
    return client.post("/api/studies", json={"protocol": stored.json()["id"]},
                       headers=AUTH).json()


def _join(client, study: dict, pid: str, **params) -> str:
    response = client.get(f"/join/{study['code']}", params={"PROLIFIC_PID": pid, **params},
                          follow_redirects=False)
    assert response.status_code == 303, response.text
    return response.headers["location"].rsplit("/s/", 1)[1]


def _post(client, token: str, body: dict):
    step = client.get(f"/api/session/{token}/step").json()
    return client.post(f"/api/session/{token}/step/{step['step_id']}", json=body)


def _csv(client, study_id: int, name: str) -> pd.DataFrame:
    response = client.get(f"/api/studies/{study_id}/export/{name}.csv", headers=AUTH)
    assert response.status_code == 200, response.text
    return pd.read_csv(io.StringIO(response.text), keep_default_na=False)


def test_a_bad_custom_questionnaire_is_a_422_at_its_path(client):
    data = _protocol()
    data["custom_questionnaires"][0]["items"][2]["attention"] = "Sometimes"
    data["custom_questionnaires"][0]["items"][3].pop("options")
    data["questionnaires"]["closing"] = ["experiance"]
    response = client.post("/api/protocols", content=yaml.safe_dump(data), headers=YAML)
    assert response.status_code == 422, response.text
    locs = {tuple(e["loc"]) for e in response.json()["errors"]}
    assert {("body", "custom_questionnaires", 0, "items", 2, "attention"),
            ("body", "custom_questionnaires", 0, "items", 3, "options")} <= locs, locs
    data = _protocol()
    data["questionnaires"]["closing"] = ["experiance"]
    response = client.post("/api/protocols", content=yaml.safe_dump(data), headers=YAML)
    assert response.status_code == 422
    assert ("body", "questionnaires", "closing", 0) in {
        tuple(e["loc"]) for e in response.json()["errors"]}


def test_each_outcome_its_code_the_kept_parameters_and_the_exports(client, monkeypatch):
    study = _study(client)
    kept = {"STUDY_ID": "st1", "SESSION_ID": "se1"}
    # A decline: the done step with the NOCONSENT code; joining again, the same session.
    declined = _join(client, study, "p_declines", **kept)
    done = _post(client, declined, {"decline": True}).json()
    assert (done["kind"], done["outcome"], done["completion_code"]) == (
        "done", "no_consent", "NOCONSENT")
    assert done["message"]
    assert _join(client, study, "p_declines") == declined
    # A screen-out: a wrong answer is a 422 naming the item, then a failed check ends it.
    screened = _join(client, study, "p_screened", STUDY_ID="st1", SESSION_ID="se2")
    assert _post(client, screened, {"ack": True}).status_code == 200
    assert _post(client, screened, {"answers": DEMOGRAPHICS}).status_code == 200
    wrong = _post(client, screened, {"answers": {**GOOD, "check_1": "Sometimes"}})
    assert wrong.status_code == 422 and "answers.check_1" in wrong.text
    done = _post(client, screened, {"answers": {**GOOD, "check_1": "Always"}}).json()
    assert (done["outcome"], done["completion_code"]) == ("screened_out", "SCREENED")
    # A time-out: past the limit, the next request ends the session (its data kept).
    late = _join(client, study, "p_late", **kept)
    assert _post(client, late, {"ack": True}).status_code == 200
    real_now = service.now
    monkeypatch.setattr(service, "now", lambda: real_now() + timedelta(minutes=55))
    short = client.get(f"/api/session/{late}/step").json()
    assert short["kind"] == "questionnaire" and 0 < short["time_left_seconds"] <= 5 * 60
    monkeypatch.setattr(service, "now", lambda: real_now() + timedelta(minutes=61))
    done = client.get(f"/api/session/{late}/step").json()
    assert (done["kind"], done["outcome"], done["completion_code"]) == (
        "done", "timed_out", "LATE")
    monkeypatch.setattr(service, "now", real_now)
    # Completion: the bot answers every attention check as asked.
    finished = _join(client, study, "p_finishes", **kept)
    bot = make_bot("vase_pilot", seed=2)
    steps = run_to_end(client, finished, bot, until=lambda s: s["kind"] == "questionnaire"
                       and s["questionnaire"]["id"] == "experience")
    assert steps
    _post(client, finished, {"answers": {**GOOD, "check_1": "Rarely"}})
    run_to_end(client, finished, bot)
    done = client.get(f"/api/session/{finished}/step").json()
    assert (done["outcome"], done["completion_code"]) == ("completed", "DONE")

    participants = _csv(client, study["id"], "participants").set_index("participant")
    private = _csv(client, study["id"], "participants_private").set_index("external_id")
    outcomes = dict(zip(private.index, private["outcome"], strict=True))
    assert outcomes == {"p_declines": "no_consent", "p_screened": "screened_out",
                        "p_late": "timed_out", "p_finishes": "completed"}
    assert set(participants["outcome"]) == set(outcomes.values())
    assert dict(zip(private.index, private["completion_code"], strict=True)) == {
        "p_declines": "NOCONSENT", "p_screened": "SCREENED", "p_late": "LATE",
        "p_finishes": "DONE"}
    assert private.loc["p_screened", "SESSION_ID"] == "se2"
    assert private.loc["p_declines", "STUDY_ID"] == "st1"
    assert "SESSION_ID" not in participants.columns
    assert private.loc["p_screened", "participant"] in participants.index
    failures = participants.set_index("outcome")["attention_failures"]
    assert failures["screened_out"] == 1 and failures["completed"] == 0
    # The decline kept nothing but its step; the screened-out answers are kept and marked.
    answers = _csv(client, study["id"], "questionnaires")
    by = answers.set_index("participant")
    declined_id = private.loc["p_declines", "participant"]
    assert declined_id not in by.index
    check = answers[(answers["item"] == "check_1")].set_index("participant")
    assert check.loc[private.loc["p_screened", "participant"], "attention_failed"] == "True"
    assert check.loc[private.loc["p_screened", "participant"], "text"] == "Always"
    liked = answers[answers["item"] == "liked"].iloc[0]
    assert liked["text"] == '["Robot"]' and liked["questionnaire"] == "experience"


@pytest.mark.parametrize("body", [{"decline": "yes"}, {"decline": True, "ack": True}])
def test_a_malformed_decline_is_refused(client, body):
    study = _study(client)
    token = _join(client, study, "p_odd")
    assert _post(client, token, body).status_code == 422
    assert client.get(f"/api/session/{token}/step").json()["kind"] == "consent"


def test_the_report_opens_with_the_participants_and_every_export_says_where_it_came_from(
        client):
    study = _study(client, recruitment={})
    _post(client, _join(client, study, "p_no"), {"decline": True})
    ages = {"p_a": 30, "p_b": 50}
    for pid, age in ages.items():
        token = _join(client, study, pid)
        _post(client, token, {"ack": True})
        _post(client, token, {"answers": {**DEMOGRAPHICS, "age": age,
                                          "gender": "Woman" if pid == "p_a" else "Man"}})
    analysis = client.get(f"/api/studies/{study['id']}/analysis", headers=AUTH)
    assert analysis.status_code == 200, analysis.text
    table = analysis.json()["analysis"]["participants"]
    assert table["flow"] == {"joined": 3, "no_consent": 1, "screened_out": 0, "timed_out": 0,
                             "running": 2, "completed": 0}
    assert table["age"]["mean"] == 40 and table["age"]["min"] == 30 and table["age"]["max"] == 50
    assert table["age"]["sd"] == pytest.approx(14.142, abs=1e-3)
    assert {r["answer"]: r["share"] for r in table["gender"]} == {"Woman": 0.5, "Man": 0.5}
    assert table["robot_experience"] == [{"answer": ROBOT_EXPERIENCE[0], "n": 2, "share": 1.0}]
    provenance = analysis.json()["analysis"]["provenance"]
    assert isinstance(provenance["seed"], int) and provenance["protocol_version"] is not None
    assert provenance["package_version"] and provenance["exported_at"]
    page = client.get(f"/api/studies/{study['id']}/report.html", headers=AUTH).text
    assert page.index("Participants") < page.index("Method")
    assert "declined consent" in page and "afs-study" in page
    codebook = client.get(f"/api/studies/{study['id']}/export/codebook.md", headers=AUTH).text
    assert "study seed" in codebook.splitlines()[2]
    assert "possibly identifying" in codebook and "attention check, expected answer Rarely" in \
        codebook
