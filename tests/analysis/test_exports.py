"""Every export of a simulated study loads with pandas and holds one row per observation."""

from __future__ import annotations

import io
import json

import numpy as np
import pandas as pd
import pytest

from app.analysis.exports import EXPORT_NAMES
from app.study.protocol import load_protocol
from tests.analysis.conftest import N_COMPLETE, PROTOCOL
from tests.api.conftest import AUTH

PROTOCOL_ = load_protocol(PROTOCOL)


def _read(export_dir, name: str) -> pd.DataFrame:
    return pd.read_csv(export_dir / f"{name}.csv")


def _scores_expected(sim) -> int:
    """Rows the score table should have: one per score a questionnaire page gives, the trust
    change per condition with both trust ratings, and four H1 measures per condition result."""
    per_page = {"nasa_tlx": 1, "rosas": 3, "nasa_tlx_weights": 0, "demographics": 0}
    n = 0
    for a in sim.answered("questionnaire"):
        q = a["step"]["questionnaire"]
        numeric = [i for i in q["items"] if i["type"] not in ("choice", "multi", "text")]
        n += per_page.get(q["id"], len(numeric))  # choices and texts are not scored
    for p in sim.participants:
        trust = {(a["step"]["condition"], a["step"]["progress"]["done"]) for a in p["answered"]
                 if a["step"]["kind"] == "questionnaire"
                 and a["step"]["questionnaire"]["id"] == "trust"}
        by_condition: dict[str, int] = {}
        for condition, _ in trust:
            by_condition[condition] = by_condition.get(condition, 0) + 1
        n += sum(1 for count in by_condition.values() if count == 2)
    return n + 4 * _completed_conditions(sim)


def _completed_conditions(sim) -> int:
    return sum(len(p["condition_order"]) if p["complete"] else 1 for p in sim.participants)


def test_every_export_has_one_row_per_observation(simulated_study, export_dir):
    sim = simulated_study
    n_participants = len(sim.participants)
    tables = {name: _read(export_dir, name) for name in EXPORT_NAMES}
    assert len(tables["participants"]) == n_participants
    assert tables["participants"]["completed"].sum() == N_COMPLETE
    assert (tables["participants"]["language"] == "en").all()
    assert len(tables["wide"]) == n_participants
    assert tables["wide"]["participant"].is_unique
    assert len(tables["steps"]) == len(sim.answered())
    assert len(tables["responses"]) == len(sim.answered("query"))
    # One row per item answered (an optional item left out has none).
    n_items = sum(len(a["body"]["answers"]) for a in sim.answered("questionnaire"))
    assert len(tables["questionnaires"]) == n_items
    assert len(tables["preference_models"]) == n_participants * len(PROTOCOL_.formats)
    assert len(tables["condition_results"]) == _completed_conditions(sim)
    rounds = {(p["id"], a["step"]["condition"], a["step"]["query"]["iteration"])
              for p in sim.participants for a in p["answered"]
              if a["step"]["kind"] == "query" and a["step"]["phase"] == "condition"}
    assert len(tables["iterations"]) == len(rounds)
    assert len(tables["scores"]) == _scores_expected(sim)
    # Every observation belongs to a participant of the study (by id, never by token).
    ids = set(tables["participants"]["participant"])
    for name, frame in tables.items():
        if "participant" in frame:
            assert set(frame["participant"]) <= ids, name
        text = (export_dir / f"{name}.csv").read_text()
        assert not any(p["token"] in text for p in sim.participants), name


def test_the_long_table_holds_every_answer_as_posted(simulated_study, export_dir):
    long = _read(export_dir, "questionnaires")
    got = {(r.participant, r.step_id, r.item): r.value for r in long.itertuples()}
    texts = {(r.participant, r.step_id, r.item): r.text for r in long.itertuples()}
    for p in simulated_study.participants:
        for a in p["answered"]:
            if a["step"]["kind"] == "questionnaire":
                for item, value in a["body"]["answers"].items():
                    key = (p["id"], a["step"]["step_id"], item)
                    if isinstance(value, str):  # a choice: its text, and its option number
                        options = next(i["options"] for i in a["step"]["questionnaire"][
                            "items"] if i["id"] == item)
                        assert texts[key] == value and got[key] == options.index(value) + 1
                    else:
                        assert got[key] == value
    # the columns the paper's analysis needs, typed as pandas reads them
    assert {"participant", "condition", "order_position", "instrument", "item", "value",
            "measure"} <= set(long.columns)
    assert long["value"].dtype == float
    closing = long[long["instrument"] == "closing"]
    rated = closing[closing["item"].str.endswith(("_speed", "_safety"))]
    assert (rated["condition"] == rated["item"].str.rsplit("_", n=1).str[0]).all()


def test_the_per_query_log_has_response_times(simulated_study, export_dir):
    responses = _read(export_dir, "responses")
    assert responses["server_response_time_s"].notna().all()
    assert (responses["server_response_time_s"] >= 0).all()
    assert set(responses["phase"]) == {"training", "condition"}
    learning = responses[responses["phase"] == "condition"]
    assert learning["iteration"].notna().all()


def test_condition_results_are_the_h1_measure(export_dir):
    results = _read(export_dir, "condition_results")
    assert np.allclose(results["nse_penalty"], 5 * results["mild_nse"]
                       + 10 * results["severe_nse"])
    assert set(results["condition"]) == set(PROTOCOL_.condition_names)


def test_the_wide_table_agrees_with_the_long_one(simulated_study, export_dir):
    wide = _read(export_dir, "wide").set_index("participant")
    long = _read(export_dir, "questionnaires")
    results = _read(export_dir, "condition_results")
    for c in PROTOCOL_.condition_names:
        for measure, column in (("nasa_tlx", f"{c}_nasa_tlx"),
                                ("rosas_competence", f"{c}_rosas_competence")):
            rows = long[(long["measure"] == measure) & (long["condition"] == c)]
            expected = rows.groupby("participant")["value"].mean()
            assert np.allclose(wide.loc[expected.index, column], expected)
        trust = long[(long["measure"] == "trust") & (long["condition"] == c)]
        after = trust[trust["timing"] == "after"].set_index("participant")["value"]
        assert np.allclose(wide.loc[after.index, f"{c}_trust_after"], after)
        h1 = results[results["condition"] == c].set_index("participant")["nse_penalty"]
        assert np.allclose(wide.loc[h1.index, f"{c}_nse_penalty"], h1)
    partial = next(p for p in simulated_study.participants if not p["complete"])
    second = partial["condition_order"][1]
    assert pd.isna(wide.loc[partial["id"], f"{second}_nasa_tlx"])
    for f in PROTOCOL_.formats:
        assert wide[f"train_{f}_answered"].eq(PROTOCOL_.training.practice_queries).all()
        assert wide[f"pref_{f}_psi"].between(0, 1).all()
    # Demographics after consent and the closing attention check: one column per item, a
    # number as the number and a choice as its option's text; free text left out.
    typed = long[long["instrument"].isin(["demographics", "attention"])]
    assert set(typed["item"]) >= {"age", "gender", "robot_experience", "check_1"}
    for r in typed.to_dict("records"):
        column = (f"demographics_{r['item']}" if r["instrument"] == "demographics"
                  else f"closing_attention_{r['item']}")
        if r["item"] == "gender_self":
            assert column not in wide.columns
        else:
            assert wide.loc[r["participant"], column] == (r["value"] if r["item"] == "age"
                                                          else r["text"])


def test_the_codebook_documents_every_column_and_code(export_dir):
    codebook = pd.read_csv(export_dir / "codebook.csv", keep_default_na=False)
    documented = {(t, c) for t, c in zip(codebook["table"], codebook["column"], strict=True)}
    for name in EXPORT_NAMES:
        for column in _read(export_dir, name).columns:
            assert (name, column) in documented, f"{name}.{column} is not in the codebook"
    codes = codebook[codebook["code"] != ""]
    long = _read(export_dir, "questionnaires")
    for column in ("phase", "condition", "format", "timing", "instrument", "item", "measure"):
        known = set(codes[(codes["table"] == "questionnaires")
                          & (codes["column"] == column)]["code"])
        assert set(long[column].dropna().astype(str)) <= known, column
    scores = _read(export_dir, "scores")
    known = set(codes[(codes["table"] == "scores") & (codes["column"] == "measure")]["code"])
    assert set(scores["measure"]) <= known
    markdown = (export_dir / "codebook.md").read_text()
    assert "## wide.csv" in markdown and "`afs_rosas_competence`" in markdown
    assert "Questionnaire items" in markdown and "reliable" in markdown


def test_the_api_serves_the_same_exports(simulated_study, export_dir):
    client, study_id = simulated_study.client, simulated_study.study_id
    for name in EXPORT_NAMES:
        response = client.get(f"/api/studies/{study_id}/export/{name}.csv", headers=AUTH)
        assert response.status_code == 200, name
        assert response.headers["content-type"].startswith("text/csv")
        assert response.text == (export_dir / f"{name}.csv").read_text(), name
    markdown = client.get(f"/api/studies/{study_id}/export/codebook.md", headers=AUTH)
    served, written = (text.splitlines() for text in (markdown.text,
                                                      (export_dir / "codebook.md").read_text()))
    assert "exported" in served[2] and "exported" in written[2]  # the provenance line
    assert served[:2] + served[3:] == written[:2] + written[3:]  # the same but its time
    archive = client.get(f"/api/studies/{study_id}/exports.zip", headers=AUTH)
    import zipfile

    with zipfile.ZipFile(io.BytesIO(archive.content)) as z:
        names = set(z.namelist())
        served = json.loads(z.read(f"study{study_id}/provenance.json"))
    assert {f"study{study_id}/{n}.csv" for n in EXPORT_NAMES} <= names
    written = json.loads((export_dir / "provenance.json").read_text())  # afs-study export
    assert {**written, "exported_at": None} == {**served, "exported_at": None}


@pytest.mark.parametrize("name", ["nope", "participants_tokens"])
def test_an_unknown_export_is_404(simulated_study, name):
    response = simulated_study.client.get(
        f"/api/studies/{simulated_study.study_id}/export/{name}.csv", headers=AUTH)
    assert response.status_code == 404
