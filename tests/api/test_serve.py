"""``afs-study serve``: how many server processes, and the timing header on every response."""

from __future__ import annotations

import re

import pytest

from app.api.serve import worker_count

SQLITE = "sqlite:///var/afs-study.db"
POSTGRES = "postgresql://postgres@127.0.0.1:5432/test"


@pytest.fixture(autouse=True)
def _no_env(monkeypatch):
    monkeypatch.delenv("AFS_WORKERS", raising=False)


def test_sqlite_runs_one_process_and_postgresql_two_per_core(monkeypatch):
    monkeypatch.setattr("app.api.serve.usable_cpus", lambda: 3)
    assert worker_count(None, SQLITE) == 1
    assert worker_count(None, POSTGRES) == 6
    assert worker_count(2, POSTGRES) == 2


def test_the_environment_sets_the_count_and_the_flag_wins(monkeypatch):
    monkeypatch.setenv("AFS_WORKERS", "3")
    assert worker_count(None, POSTGRES) == 3
    assert worker_count(1, POSTGRES) == 1


@pytest.mark.parametrize(("requested", "env", "message"), [
    (2, None, "needs PostgreSQL"),
    (0, None, "at least 1"),
    (None, "many", "whole number"),
])
def test_a_count_that_cannot_work_is_refused(monkeypatch, requested, env, message):
    if env is not None:
        monkeypatch.setenv("AFS_WORKERS", env)
    with pytest.raises(ValueError, match=message):
        worker_count(requested, SQLITE)


def test_every_response_says_how_long_the_server_took(client):
    for response in (client.get("/healthz"), client.get("/api/session/no-such-token/step")):
        timing = response.headers["server-timing"]
        assert re.fullmatch(r"app;dur=\d+\.\d", timing), timing
