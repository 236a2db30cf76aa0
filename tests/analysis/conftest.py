"""One simulated study for the analysis tests, built once per test run (SQLite), whichever
pytest-xdist worker asks first; every worker then serves a copy of its database.

Four simulated participants complete ``kinova_delivery`` (one per order of its balanced Latin
square) and a fifth stops in the middle of the second condition, so the exports hold complete
and incomplete data. Everything each participant answered is kept to count the exports against.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.api.main import create_app
from tests.api.conftest import ADMIN, AUTH, make_bot, run_to_end
from tests.shared import shared_folder

PROTOCOL = "kinova_delivery"
N_COMPLETE = 4


@dataclass
class SimulatedStudy:
    client: TestClient
    app: Any
    database_url: str
    study_id: int
    participants: list[dict[str, Any]] = field(default_factory=list)  # + "answered", "complete"

    def answered(self, kind: str | None = None) -> list[dict[str, Any]]:
        return [a for p in self.participants for a in p["answered"]
                if kind is None or a["step"]["kind"] == kind]


def _simulate_study(folder: Path, template: Path) -> None:
    """``folder/study.db`` with the simulated study, ``folder/participants.json`` what each
    participant answered."""
    url = f"sqlite:///{folder / 'study.db'}"
    shutil.copy(template, folder / "study.db")
    app = create_app(url, ADMIN)
    with TestClient(app) as client:
        study = client.post("/api/studies", json={"protocol": PROTOCOL}, headers=AUTH).json()
        created = client.post(f"/api/studies/{study['id']}/participants",
                              json={"count": N_COMPLETE + 1, "label": "sim"}, headers=AUTH)
        assert created.status_code == 201, created.text
        participants = []
        for i, p in enumerate(created.json()):
            bot = make_bot(PROTOCOL, seed=10 + i)
            if i < N_COMPLETE:
                answered = run_to_end(client, p["token"], bot)
            else:  # stops at the first query of the second condition
                second = p["condition_order"][1]
                answered = run_to_end(client, p["token"], bot,
                                      until=lambda s, second=second: s["kind"] == "query"
                                      and s["condition"] == second)
            participants.append({**p, "answered": answered, "complete": i < N_COMPLETE})
    app.state.engine.dispose()
    (folder / "participants.json").write_text(json.dumps(
        {"study_id": study["id"], "participants": participants}))


@pytest.fixture(scope="session")
def simulated_study(tmp_path_factory, _migrated_sqlite) -> Iterator[SimulatedStudy]:
    """The study simulated once per run (tests/shared.py); each worker serves its own copy."""
    built = shared_folder(tmp_path_factory, "simulated-study",
                          lambda folder: _simulate_study(folder, _migrated_sqlite))
    path = tmp_path_factory.mktemp("simulated-study") / "study.db"
    shutil.copy(built / "study.db", path)
    record = json.loads((built / "participants.json").read_text())
    url = f"sqlite:///{path}"
    app = create_app(url, ADMIN)
    with TestClient(app) as client:
        yield SimulatedStudy(client, app, url, record["study_id"], record["participants"])
    app.state.engine.dispose()


@pytest.fixture(scope="session")
def export_dir(simulated_study, tmp_path_factory) -> Path:
    """The study exported with ``afs-study export``."""
    from app.cli import main

    out = tmp_path_factory.mktemp("exports")
    assert main(["export", "--study", str(simulated_study.study_id), "--out", str(out),
                 "--database-url", simulated_study.database_url]) == 0
    return out
