"""Clips from an object store or a CDN: ``afs-study render --publish`` writes each picture under
the hash of its bytes, and with ``AFS_CLIP_BASE_URL`` the participant pages load them there."""

from __future__ import annotations

import hashlib
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from pydantic import ValidationError

from app.api.main import create_app
from app.cli import main
from app.config import Settings
from app.render.publish import MANIFEST
from tests.api.conftest import ADMIN, make_bot, new_participant

STORE = "https://cdn.example.org/afs-clips"
SMALL = {"clip_width": 64, "clip_height": 48}


@pytest.fixture(scope="module")
def published(tmp_path_factory) -> tuple[Path, Path]:
    """vase_pilot's pictures, small, in a clip cache and published to a folder."""
    root = tmp_path_factory.mktemp("published")
    cache, store = root / "clips", root / "store"
    assert main(["render", "--protocol", "vase_pilot", "--cache-dir", str(cache), "--width",
                 "64", "--height", "48", "--no-progress", "--publish", str(store)]) == 0
    return cache, store


@contextmanager
def _client(database_url: str, clip_dir: Path, **settings) -> Iterator[TestClient]:
    app = create_app(database_url, ADMIN, clip_dir=clip_dir,
                     settings=Settings(**SMALL, **settings))
    with TestClient(app) as client:
        yield client
    app.state.engine.dispose()


def _query_pictures(client: TestClient) -> list[str | None]:
    """The clips and the still of a participant's first query."""
    token = new_participant(client, "vase_pilot")["token"]
    bot = make_bot("vase_pilot")
    step = client.get(f"/api/session/{token}/step").json()
    while step["kind"] != "query":
        step = client.post(f"/api/session/{token}/step/{step['step_id']}",
                           json=bot.answer(step)).json()
    return [*step["query"]["clips"].values(), step["query"]["still"]]


def test_publishing_names_every_file_by_the_hash_of_its_bytes(published):
    cache, store = published
    files = sorted(store.iterdir())
    assert files and all(p.suffix == ".webp" for p in files)
    for path in files:
        assert path.stem == hashlib.sha256(path.read_bytes()).hexdigest()[:32]
    (manifest,) = cache.glob(f"*/{MANIFEST}")
    assert main(["render", "--protocol", "vase_pilot", "--cache-dir", str(cache), "--width",
                 "64", "--height", "48", "--no-progress", "--publish", str(store)]) == 0
    assert sorted(store.iterdir()) == files  # publishing again changes nothing


def test_with_a_base_url_the_pages_load_the_clips_from_the_store(database_url, published):
    cache, store = published
    with _client(database_url, cache, clip_base_url=STORE) as client:
        pictures = _query_pictures(client)
    assert pictures and all(p and p.startswith(STORE + "/") for p in pictures)
    for url in pictures:
        assert (store / url.removeprefix(STORE + "/")).is_file()


def test_without_a_base_url_the_server_serves_them_itself(database_url, published):
    cache, _ = published
    with _client(database_url, cache) as client:
        pictures = _query_pictures(client)
        assert pictures and all(p and p.startswith("/clips/") for p in pictures)
        assert client.get(pictures[0]).status_code == 200


def test_a_host_with_only_the_manifest_links_the_store_and_nothing_else(database_url,
                                                                       published, tmp_path):
    cache, _ = published
    bare = tmp_path / "clips"
    for manifest in cache.glob(f"*/{MANIFEST}"):
        (bare / manifest.parent.name).mkdir(parents=True)
        shutil.copy(manifest, bare / manifest.parent.name / MANIFEST)
    with _client(database_url, bare, clip_base_url=STORE) as client:
        assert all(p and p.startswith(STORE + "/") for p in _query_pictures(client))
    with _client(database_url, bare) as client:  # no files to serve, no store: no clips
        assert set(_query_pictures(client)) == {None}


@pytest.mark.parametrize("url", ["ftp://cdn.example.org", "javascript:alert(1)",
                                 "https://cdn.example.org/a b", "cdn.example.org"])
def test_a_base_url_that_is_not_a_web_address_is_refused(url):
    with pytest.raises(ValidationError, match="clip_base_url"):
        Settings(clip_base_url=url)
