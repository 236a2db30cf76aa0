"""A protocol's own items in the wide export and its codebook, the provenance every single
download carries, and kept join-link parameters that would clash with a column (a 422)."""

from __future__ import annotations

import copy
import hashlib
import io
import json
import zipfile

import pandas as pd
import pytest
import yaml

from app.analysis.codebook import columns
from app.analysis.private import PRIVATE_COLUMNS
from app.analysis.wide_names import wide_columns
from app.study.protocol import protocol_from_dict
from app.study.protocol.checks import PARTICIPANT_COLUMNS
from tests.api.conftest import AUTH, client_with, make_bot, run_to_end
from tests.api.test_outcomes import DEMOGRAPHICS, GOOD, YAML, _csv, _join, _post, _protocol

#: The multi answered out of the options' order: the wide column lists them in that order.
ANSWERS = {**GOOD, "check_1": "Rarely", "liked": ["Robot", "Clips"]}


def _study_of(client, data: dict) -> dict:
    stored = client.post("/api/protocols", content=yaml.safe_dump(data), headers=YAML)
    assert stored.status_code == 201, stored.text
    study = client.post("/api/studies", json={"protocol": stored.json()["id"]}, headers=AUTH)
    assert study.status_code == 201, study.text
    return {**study.json(), "protocol_id": stored.json()["id"]}


def _wide_study(client) -> dict:
    """After consent demographics and every item type; the same page after each condition."""
    data = _protocol(screening={})
    data["questionnaires"]["after_condition"] = ["experience"]
    return _study_of(client, data)


def test_every_typed_item_is_a_wide_column_with_its_codebook_entry(client):
    study = _wide_study(client)
    pids = {}
    # One answers the first page and stops; one ticks nothing; one finishes the session.
    for pid, answers in (("p_some", ANSWERS), ("p_none", {**ANSWERS, "liked": []})):
        token = _join(client, study, pid)
        assert _post(client, token, {"ack": True}).status_code == 200
        assert _post(client, token, {"answers": {**DEMOGRAPHICS, "age": 33}}).status_code == 200
        assert _post(client, token, {"answers": answers}).status_code == 200
        pids[pid] = token
    finished = _join(client, study, "p_all")
    assert _post(client, finished, {"ack": True}).status_code == 200
    assert _post(client, finished, {"answers": DEMOGRAPHICS}).status_code == 200
    assert _post(client, finished, {"answers": {**ANSWERS, "hours": 7}}).status_code == 200
    run_to_end(client, finished, make_bot("vase_pilot", seed=3))
    assert client.get(f"/api/session/{finished}/step").json()["outcome"] == "completed"

    private = _csv(client, study["id"], "participants_private").set_index("external_id")
    ids = private["participant"].to_dict()
    response = client.get(f"/api/studies/{study['id']}/export/wide.csv", headers=AUTH)
    wide = pd.read_csv(io.StringIO(response.text)).set_index("participant")
    some, none, done = (wide.loc[ids[p]] for p in ("p_some", "p_none", "p_all"))
    assert done["outcome"] == "completed" and pd.isna(some["outcome"])
    # After consent: <questionnaire>_<item>; numbers as numbers, a choice as its text.
    assert some["demographics_age"] == 33 and done["demographics_age"] == DEMOGRAPHICS["age"]
    assert some["demographics_gender"] == DEMOGRAPHICS["gender"]
    assert some["demographics_robot_experience"] == DEMOGRAPHICS["robot_experience"]
    assert (some["experience_comfort"], some["experience_effort"]) == (3, 2.5)
    assert some["experience_check_1"] == "Rarely" and done["experience_hours"] == 7
    # A multi: the options ticked in the options' order, and one 0/1 column per option.
    assert some["experience_liked"] == "Clips;Robot"
    assert [some[f"experience_liked_{k}"] for k in (1, 2, 3)] == [1, 0, 1]
    assert pd.isna(none["experience_liked"])  # none ticked: an empty cell ...
    assert [none[f"experience_liked_{k}"] for k in (1, 2, 3)] == [0, 0, 0]  # ... told apart
    # Free text stays in the long table: it is not a variable, and it may identify.
    assert not {"experience_remarks", "demographics_gender_self"} & set(wide.columns)
    # Not in the old, wrong place (a page after consent is not a closing questionnaire).
    assert not [c for c in wide.columns if c.startswith("closing_experience")]
    # After each condition: <condition>_<questionnaire>_<item>, for the one who got there.
    conditions = [c["name"] for c in _protocol()["conditions"]]
    for c in conditions:
        assert pd.isna(some[f"{c}_experience_check_1"])
        assert isinstance(done[f"{c}_experience_check_1"], str)
        assert done[f"{c}_experience_comfort"] in range(1, 6)
        ticked = [done[f"{c}_experience_liked_{k}"] for k in (1, 2, 3)]
        assert set(ticked) <= {0, 1}
        options = ["Clips", "Questions", "Robot"]
        joined = done[f"{c}_experience_liked"]
        assert (joined if isinstance(joined, str) else "") == ";".join(
            o for o, t in zip(options, ticked, strict=True) if t)
    # Every column is in the codebook, with its type; the wide table's header is its order.
    codebook = _csv(client, study["id"], "codebook")
    documented = codebook[(codebook["table"] == "wide") & (codebook["code"] == "")]
    assert list(documented["column"]) == list(response.text.splitlines()[0].split(","))
    types = documented.set_index("column")["type"]
    assert types["demographics_age"] == "integer" and types["experience_effort"] == "number"
    assert types["experience_check_1"] == "string" and types["experience_liked"] == "string"
    assert types["experience_liked_2"] == "integer"
    about = documented.set_index("column")["description"]
    assert "attention check, expected answer Rarely" in about["experience_check_1"]
    assert "Never; Rarely; Often; Always" in about["experience_check_1"]
    assert "'Questions'" in about["experience_liked_2"]
    assert f"{conditions[0]}, after" in about[f"{conditions[0]}_experience_hours"]


def test_a_multi_option_with_a_semicolon_is_a_422_at_the_option(client):
    data = _protocol()
    data["custom_questionnaires"][0]["items"][3]["options"][1] = "Questions; answers"
    response = client.post("/api/protocols", content=yaml.safe_dump(data), headers=YAML)
    assert response.status_code == 422, response.text
    errors = {tuple(e["loc"]): e["msg"] for e in response.json()["errors"]}
    assert "';'" in errors[("body", "custom_questionnaires", 0, "items", 3, "options", 1)]


def test_each_single_download_says_where_it_came_from(client):
    study = _study_of(client, _protocol())
    _post(client, _join(client, study, "p_one"), {"ack": True})
    archive = client.get(f"/api/studies/{study['id']}/exports.zip", headers=AUTH)
    with zipfile.ZipFile(io.BytesIO(archive.content)) as z:
        in_zip = json.loads(z.read(f"study{study['id']}/provenance.json"))
    document = client.get(f"/api/protocols/{study['protocol_id']}", headers=AUTH).json()
    frozen = json.dumps(document["protocol"], sort_keys=True, separators=(",", ":"))
    assert in_zip["protocol_sha256"] == hashlib.sha256(frozen.encode()).hexdigest()
    expected = {k: v for k, v in in_zip.items() if k != "exported_at"}
    assert expected["study"] == study["id"] and expected["package_version"]
    for name in ("participants.csv", "wide.csv", "participants_private.csv", "codebook.md"):
        response = client.get(f"/api/studies/{study['id']}/export/{name}", headers=AUTH)
        assert response.status_code == 200, response.text
        header = json.loads(response.headers["X-AFS-Provenance"])
        assert header.pop("exported_at")  # each download has its own time
        assert header == expected
    # The file itself is plain CSV: its first line is the header row.
    wide = client.get(f"/api/studies/{study['id']}/export/participants.csv", headers=AUTH)
    assert wide.text.splitlines()[0].startswith("participant,label,status")
    assert json.loads(archive.headers["X-AFS-Provenance"])["protocol_sha256"] == \
        hashlib.sha256(frozen.encode()).hexdigest()
    # Another protocol, another hash.
    other = copy.deepcopy(_protocol())
    other["title"] = "Another title"
    other["id"] = "outcomes_other"
    second = _study_of(client, other)
    response = client.get(f"/api/studies/{second['id']}/export/steps.csv", headers=AUTH)
    assert json.loads(response.headers["X-AFS-Provenance"])["protocol_sha256"] != \
        hashlib.sha256(frozen.encode()).hexdigest()


@pytest.mark.parametrize(("kept", "index", "words"), [
    (["STUDY_ID", "study_id"], 1, ("listed already as keep_parameters.0",)),
    (["SESSION_ID", "outcome"], 1, ("'outcome'", "participants")),
    (["Language"], 0, ("'Language'", "column")),
    (["participant", "STUDY_ID"], 0, ("'participant'",)),
    (["completion_code"], 0, ("'completion_code'",)),
    (["prolific_pid"], 0, ("id_parameter", "external_id")),
])
def test_a_kept_parameter_that_clashes_with_a_column_is_a_422_at_it(client, kept, index, words):
    data = _protocol(recruitment={"keep_parameters": kept})
    response = client.post("/api/protocols", content=yaml.safe_dump(data), headers=YAML)
    assert response.status_code == 422, response.text
    errors = {tuple(e["loc"]): e["msg"] for e in response.json()["errors"]}
    message = errors[("body", "recruitment", "keep_parameters", index)]
    assert all(w in message for w in words), message
    assert len(errors) == 1, errors


def test_the_reserved_names_are_the_participant_columns():
    """The protocol check's list is the export's columns (the check cannot import them)."""
    assert set(PARTICIPANT_COLUMNS) == set(columns("participants")) | set(PRIVATE_COLUMNS)


def _with(*questionnaires: dict, after_consent: tuple[str, ...] = (), **slots) -> dict:
    """The outcomes protocol with more questionnaires of its own, asked after consent (and in
    ``slots``, e.g. ``after_condition=[...]``)."""
    data = _protocol()
    data["custom_questionnaires"] += list(questionnaires)
    data["questionnaires"]["after_consent"] += list(after_consent)
    data["questionnaires"].update(slots)
    return data


def _q(qid: str, *items: dict) -> dict:
    return {"id": qid, "title": f"About {qid}", "items": list(items)}


def _number(iid: str) -> dict:
    return {"id": iid, "type": "number", "text": f"How many {iid}?"}


def _liked_1_first(data: dict) -> dict:
    data["custom_questionnaires"][0]["items"].insert(0, _number("liked_1"))
    return data


#: (protocol, the item's path under custom_questionnaires, words of the message, the column)
CLASHES = [
    # An item named like a multi's 0/1 column: the multi (later in the table) is at fault.
    (_liked_1_first(_protocol()), (0, "items", 4, "id"),
     ("'experience' item 'liked'", "'experience' item 'liked_1'"), "experience_liked_1"),
    # The same, around each condition: one message, not one per condition.
    (_liked_1_first(_protocol(questionnaires={"after_condition": ["experience"]})),
     (0, "items", 4, "id"), ("item 'liked'", "item 'liked_1'", "after"), "ri_experience_liked_1"),
    # Questionnaire and item ids that join to one name.
    (_with(_q("a_b", _number("c")), _q("a", _number("b_c")), after_consent=("a_b", "a")),
     (2, "items", 0, "id"), ("'a' item 'b_c'", "'a_b' item 'c'"), "a_b_c"),
    # An item and a shipped questionnaire's item.
    (_with(_q("demographics_robot", _number("experience")),
           after_consent=("demographics_robot",)), (1, "items", 0, "id"),
     ("'demographics_robot' item 'experience'", "'demographics' item 'robot_experience'"),
     "demographics_robot_experience"),
    # Items and the columns the wide export always has: the participant's, a condition's, a
    # format's practice, a condition's score.
    (_with(_q("is", _number("test")), after_consent=("is",)), (1, "items", 0, "id"),
     ("'is' item 'test'", "own column", "test participant"), "is_test"),
    (_with(_q("afs", _number("position")), after_consent=("afs",)), (1, "items", 0, "id"),
     ("'afs' item 'position'", "own column", "position of afs"), "afs_position"),
    (_with(_q("train", _number("dam_answered")), after_consent=("train",)),
     (1, "items", 0, "id"), ("'train' item 'dam_answered'", "practice queries"),
     "train_dam_answered"),
    (_with(_q("pilot", _number("critical_states")),
           after_condition=["alignment", "pilot_assessment", "pilot"]), (1, "items", 0, "id"),
     ("'pilot' item 'critical_states'", "own column", "ri, after"), "ri_pilot_critical_states"),
]


@pytest.mark.parametrize(("data", "path", "words", "column"), CLASHES)
def test_two_wide_columns_of_one_name_are_a_422_at_the_item(client, data, path, words, column):
    body = yaml.safe_dump(data, sort_keys=False)
    response = client.post("/api/protocols/check", content=body, headers=YAML)
    assert response.status_code == 422, response.text
    errors = response.json()["errors"]
    assert [tuple(e["loc"]) for e in errors] == [("body", "custom_questionnaires", *path)], errors
    message = errors[0]["msg"]
    assert all(w in message for w in (*words, f"column {column!r}")), message
    # The editor can mark the line where the item's id is written.
    lines = body.splitlines()
    assert errors[0]["line"] is not None and "id:" in lines[errors[0]["line"] - 1], errors
    # Storing it is refused alike.
    stored = client.post("/api/protocols", content=body, headers=YAML)
    assert stored.status_code == 422 and stored.json()["errors"] == errors


def test_a_protocol_file_whose_columns_clash_is_listed_broken_and_makes_no_study(
        database_url, tmp_path):
    data = {**CLASHES[2][0], "id": "clash"}
    folder = tmp_path / "protocols"
    folder.mkdir()
    (folder / "clash.yaml").write_text(yaml.safe_dump(data))
    with client_with(database_url, protocol_dir=folder) as client:
        listed = {p["id"]: p for p in client.get("/api/protocols", headers=AUTH).json()}
        assert "'a_b_c'" in listed["clash"]["error"], listed["clash"]
        response = client.post("/api/studies", json={"protocol": "clash"}, headers=AUTH)
        assert response.status_code == 422, response.text
        errors = {tuple(e["loc"]): e["msg"] for e in response.json()["errors"]}
        assert "'a_b_c'" in errors[("body", "protocol", "custom_questionnaires", 2, "items", 0,
                                    "id")], errors


def test_ids_that_make_no_second_column_are_accepted(client):
    # Free text has no wide column, so a text item may be named like a multi's option column;
    # the same questionnaire in several slots gets a column per slot.
    data = _protocol(questionnaires={"after_consent": ["experience"],
                                     "after_condition": ["experience"]})
    data["custom_questionnaires"][0]["items"].append(
        {"id": "liked_1", "type": "text", "text": "Why?", "required": False})
    response = client.post("/api/protocols/check", content=yaml.safe_dump(data), headers=YAML)
    assert response.status_code == 200, response.text
    assert client.post("/api/protocols/check", content=yaml.safe_dump(_protocol()),
                       headers=YAML).status_code == 200


def test_every_item_type_in_every_slot_gives_a_wide_table_of_unique_names(client):
    data = _protocol(screening={})  # the bot may miss the attention check
    data["questionnaires"] = {"after_consent": ["demographics", "experience"],
                              "before_condition": ["experience"],
                              "after_condition": ["alignment", "pilot_assessment", "experience"],
                              "closing": ["closing", "experience"]}
    data["training"]["after_format"] = ["format_ratings", "experience"]
    study = _study_of(client, data)
    token = _join(client, study, "p_all")
    run_to_end(client, token, make_bot("vase_pilot", seed=5))
    assert client.get(f"/api/session/{token}/step").json()["outcome"] == "completed"
    response = client.get(f"/api/studies/{study['id']}/export/wide.csv", headers=AUTH)
    header = response.text.splitlines()[0].split(",")
    assert len(header) == len(set(header)), sorted(c for c in header if header.count(c) > 1)
    # Every answer is in a column the protocol declares (none appended beside them).
    assert header == [c for c, _, _ in wide_columns(protocol_from_dict(data))]
    row = pd.read_csv(io.StringIO(response.text)).iloc[0]
    # Each slot's columns are there, each holding this participant's answer (around a
    # condition with the timing, as the questionnaire is asked both before and after).
    conditions = [c["name"] for c in data["conditions"]]
    slots = [("experience", ""), ("closing_experience", ""),
             *((f"train_{f}_experience", "") for f in data["formats"]),
             *((f"{c}_experience", t) for c in conditions for t in ("_before", "_after"))]
    for prefix, timing in slots:
        for item in ("comfort", "effort", "check_1", "hours"):
            assert not pd.isna(row[f"{prefix}_{item}{timing}"]), (prefix, item, timing)
        ticks = [row[f"{prefix}_liked{timing}_{k}"] for k in (1, 2, 3)]
        assert set(ticks) <= {0, 1}, (prefix, timing, ticks)
        assert f"{prefix}_remarks{timing}" not in header
    assert header.count("demographics_age") == 1 and not pd.isna(row["demographics_age"])
