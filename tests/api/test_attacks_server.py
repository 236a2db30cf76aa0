"""Issue 12, finding 3 against a running server, byte by byte on a socket: a body over the
limit is refused before it is read (a declared 50 MB body is answered before any of it is
sent) or as soon as it passes the limit (a chunked one); the server's memory, data folder and
database do not change."""

from __future__ import annotations

import socket
import time
from pathlib import Path

import httpx
import pytest

from tests.api.conftest import ADMIN
from tests.server import ServerProcess

LIMIT = 64 * 1024


def _rss(pid: int) -> int:
    """The resident memory of process ``pid``, in bytes (Linux)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    raise AssertionError("no VmRSS")


def _serving_rss(server: ServerProcess) -> dict[int, int]:
    """The resident memory of each process that serves requests (on PostgreSQL the workers,
    not the supervisor, which serves none)."""
    return {pid: _rss(pid) for pid in server.worker_pids()}


def _answer(sock: socket.socket) -> bytes:
    """Everything the server sends until it closes the connection."""
    sock.settimeout(15)
    received = b""
    while chunk := sock.recv(65_536):
        received += chunk
    return received


def _declared(server: ServerProcess, path: str, length: int) -> tuple[bytes, float]:
    """Headers that announce ``length`` bytes, and not one byte of the body."""
    with socket.create_connection(("127.0.0.1", server.port)) as sock:
        start = time.monotonic()
        sock.sendall(f"POST {path} HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                     f"Content-Length: {length}\r\n\r\n".encode())
        return _answer(sock), time.monotonic() - start


def _chunked(server: ServerProcess, path: str, total: int) -> tuple[bytes, int]:
    """A chunked body of up to ``total`` bytes; the answer and how many bytes were sent."""
    sent = 0
    with socket.create_connection(("127.0.0.1", server.port)) as sock:
        sock.sendall(f"POST {path} HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                     f"Transfer-Encoding: chunked\r\n\r\n".encode())
        piece = b"a" * 8192
        try:
            while sent < total:
                sock.sendall(b"%x\r\n%s\r\n" % (len(piece), piece))
                sent += len(piece)
        except OSError:  # the server answered and closed while the rest was being sent
            pass
        return _answer(sock), sent


@pytest.mark.serial  # the server's RSS and how soon it answers, with no other test beside it
def test_a_running_server_refuses_large_bodies_without_reading_them(database_url, tmp_path):
    server = ServerProcess(database_url, tmp_path / "server", ADMIN)
    server.start()
    try:
        with httpx.Client(base_url=server.url, timeout=30,
                          headers={"Authorization": f"Bearer {ADMIN}"}) as api:
            study = api.post("/api/studies", json={"protocol": "vase_pilot"}).json()
            token = api.post(f"/api/studies/{study['id']}/participants", json={}).json()[0][
                "token"]
            step = api.get(f"/api/session/{token}/step").json()
            steps = api.get(f"/api/studies/{study['id']}/export/steps.csv").text
        path = f"/api/session/{token}/step/{step['step_id']}"
        data = sorted(p.name for p in server.data_dir.iterdir() if p.name != "server.log")
        rss = _serving_rss(server)
        for _ in range(20):
            answer, seconds = _declared(server, path, 50_000_000)
            assert answer.startswith(b"HTTP/1.1 413 "), answer[:200]
            assert b"the request body is larger" in answer
            assert seconds < 10  # answered at once, not after waiting for 50 MB
        answer, sent = _chunked(server, path, 10_000_000)
        assert answer.startswith(b"HTTP/1.1 413 "), answer[:200]
        after = _serving_rss(server)
        assert sorted(after) == sorted(rss)  # the same processes (none died and came back)
        grown = {pid: after[pid] - rss[pid] for pid in rss}
        print(f"\n20 declared 50 MB bodies and a chunked one ({sent / 1e6:.2f} MB sent before "
              f"the server closed): the RSS of its {len(rss)} serving process(es) grew by "
              + ", ".join(f"{g / 1e6:.2f}" for g in grown.values()) + " MB")
        assert sum(grown.values()) < 10_000_000
        with httpx.Client(base_url=server.url, timeout=30,
                          headers={"Authorization": f"Bearer {ADMIN}"}) as api:
            assert api.get(f"/api/session/{token}/step").json() == step
            assert api.get(f"/api/studies/{study['id']}/export/steps.csv").text == steps
            assert api.post(path, json={"ack": True}).status_code == 200  # still serving
        assert sorted(p.name for p in server.data_dir.iterdir()
                      if p.name != "server.log") == data
        assert "Traceback" not in server.log_path.read_text()
    finally:
        server.stop()
