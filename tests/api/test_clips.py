"""Robot clips: a study serves every pre-rendered picture of its index or none, by name only;
nothing is rendered or stored for a request."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.api.main import create_app
from app.db.models import Study
from app.render import ClipCache, reference_policies
from app.study.protocol import load_protocol
from app.study.stages.rollout import rollout_of
from tests.api.conftest import ADMIN, make_bot, new_participant
from tests.shared import vase_pilot_clips


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """Every picture of vase_pilot, pre-rendered once per run (tests/shared.py)."""
    return vase_pilot_clips(tmp_path_factory)


@contextmanager
def _client(database_url, clip_dir) -> Iterator[TestClient]:
    app = create_app(database_url, ADMIN, clip_dir=clip_dir)
    with TestClient(app) as client:
        yield client
    app.state.engine.dispose()


def _first_query(client, token: str) -> dict:
    bot = make_bot("vase_pilot")
    step = client.get(f"/api/session/{token}/step").json()
    while step["kind"] != "query":
        step = client.post(f"/api/session/{token}/step/{step['step_id']}",
                           json=bot.answer(step)).json()
    return step


def _files(root) -> set:
    return {p for p in root.rglob("*") if p.is_file()}


def test_with_every_picture_rendered_queries_carry_clips_served_by_name(database_url,
                                                                         rendered):
    with _client(database_url, rendered) as client:
        p = new_participant(client, "vase_pilot")
        query = _first_query(client, p["token"])["query"]
        assert all(query["clips"].values())  # every option has its clip
        # the still of the state (what "Show the robot" shows), served like a clip
        assert query["still"] and client.get(query["still"]).status_code == 200
        url = query["clips"][query["actions"][0]]
        response = client.get(url)
        assert response.status_code == 200
        assert response.headers["content-type"] == "image/webp"
        assert "immutable" in response.headers["cache-control"]
        assert response.content[:4] == b"RIFF" and response.content[8:12] == b"WEBP"
        again = client.get(url, headers={"If-None-Match": response.headers["etag"]})
        assert again.status_code == 304


def test_without_every_picture_a_study_shows_none(database_url, rendered, tmp_path):
    partial = tmp_path / "clips"
    for path in sorted(_files(rendered))[:-3]:  # all but three pictures
        target = partial / path.relative_to(rendered)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(path.read_bytes())
    with _client(database_url, partial) as client:
        p = new_participant(client, "vase_pilot")
        query = _first_query(client, p["token"])["query"]
        assert set(query["clips"].values()) == {None}  # the page draws every move itself
        assert query["still"] is None


@pytest.mark.parametrize("name", ["../../etc/passwd", "x.webp", "%2e%2e%2fstudy.db",
                                  "a" * 199])
def test_unknown_pictures_are_404_and_nothing_is_rendered(database_url, rendered, name):
    before = _files(rendered)
    with _client(database_url, rendered) as client:
        p = new_participant(client, "vase_pilot")
        assert client.get(f"/clips/{p['study']['id']}/{name}").status_code == 404
        assert client.get("/clips/999/whatever.webp").status_code == 404
        assert client.get("/clips/2147483648/x.webp").status_code == 422
        old = client.get(f"/clips/{p['study']['id']}/rollout/8.3.9-9.2.10.gif")
        assert old.status_code == 404
    assert _files(rendered) == before  # no request made the server draw or write


def test_a_picture_of_another_study_is_not_served(database_url, rendered, tmp_path):
    with _client(database_url, rendered) as client:
        vase = new_participant(client, "vase_pilot")
        kinova = new_participant(client, "kinova_delivery")  # its pictures are not rendered
        name = _first_query(client, vase["token"])["query"]["clips"]["up"].rsplit("/", 1)[1]
        assert client.get(f"/clips/{vase['study']['id']}/{name}").status_code == 200
        assert client.get(f"/clips/{kinova['study']['id']}/{name}").status_code == 404


def test_a_rollout_carries_the_clip_and_still_of_each_move(database_url, rendered):
    mdp = load_protocol("vase_pilot").domain.load()
    policy = reference_policies(mdp)["oracle"]
    with _client(database_url, rendered) as client:
        p = new_participant(client, "vase_pilot")
        with client.app.state.session_factory() as db:
            ctx = client.app.state.runtime.context(db.get(Study, p["study"]["id"]))
        run = rollout_of(ctx, policy, np.random.default_rng(0))
        assert run.clips and all(run.clips) and all(ms and ms > 0 for ms in run.clip_ms)
        assert len(run.stills) == len(run.states) and all(run.stills)
        assert client.get(run.clips[0]).status_code == 200
        index = ClipCache(rendered).index(mdp)
        assert index is not None and run.clips[0].rsplit("/", 1)[1] in index
