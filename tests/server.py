"""``afs-study serve`` in a child process, for the tests that need a real server (a restart,
the browser, the fuzzer): started on a free port, waited for, killed or stopped."""

from __future__ import annotations

import os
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
        self.env = {**os.environ, "AFS_ADMIN_TOKEN": admin_token,
                    "AFS_DATA_DIR": str(self.data_dir), "AFS_BASE_URL": self.url,
                    "NO_PROXY": "127.0.0.1,localhost", **(env or {})}
        self.env.pop("AFS_DATABASE_URL", None)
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
        with self.log_path.open("a") as log:
            self.process = subprocess.Popen(self.args, cwd=self.cwd, env=self.env, stdout=log,
                                            stderr=subprocess.STDOUT)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"the server exited:\n{self.log_path.read_text()}")
            try:
                if httpx.get(f"{self.url}/healthz", timeout=1).status_code == 200:
                    return
            except httpx.TransportError:
                pass
            time.sleep(0.2)
        self.process.kill()
        raise RuntimeError(f"the server did not start within {timeout} s:\n"
                           f"{self.log_path.read_text()}")

    def kill(self) -> None:
        """SIGKILL, as a crash would; its worker processes (PostgreSQL) must die with it."""
        if self.process is None:
            return
        self.process.send_signal(signal.SIGKILL)
        self.process.wait(timeout=10)
        deadline = time.monotonic() + 10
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
