"""The participant's ``is_test`` flag: migration 0002 on SQLite and PostgreSQL."""

from __future__ import annotations

from datetime import UTC, datetime

import pytest
from alembic import command
from alembic.config import Config
from alembic.script import ScriptDirectory
from sqlalchemy import inspect, select, text
from sqlalchemy.exc import IntegrityError

from app.analysis.exports import StudyExport
from app.db.engine import MIGRATIONS, make_engine, run_migrations, session_factory
from app.db.models import Participant
from app.study.protocol import load_protocol
from tests.analysis.db_rows import add_participant, add_study, pages

PROTOCOL = load_protocol("kinova_delivery")
_INSERT = ("INSERT INTO participants (study_id, token, order_index, condition_order, status, "
           "state, step_id, created_at, last_activity_at{extra}) VALUES (:study, :token, 0, "
           "'[]', 'active', '{{}}', 1, :now, :now{value})")


def _raw_insert(connection, study_id: int, token: str, **extra) -> None:
    names = "".join(f", {k}" for k in extra)
    values = "".join(f", :{k}" for k in extra)
    connection.execute(text(_INSERT.format(extra=names, value=values)),
                       {"study": study_id, "token": token, "now": datetime.now(UTC), **extra})


def test_the_flag_defaults_to_false_and_cannot_be_null(database_url):
    engine = make_engine(database_url)
    with session_factory(engine)() as session:
        head = session.execute(text("SELECT version_num FROM alembic_version")).scalar_one()
        config = Config()
        config.set_main_option("script_location", str(MIGRATIONS))
        assert head == ScriptDirectory.from_config(config).get_current_head()
        study = add_study(session, PROTOCOL)
        orm = add_participant(session, study, PROTOCOL)  # the model's default
        session.commit()
        assert orm.is_test is False
        study_id = study.id
    with engine.begin() as connection:  # the server default, for rows written without it
        _raw_insert(connection, study_id, "raw-token")
    with session_factory(engine)() as session:
        raw = session.scalar(select(Participant).where(Participant.token == "raw-token"))
        assert raw.is_test is False
    with pytest.raises(IntegrityError), engine.begin() as connection:
        _raw_insert(connection, study_id, "null-token", is_test=None)
    engine.dispose()


def test_test_participants_are_left_out_on_each_backend(database_url):
    engine = make_engine(database_url)
    answers = {d: 4 for d in ("mental", "physical", "temporal", "performance", "effort",
                              "frustration")}
    with session_factory(engine)() as session:
        study = add_study(session, PROTOCOL)
        ids = {}
        for name, status, is_test in (("real", "completed", False), ("test", "active", True),
                                      ("withdrawn", "withdrawn", False)):
            p = add_participant(session, study, PROTOCOL, status=status, is_test=is_test)
            pages(session, p, [("nasa_tlx", answers, {"condition": "afs"})])
            ids[name] = p.id
        session.commit()
        default = StudyExport(session, study)
        assert list(default.participants["participant"]) == [ids["real"]]
        assert set(default.scores["participant"]) == {ids["real"]}
        assert default.left_out == {"test": [ids["test"]], "withdrawn": [ids["withdrawn"]]}
        everyone = StudyExport(session, study, include_withdrawn=True, include_test=True)
        assert sorted(everyone.questionnaires["participant"].unique()) == sorted(ids.values())
        flags = everyone.participants.set_index("participant")["is_test"]
        assert flags.to_dict() == {ids["real"]: False, ids["test"]: True,
                                   ids["withdrawn"]: False}
    engine.dispose()


def test_the_migration_goes_down_and_up_again(tmp_path):
    url = f"sqlite:///{tmp_path / 'study.db'}"
    run_migrations(url)
    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS))
    config.attributes["database_url"] = url
    engine = make_engine(url)
    with session_factory(engine)() as session:
        study = add_study(session, PROTOCOL)
        add_participant(session, study, PROTOCOL, is_test=True)
        session.commit()
    command.downgrade(config, "0001")
    assert "is_test" not in {c["name"] for c in inspect(engine).get_columns("participants")}
    command.upgrade(config, "head")
    with engine.connect() as connection:  # rows from before the column get false
        assert connection.execute(text("SELECT is_test FROM participants")).scalar_one() in (
            False, 0)
    engine.dispose()
