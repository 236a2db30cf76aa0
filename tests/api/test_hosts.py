"""Two app hosts on one PostgreSQL, started together, through a database outage.

A private cluster (``tests.pg_cluster``), two ``afs-study serve`` hosts of two workers each
started at the same moment, participants walking the study with each request sent to the
other host, and the database stopped (immediate, as a crash) mid-run and started again. Both
hosts must come up, a request during the outage gets 503 with ``Retry-After`` (never a 500 or
a traceback in the logs), ``/readyz`` says 503 then 200, every session ends, every
acknowledged answer is in the export, and the join and sign-in limits hold exactly across the
hosts.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import threading
from collections import defaultdict
from collections.abc import Iterator

import httpx
import pytest
from sqlalchemy import create_engine, text

from tests.api.conftest import ADMIN, AUTH, make_bot
from tests.pg_cluster import PrivateCluster
from tests.server import ServerProcess

PROTOCOL = "vase_pilot"
PARTICIPANTS = 3
JOINS_PER_MINUTE = 6
SIGNINS_PER_MINUTE = 4


@pytest.fixture
def cluster() -> Iterator[PrivateCluster]:
    cluster = PrivateCluster()
    cluster.start()
    yield cluster
    cluster.remove()


def _start_together(servers: list[ServerProcess]) -> None:
    failures: list[BaseException] = []

    def start(server: ServerProcess) -> None:
        try:
            server.start(timeout=300)
        except BaseException as exc:  # noqa: BLE001 - reported below, for either host
            failures.append(exc)

    threads = [threading.Thread(target=start, args=(s,)) for s in servers]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not failures, f"a host did not come up: {failures[0]}"


def _wait_ready(client: httpx.Client, url: str, status: int, attempts: int = 600) -> None:
    """Poll ``/readyz`` until it answers ``status`` (each poll waits on the server's answer)."""
    seen = None
    for _ in range(attempts):
        try:
            seen = client.get(f"{url}/readyz", timeout=10).status_code
        except httpx.TransportError:
            seen = None
        if seen == status:
            return
        threading.Event().wait(0.05)
    raise AssertionError(f"{url}/readyz never answered {status} (last: {seen})")


def _counted(cluster: PrivateCluster, name: str) -> list[int]:
    """Hits per window of one shared limit, as the hosts counted them."""
    engine = create_engine(cluster.url.replace("postgresql://", "postgresql+psycopg://"))
    with engine.connect() as connection:
        hits = connection.execute(text("SELECT hits FROM rate_limits WHERE name = :n"),
                                  {"n": name}).scalars().all()
    engine.dispose()
    return list(hits)


def test_two_hosts_survive_a_database_outage(cluster, tmp_path):
    env = {"AFS_JOIN_PER_STUDY_PER_MINUTE": str(JOINS_PER_MINUTE),
           "AFS_SIGNIN_PER_MINUTE": str(SIGNINS_PER_MINUTE),
           "AFS_JOIN_PER_ADDRESS_PER_HOUR": "1000"}
    hosts = [ServerProcess(cluster.url, tmp_path / f"host{i}", ADMIN, ["--workers", "2"],
                           {**env, "AFS_LOG_FORMAT": ("text", "json")[i]}) for i in range(2)]
    try:
        _start_together(hosts)
        with httpx.Client(timeout=60) as client:
            _walk_through_an_outage(client, cluster, [h.url for h in hosts])
            _limits_hold_across_hosts(client, cluster, [h.url for h in hosts])
            metrics = [client.get(f"{h.url}/metrics", headers=AUTH).text for h in hosts]
    finally:
        for host in hosts:
            host.stop()
    logs = [host.log_path.read_text() for host in hosts]
    for log in logs:
        assert "Traceback" not in log, log[-3000:]
    assert any("database unavailable" in log for log in logs)
    # Each host's scrape sums its two workers: the outage's 503s are counted by route.
    for text_ in metrics:
        assert 'route="/api/session/{token}/step/{step_id}",status="503"' in text_
        assert "afs_database_errors_total" in text_
    # The JSON host: its log lines are objects with the request id.
    entries = [json.loads(line) for line in logs[1].splitlines() if line.startswith("{")]
    faults = [e for e in entries if "database unavailable" in e["message"]]
    assert faults and all(len(e["request_id"]) == 32 for e in faults)


def _walk_through_an_outage(client: httpx.Client, cluster: PrivateCluster,
                            urls: list[str]) -> None:
    turn = itertools.cycle(urls)
    study = client.post(f"{urls[0]}/api/studies", json={"protocol": PROTOCOL},
                        headers=AUTH).json()
    created = client.post(f"{urls[1]}/api/studies/{study['id']}/participants",
                          json={"count": PARTICIPANTS}, headers=AUTH)
    assert created.status_code == 201, created.text
    tokens = [p["token"] for p in created.json()]
    assert len(tokens) == PARTICIPANTS
    bots = {t: make_bot(PROTOCOL, seed=i) for i, t in enumerate(tokens)}
    steps = {t: client.get(f"{next(turn)}/api/session/{t}/step").json() for t in tokens}
    acknowledged: dict[str, set[int]] = defaultdict(set)
    pending: dict[str, dict] = {}  # an answer sent but not acknowledged is sent again as it was
    statuses: list[int] = []

    def answer(token: str) -> int:
        step = steps[token]
        body = pending.setdefault(token, bots[token].answer(step))
        response = client.post(f"{next(turn)}/api/session/{token}/step/{step['step_id']}",
                               json=body)
        statuses.append(response.status_code)
        if response.status_code == 503:
            assert response.headers.get("Retry-After"), response.headers
            assert response.json()["detail"]
            return 503
        assert response.status_code == 200, response.text
        acknowledged[token].add(step["step_id"])
        pending.pop(token)
        steps[token] = response.json()
        return 200

    outage_at = 40  # acknowledged answers before the database is stopped
    while sum(map(len, acknowledged.values())) < outage_at:
        for token in tokens:
            answer(token)

    cluster.stop("immediate")
    for url in urls:
        _wait_ready(client, url, 503)
    during = [answer(token) for token in tokens for _ in urls]
    assert during == [503] * len(during)
    listed = client.get(f"{urls[0]}/api/studies", headers=AUTH)
    assert listed.status_code == 503 and listed.headers["Retry-After"]
    cluster.start()
    for url in urls:
        _wait_ready(client, url, 200)

    for _ in range(2000):
        open_sessions = [t for t in tokens if steps[t]["kind"] != "done"]
        if not open_sessions:
            break
        for token in open_sessions:
            if answer(token) == 503:  # a stale pooled connection: retry after readiness
                for url in urls:
                    _wait_ready(client, url, 200)
    assert all(steps[t]["kind"] == "done" for t in tokens), "a session did not finish"
    assert 500 not in statuses

    export = client.get(f"{urls[1]}/api/studies/{study['id']}/export/steps.csv",
                        headers=AUTH).text
    exported: dict[str, set[int]] = defaultdict(set)
    number = {p["token"]: str(p["id"]) for p in created.json()}
    for row in csv.DictReader(io.StringIO(export)):
        if row["answered_at"]:
            exported[row["participant"]].add(int(row["step_id"]))
    for token in tokens:
        assert acknowledged[token] <= exported[number[token]], token
    assert sum(map(len, acknowledged.values())) > outage_at


def _limits_hold_across_hosts(client: httpx.Client, cluster: PrivateCluster,
                              urls: list[str]) -> None:
    """14 joins and 10 wrong sign-ins, alternating hosts: exactly the limit per window passes.

    The windows are whole minutes of the database's clock; the attempts may straddle two, so
    what passes is compared with the hits the store counted in each window (at least one
    window has more than the limit, so something is always refused)."""
    study = client.post(f"{urls[0]}/api/studies", json={"protocol": PROTOCOL},
                        headers=AUTH).json()
    joins = [client.get(f"{urls[i % 2]}/join/{study['code']}?PROLIFIC_PID=p{i}",
                        follow_redirects=False).status_code for i in range(14)]
    assert set(joins) <= {303, 429}, joins
    per_window = _counted(cluster, "join_per_study")
    assert sum(per_window) == 14
    assert joins.count(303) == sum(min(n, JOINS_PER_MINUTE) for n in per_window)
    assert joins.count(429) > 0

    signins = [client.post(f"{urls[i % 2]}/api/console/signin",
                           json={"token": "not-the-token"}).status_code for i in range(10)]
    assert set(signins) <= {403, 429}, signins
    per_window = _counted(cluster, "signin")
    assert sum(per_window) == 10
    assert signins.count(403) == sum(min(n, SIGNINS_PER_MINUTE) for n in per_window)
    assert signins.count(429) > 0
