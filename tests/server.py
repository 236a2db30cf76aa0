"""``afs-study serve`` in a child process, for the tests that need a real server (a restart,
the browser, the fuzzer): started on a free port, waited for, killed or stopped.

``start`` waits for the server to be ready, not for a time: until ``/healthz`` answers and, with
several worker processes (PostgreSQL), until every worker has said in the log that its
application started. Its time limit (600 s) only ends a server that will never come up; a busy
machine just makes the wait longer.
"""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class ServerProcess:
    """The study server on ``database_url`` with its data folder ``data_dir``.

    Its output goes to ``data_dir/server.log``; ``start`` waits until ``/healthz`` answers.
    """

    def __init__(self, database_url: str, data_dir: Path, admin_token: str,
                 extra_args: Sequence[str] = (), env: dict[str, str] | None = None,
                 cwd: Path = ROOT) -> None:
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.data_dir = Path(data_dir)
        # Unbuffered, so that the log says at once what the server printed (its process count).
        self.env = {**os.environ, "AFS_ADMIN_TOKEN": admin_token,
                    "AFS_DATA_DIR": str(self.data_dir), "AFS_BASE_URL": self.url,
                    "NO_PROXY": "127.0.0.1,localhost", "PYTHONUNBUFFERED": "1", **(env or {})}
        self.env.pop("AFS_DATABASE_URL", None)
        # On PostgreSQL `serve` starts two processes per core by default; two are enough to test
        # several processes, and each one more imports the engine again on a 2-core CI machine.
        self.env.setdefault("AFS_WORKERS", "2" if database_url.startswith("postgresql") else "1")
        self.args = [sys.executable, "-m", "app.cli", "serve", "--port", str(self.port),
                     "--database-url", database_url, "--no-demo", *extra_args]
        self.cwd = cwd
        self.process: subprocess.Popen | None = None

    @property
    def log_path(self) -> Path:
        return self.data_dir / "server.log"

    def start(self, timeout: float = 600) -> None:
        """Wait for the server to answer or exit. The deadline only ends a server that hangs:
        a start took 80 s on a 2-core machine at load average 19, most of it imports."""
        self.data_dir.mkdir(parents=True, exist_ok=True)
        self._log_start = self.log_path.stat().st_size if self.log_path.exists() else 0
        with self.log_path.open("a") as log:
            self.process = subprocess.Popen(self.args, cwd=self.cwd, env=self.env, stdout=log,
                                            stderr=subprocess.STDOUT)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"the server exited:\n{self.log_path.read_text()}")
            if self._ready():
                return
            time.sleep(0.2)
        self.process.kill()
        raise RuntimeError(f"the server did not start within {timeout} s:\n"
                           f"{self.log_path.read_text()}")

    def _log_since_start(self) -> str:
        with self.log_path.open(errors="replace") as log:
            log.seek(self._log_start)
            return log.read()

    def _ready(self) -> bool:
        """``/healthz`` answers and every worker process has started its application."""
        try:
            if httpx.get(f"{self.url}/healthz", timeout=5).status_code != 200:
                return False
        except httpx.TransportError:
            return False
        log = self._log_since_start()
        count = re.search(r"^Server processes:\s+(\d+)", log, re.MULTILINE)
        if count is None:
            return False
        workers = int(count.group(1))
        return workers == 1 or (log.count("Application startup complete.") >= workers
                                and len(self.worker_pids()) == workers)

    def worker_pids(self) -> list[int]:
        """The processes that serve requests: uvicorn's workers (its children started by
        multiprocessing's spawn) with several processes, else the server process itself."""
        assert self.process is not None
        parent = self.process.pid
        workers = []
        for entry in Path("/proc").iterdir():
            if not entry.name.isdigit():
                continue
            try:
                stat = (entry / "stat").read_text()
                cmdline = (entry / "cmdline").read_bytes()
            except OSError:  # ended meanwhile
                continue
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            if ppid == parent and b"spawn_main" in cmdline:
                workers.append(int(entry.name))
        return sorted(workers) or [parent]

    def kill(self) -> None:
        """SIGKILL, as a crash would; its worker processes (PostgreSQL) must die with it."""
        if self.process is None:
            return
        self.process.send_signal(signal.SIGKILL)
        self.process.wait(timeout=60)
        deadline = time.monotonic() + 60  # only ends the wait for a worker that outlives it
        while time.monotonic() < deadline:
            try:
                httpx.get(f"{self.url}/healthz", timeout=1)
            except httpx.TransportError:
                return
            time.sleep(0.1)
        raise AssertionError("the killed server still answers: a worker outlived it")

    def stop(self) -> None:
        """SIGTERM, then SIGKILL if it has not ended within 10 s."""
        if self.process is None or self.process.poll() is not None:
            return
        self.process.terminate()
        try:
            self.process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.process.kill()
