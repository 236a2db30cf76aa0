"""Withdrawn and test participants: every export says who they are, and both are left out of
the exports and the analysis unless asked for.

The simulated study's database is copied and, in the copy, one participant who completed the
session is withdrawn and another is flagged as a test participant.
"""

from __future__ import annotations

import io
import json
import sqlite3
from pathlib import Path

import pandas as pd
import pytest
from sqlalchemy import update

from app.analysis.exports import EXPORT_NAMES, StudyExport, export_csv
from app.analysis.pipeline import analyze_csv, analyze_study
from app.cli import main
from app.db.engine import make_engine, session_factory
from app.db.models import Participant
from tests.analysis.conftest import N_COMPLETE

PARTICIPANT_TABLES = [n for n in EXPORT_NAMES if n != "codebook"]


@pytest.fixture(scope="module")
def flagged(simulated_study, tmp_path_factory):
    """(database URL, study id, withdrawn id, test id, the other ids)."""
    source = Path(simulated_study.database_url.removeprefix("sqlite:///"))
    copy = tmp_path_factory.mktemp("flagged") / "study.db"
    with sqlite3.connect(source) as src, sqlite3.connect(copy) as dst:
        src.backup(dst)  # a consistent copy while the server's engine holds the file
    complete = [p["id"] for p in simulated_study.participants if p["complete"]]
    withdrawn, test = complete[0], complete[1]
    url = f"sqlite:///{copy}"
    engine = make_engine(url)
    with session_factory(engine)() as session:
        session.execute(update(Participant).where(Participant.id == withdrawn)
                        .values(status="withdrawn"))
        session.execute(update(Participant).where(Participant.id == test).values(is_test=True))
        session.commit()
    engine.dispose()
    others = [p["id"] for p in simulated_study.participants if p["id"] not in (withdrawn, test)]
    return url, simulated_study.study_id, withdrawn, test, others


def _export(flagged, **options) -> dict[str, pd.DataFrame]:
    url, study_id, *_ = flagged
    engine = make_engine(url)
    with session_factory(engine)() as session:
        tables = {name: pd.read_csv(io.StringIO(export_csv(session, study_id, name, **options)))
                  for name in PARTICIPANT_TABLES}
    engine.dispose()
    return tables


def test_every_export_has_the_status_and_test_columns(export_dir):
    for name in PARTICIPANT_TABLES:
        frame = pd.read_csv(export_dir / f"{name}.csv")
        assert {"participant", "status", "is_test"} <= set(frame.columns), name
        assert list(frame.columns[:4]) == ["participant", "label", "status", "is_test"], name
        participants = pd.read_csv(export_dir / "participants.csv").set_index("participant")
        if len(frame):
            expected = participants.loc[frame["participant"], "status"].to_numpy()
            assert (frame["status"].to_numpy() == expected).all(), name
            assert not frame["is_test"].any(), name


def test_withdrawn_and_test_participants_are_left_out_by_default(flagged):
    _, _, withdrawn, test, others = flagged
    tables = _export(flagged)
    for name, frame in tables.items():
        assert not frame["participant"].isin([withdrawn, test]).any(), name
        assert (frame["status"] != "withdrawn").all() and not frame["is_test"].any(), name
    assert sorted(tables["participants"]["participant"]) == sorted(others)


@pytest.mark.parametrize(("options", "shown"), [({"include_withdrawn": True}, "withdrawn"),
                                                ({"include_test": True}, "test"),
                                                ({"include_withdrawn": True,
                                                  "include_test": True}, "both")])
def test_each_option_brings_back_its_participants(flagged, options, shown):
    _, _, withdrawn, test, others = flagged
    tables = _export(flagged, **options)
    expected = set(others) | ({withdrawn} if shown in ("withdrawn", "both") else set()) | (
        {test} if shown in ("test", "both") else set())
    assert set(tables["participants"]["participant"]) == expected
    for name in ("questionnaires", "scores", "responses", "steps", "iterations",
                 "preference_models", "condition_results", "wide"):
        assert set(tables[name]["participant"]) == expected, name
    people = tables["participants"].set_index("participant")
    if shown != "test":
        # withdrawn after reaching the end: still withdrawn, and still "completed" the session
        assert people.loc[withdrawn, "status"] == "withdrawn"
        assert bool(people.loc[withdrawn, "completed"])
        assert (tables["scores"].query("participant == @withdrawn")["status"]
                == "withdrawn").all()
    if shown != "withdrawn":
        assert bool(people.loc[test, "is_test"])
        assert tables["responses"].query("participant == @test")["is_test"].all()


def test_the_analysis_leaves_them_out_unless_asked(flagged):
    url, study_id, withdrawn, test, _ = flagged
    engine = make_engine(url)
    with session_factory(engine)() as session:
        from app.db import crud

        study = crud.get_study(session, study_id)
        default, _ = analyze_study(StudyExport(session, study))
        both, _ = analyze_study(StudyExport(session, study, include_withdrawn=True,
                                            include_test=True))
        withdrawn_only, _ = analyze_study(StudyExport(session, study, include_withdrawn=True))
    engine.dispose()
    assert default.left_out == {"withdrawn": [withdrawn], "test": [test]}
    assert default.get("nasa_tlx", "conditions", "after").n == N_COMPLETE - 2
    assert withdrawn_only.get("nasa_tlx", "conditions", "after").n == N_COMPLETE - 1
    assert withdrawn_only.left_out == {"test": [test]}
    tlx = both.get("nasa_tlx", "conditions", "after")
    assert tlx.n == N_COMPLETE and both.left_out == {}
    assert {withdrawn, test} <= set(tlx.participants)
    assert not {withdrawn, test} & set(default.get("nasa_tlx", "conditions", "after")
                                        .participants)


def test_the_command_line_options(flagged, tmp_path, capsys):
    url, study_id, withdrawn, test, _ = flagged
    everyone = tmp_path / "everyone"
    assert main(["export", "--study", str(study_id), "--out", str(everyone), "--database-url",
                 url, "--include-withdrawn", "--include-test"]) == 0
    participants = pd.read_csv(everyone / "participants.csv")
    assert {withdrawn, test} <= set(participants["participant"])
    assert "withdrawn and test participants are included" in (
        everyone / "codebook.md").read_text().lower()
    default = tmp_path / "default"
    assert main(["export", "--study", str(study_id), "--out", str(default), "--database-url",
                 url]) == 0
    codebook = (default / "codebook.md").read_text()
    assert f"Left out as withdrawn: 1 (participant {withdrawn})" in codebook
    assert f"Left out as test: 1 (participant {test})" in codebook
    # Analysing the export that includes them leaves them out again, from its columns ...
    analysis, _ = analyze_csv(everyone / "questionnaires.csv")
    assert analysis.left_out == {"withdrawn": [withdrawn], "test": [test]}
    assert analysis.get("nasa_tlx", "conditions", "after").n == N_COMPLETE - 2
    # ... unless asked; and `afs-study analyze --study` takes the same options
    out = tmp_path / "report"
    assert main(["analyze", "--long-csv", str(everyone / "questionnaires.csv"), "--out",
                 str(out), "--include-withdrawn", "--include-test"]) == 0
    report = json.loads((out / "analysis.json").read_text())
    assert report["include_withdrawn"] and report["include_test"]
    tlx = next(t for t in report["tests"] if t["key"] == "conditions_nasa_tlx_after")
    assert tlx["n"] == N_COMPLETE
    capsys.readouterr()
    assert main(["analyze", "--study", str(study_id), "--database-url", url, "--out",
                 str(tmp_path / "db-report"), "--include-test"]) == 0
    assert "Withdrawn participants are left out; test participants are included" in (
        capsys.readouterr().out)
