"""The API against its own OpenAPI document: schemathesis, every check, bounded in examples and
time, once with the admin token and once as a participant. Any failure (a 5xx, an undocumented
status or media type, a response that does not match its schema, a valid request refused, an
invalid one accepted) fails the test with schemathesis' report."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import httpx

from tests.api.conftest import ADMIN
from tests.server import ServerProcess

CONFIGS = Path(__file__).resolve().parents[1] / "fuzz"
#: Seconds per run: coverage, fuzzing and stateful phases share them.
MAX_TIME = int(os.environ.get("AFS_FUZZ_SECONDS", "50"))
#: A request's time limit. The fuzzer's own (10 s) failed a request that adds 932 participants
#: (2 s of CPU) on a machine busy with other jobs: a limit here only ends a request that
#: hangs; how fast the server is, the benchmarks say.
REQUEST_TIMEOUT = 300


def _schemathesis(server: ServerProcess, config: str, token: str, tmp_path: Path) -> None:
    command = [str(Path(sys.executable).parent / "schemathesis"), "--config-file",
               str(CONFIGS / config), "run", f"{server.url}/openapi.json", "--checks", "all",
               "--max-time", str(MAX_TIME), "--seed", "1", "--no-color",
               "--generation-database", "none", "--request-timeout", str(REQUEST_TIMEOUT)]
    # --max-time bounds the generation; the whole run only ends here if it hangs.
    result = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True,
                            env={**os.environ, "AFS_FUZZ_TOKEN": token},
                            timeout=MAX_TIME + 4 * REQUEST_TIMEOUT)
    assert result.returncode == 0, result.stdout[-20_000:] + result.stderr[-5_000:]


def test_the_api_keeps_its_documented_contract(database_url, tmp_path):
    server = ServerProcess(database_url, tmp_path / "server", ADMIN)
    server.start()
    try:
        _schemathesis(server, "admin.toml", ADMIN, tmp_path)
        # A participant of a fresh study (the admin run may have closed or emptied the others).
        with httpx.Client(base_url=server.url, timeout=30,
                          headers={"Authorization": f"Bearer {ADMIN}"}) as api:
            study = api.post("/api/studies", json={"protocol": "vase_pilot"}).json()
            token = api.post(f"/api/studies/{study['id']}/participants", json={}).json()[0][
                "token"]
        _schemathesis(server, "participant.toml", token, tmp_path)
        assert "Traceback" not in server.log_path.read_text()
    finally:
        server.stop()
