"""Issue 12, findings 1, 2, 4 and 7, repeated over HTTP: nothing a stranger (or a careless
client) sends leaves state behind: no memory, no file, no row, no poisoned record."""

from __future__ import annotations

import csv
import io
import json
import secrets
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import yaml
from fastapi.testclient import TestClient

from app.api.main import create_app
from tests.api.attacks import advance_to, allocated_by, files, post_raw, stored
from tests.api.conftest import ADMIN, AUTH, make_bot, new_participant
from tests.api.test_clips import rendered  # noqa: F401 - the pre-rendered clips fixture

ROOT = Path(__file__).resolve().parents[2]

# -- finding 1: unauthenticated memory growth ---------------------------------------------------

#: Answers to tokens that open no session. The issue sent 2,000 (60 MB kept before the fix); 500
#: would keep about 8 MB of their 30 KB tokens, still eight times the bound below.
N_BOGUS = 500


def test_answers_to_unknown_tokens_take_no_memory_and_leave_no_lock(client):
    p = new_participant(client)
    runtime = client.app.state.runtime
    before = stored(client.app)
    # Half of them 30 KB long (the issue's), half of the form a real token has (looked up).
    tokens = [secrets.token_urlsafe(22_500) if i % 2 else secrets.token_urlsafe(32)
              for i in range(N_BOGUS)]
    for token in tokens[:50]:  # warm up: whatever the first requests cache is not the attack
        client.post(f"/api/session/{token}/step/1", json={"ack": True})

    def attack() -> None:
        for token in tokens:
            response = client.post(f"/api/session/{token}/step/1", json={"ack": True})
            assert response.status_code == 404, response.text

    kept, _ = allocated_by(attack)
    print(f"\n{N_BOGUS} answers to unknown tokens: {kept / 1e6:.3f} MB still allocated, "
          f"{len(runtime._locks)} locks kept")
    assert len(runtime._locks) == 0
    assert kept < 1_000_000  # the tokens were kept as the locks' keys before the fix
    assert stored(client.app) == before
    # A participant who exists is served as before, and their lock is not kept either.
    assert client.post(f"/api/session/{p['token']}/step/1", json={"ack": True}).status_code \
        == 200
    assert len(runtime._locks) == 0


def test_one_participants_concurrent_answers_are_still_serialised(client):
    p = new_participant(client)
    url = f"/api/session/{p['token']}/step/1"
    with ThreadPoolExecutor(8) as pool:
        answers = list(pool.map(lambda _: client.post(url, json={"ack": True}), range(8)))
    assert {r.status_code for r in answers} == {200}
    assert len({r.text for r in answers}) == 1  # the same next step, answered once
    assert len(stored(client.app)["steps"]) == 1
    assert len(client.app.state.runtime._locks) == 0


# -- finding 2: unauthenticated disk and CPU use ------------------------------------------------


def test_clip_names_that_are_not_pre_rendered_draw_and_store_nothing(database_url,
                                                                     rendered):  # noqa: F811
    app = create_app(database_url, ADMIN, clip_dir=rendered)
    with TestClient(app) as client:
        p = new_participant(client, "vase_pilot")
        study = p["study"]["id"]
        query = advance_to(client, p["token"], "query", make_bot("vase_pilot"))["query"]
        real = query["clips"][query["actions"][0]].rsplit("/", 1)[1]
        steps = "-".join(f"{s}.{s % 4}.{s + 1}" for s in range(60))  # 60 valid-looking steps
        attacks = [f"/clips/{study}/rollout/{steps}.gif", f"/clips/{study}/{steps[:190]}.gif",
                   f"/clips/{study}/{steps}.gif", f"/clips/{study}/0{real}",
                   f"/clips/{study}/{real[:-5]}.gif", f"/clips/{study}/..%2F..%2Fstudy.db",
                   f"/clips/{study}/x%00.webp", "/clips/2147483648/1/up.gif",
                   "/clips/2147483648/up.webp", "/clips/99999/up.webp",
                   f"/clips/{study + 1}/{real}"]
        runtime = app.state.runtime
        on_disk, indexes, before = files(rendered), len(runtime._studies), stored(app)
        for url in attacks:
            for _ in range(3):
                assert client.get(url).status_code in (404, 422), url
        assert files(rendered) == on_disk  # nothing drawn nor written
        assert len(runtime._studies) == indexes  # no study (nor its clip index) loaded for nothing
        assert stored(app) == before
        assert client.get(f"/clips/{study}/{real}").status_code == 200  # what is rendered is
    app.state.engine.dispose()


# -- finding 4: files readable through the protocol name ----------------------------------------

#: Files that exist (one readable by anyone, one in the server's working directory) and one
#: that does not: the answers must not tell them apart.
FILES = ["/etc/passwd", "README.md", "/etc/no-such-file"]


def _same_answer(responses: list, names: list[str]) -> None:
    """Every response has the same status and, but for the name sent, the same body; none
    shows a line of any of the files."""
    assert len({r.status_code for r in responses}) == 1
    assert all(400 <= r.status_code < 500 for r in responses)
    bodies = {r.text.replace(json.dumps(n)[1:-1], "NAME")
              for r, n in zip(responses, names, strict=True)}
    assert len(bodies) == 1, bodies
    passwd = Path("/etc/passwd").read_text().splitlines()[0]
    readme = (ROOT / "README.md").read_text().splitlines()[0]
    assert all(passwd not in r.text and readme not in r.text for r in responses)


def test_protocols_are_named_never_opened_by_path(client):
    new_participant(client)  # a study and a participant, so there is something to change
    before = stored(client.app)
    paths = [*FILES, "../../../../etc/passwd", "study_protocols/../README", ".."]
    _same_answer([client.post("/api/studies", json={"protocol": f}, headers=AUTH)
                  for f in paths], paths)
    names = ["passwd", "readme", "shadow"]  # the form of a name, but no protocol's
    _same_answer([client.post("/api/studies", json={"protocol": n}, headers=AUTH)
                  for n in names], names)
    for ref in ["..%2F..%2Fetc%2Fpasswd", "%2Fetc%2Fpasswd", "README.md"]:
        assert client.get(f"/api/protocols/{ref}", headers=AUTH).status_code in (404, 422)
    assert client.post("/api/protocols?based_on=/etc/passwd", content="id: x",
                       headers={**AUTH, "Content-Type": "application/yaml"}).status_code == 422
    # A protocol sent as text names a shipped delivery layout, never a file.
    protocol = yaml.safe_load((ROOT / "study_protocols/kinova_delivery.yaml").read_text())
    checks = []
    for name in FILES:
        protocol["domain"]["layout"] = name
        checks.append(client.post("/api/protocols/check", json=protocol, headers=AUTH))
    _same_answer(checks, FILES)
    assert checks[0].status_code == 422
    assert checks[0].json()["errors"][0]["loc"] == ["body", "domain", "layout"]
    stores = []
    for name in FILES:
        protocol["domain"]["layout"] = name
        stores.append(client.post("/api/protocols", json=protocol, headers=AUTH))
    _same_answer(stores, FILES)
    assert stored(client.app) == before


# -- finding 7: poisoned records ----------------------------------------------------------------

NEST = 900
#: Answers to an approval query that must each be refused: (raw JSON, the field named).
POISON = [
    (b'{"approve": true, "note": "\\ud800"}', "note"),
    (b'{"approve": true, "note": ' + b"[" * NEST + b"]" * NEST + b"}", "note"),
    (b'{"approve": true, "note": ' + b'{"a": ' * NEST + b"1" + b"}" * NEST + b"}", "note"),
    (b'{"approve": NaN}', "approve"),
    (b'{"approve": true, "client_time_ms": Infinity}', "client_time_ms"),
    (b'{"approve": true, "client_time_ms": NaN}', "client_time_ms"),
    (b'{"approve": true, "client_time_ms": 1e308}', "client_time_ms"),
    (b'{"approve": true, "client_time_ms": 1e400}', "client_time_ms"),
    (b'{"approve": true, "client_time_ms": -1}', "client_time_ms"),
    (b'{"approve": true, "client_time_ms": "5"}', "client_time_ms"),
    (b'{"approve": true, "client_shown_ms": -Infinity}', "client_shown_ms"),
    (b'{"approve": true, "client_answered_ms": 1e300}', "client_answered_ms"),
    (b'{"approve": true, "client_shown_ms": 0}', "client_shown_ms"),
    (b'{"approve": "\\ud800"}', "approve"),
    (b'{"approve": 1}', "approve"),
]


def test_poisoned_answers_are_refused_and_the_console_still_reads_the_participant(client):
    p = new_participant(client)
    study, token = p["study"]["id"], p["token"]
    step = advance_to(client, token, "query", make_bot("kinova_delivery"))
    assert step["query"]["format"] == "approval"
    url = f"/api/session/{token}/step/{step['step_id']}"
    before = stored(client.app)
    for raw, field in POISON:
        response = post_raw(client, url, raw)
        assert response.status_code == 422, (raw[:60], response.text)
        assert field in [e["field"] for e in response.json()["errors"]], response.text
    # Deeper than the JSON parser goes: refused as unreadable, not a 500.
    deep = post_raw(client, url, b'{"approve": true, "x": ' + b"[" * 30_000 + b"]" * 30_000 + b"}")
    assert deep.status_code in (400, 422)
    assert stored(client.app) == before
    assert client.get(f"/api/session/{token}/step").json() == step
    # A good answer is taken; everything that reads it afterwards works.
    good = client.post(url, json={"approve": True, "client_time_ms": 1234.5,
                                  "client_shown_ms": 1.7e12, "client_answered_ms": 1.7e12})
    assert good.status_code == 200, good.text
    detail = client.get(f"/api/studies/{study}/participants/{p['id']}", headers=AUTH)
    assert detail.status_code == 200
    exported = client.get(f"/api/studies/{study}/export/steps.csv", headers=AUTH)
    assert exported.status_code == 200
    cells = {cell.lower() for row in csv.reader(io.StringIO(exported.text)) for cell in row}
    assert "1234.5" in cells
    assert not cells & {"inf", "-inf", "infinity", "-infinity", "nan"}


def test_poisoned_questionnaire_answers_are_refused(client):
    p = new_participant(client)
    token = p["token"]
    step = advance_to(client, token, "questionnaire", make_bot("kinova_delivery"))
    url = f"/api/session/{token}/step/{step['step_id']}"
    good = make_bot("kinova_delivery").answer(step)["answers"]
    item = next(iter(good))
    before = stored(client.app)
    for raw in [b'{"answers": {"a\\u0000": 1}}', b'{"answers": {"\\ud800": 1}}',
                b'{"answers": {"' + b"i" * 61 + b'": 1}}',
                b'{"answers": {"%s": 1e308}}' % item.encode(),
                b'{"answers": {"%s": NaN}}' % item.encode(),
                b'{"answers": {"%s": "3"}}' % item.encode(),
                b'{"answers": {"%s": true}}' % item.encode(),
                b'{"answers": {"%s": [[3]]}}' % item.encode()]:
        response = post_raw(client, url, raw)
        assert response.status_code == 422, (raw, response.text)
    assert stored(client.app) == before
    assert client.post(url, json={"answers": good}).status_code == 200
