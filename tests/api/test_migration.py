"""Migration 0003 on a SQLite database written under 0002: every row survives the copy of the
participants table, and afterwards a deleted participant's number is not given again."""

from __future__ import annotations

from datetime import UTC, datetime

from alembic import command
from alembic.config import Config
from sqlalchemy import func, inspect, select, text

from app.db.engine import MIGRATIONS, make_engine, session_factory
from app.db.models import Participant, QuestionnaireAnswer, Study

_PARTICIPANT = ("INSERT INTO participants (id, study_id, token, order_index, condition_order, "
                "status, state, step_id, created_at, last_activity_at, is_test) VALUES (:id, 1, "
                ":token, 0, '[]', 'active', '{}', 1, :now, :now, 0)")


def _config(url: str) -> Config:
    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS))
    config.attributes["database_url"] = url
    return config


def test_rows_survive_and_numbers_are_never_reused(tmp_path):
    url = f"sqlite:///{tmp_path / 'old.db'}"
    command.upgrade(_config(url), "0002_participant_is_test")
    engine = make_engine(url)
    now = datetime.now(UTC)
    with engine.begin() as connection:
        connection.execute(text(
            "INSERT INTO studies (id, code, protocol_name, protocol, seed, closed, n_created, "
            "created_at) VALUES (1, 'abcd', 'vase_pilot', '{}', 0, 0, 3, :now)"), {"now": now})
        for pid in (1, 2, 3):
            connection.execute(text(_PARTICIPANT), {"id": pid, "token": f"t{pid}", "now": now})
            connection.execute(text(
                "INSERT INTO questionnaire_answers (participant_id, step_id, questionnaire, "
                "instrument, item, value) VALUES (:p, 2, 'trust', 'trust', 'q1', 4)"), {"p": pid})
    command.upgrade(_config(url), "head")
    with session_factory(engine)() as session:
        assert session.scalar(select(func.count()).select_from(QuestionnaireAnswer)) == 3
        study = session.get(Study, 1)
        assert study.is_preview is False and study.protocol_version_id is None
        session.delete(session.get(Participant, 3))  # the newest one
        session.commit()
        assert session.scalar(select(func.count()).select_from(QuestionnaireAnswer)) == 2
        newcomer = Participant(study_id=1, token="t4", order_index=0, condition_order=[],
                               state={}, step_id=1, created_at=now, last_activity_at=now)
        session.add(newcomer)
        session.commit()
        assert newcomer.id == 4
    assert "protocols" in inspect(engine).get_table_names()
    command.downgrade(_config(url), "0002_participant_is_test")
    with engine.connect() as connection:
        assert connection.execute(text("SELECT count(*) FROM questionnaire_answers")).scalar() == 2
    engine.dispose()
