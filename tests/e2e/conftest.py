"""Browser tests: the study server in a subprocess, Debian's chromium driven by Playwright.

The server is the real ``afs-study serve`` on a free port with a fresh SQLite database (and its
own data folder, so its clip cache is empty unless a test fills it). One headless chromium runs
for the whole session; each test gets a fresh browser context (no shared storage). Screenshots
go to ``tests/artifacts/e2e/`` (ignored by git).
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

CHROMIUM = Path(os.environ.get("AFS_CHROMIUM", "/usr/bin/chromium"))
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
ARTIFACTS = Path(__file__).resolve().parents[1] / "artifacts" / "e2e"
ADMIN_TOKEN = "e2e-admin-token"

playwright_api = pytest.importorskip("playwright.sync_api",
                                     reason="Playwright is not installed (pip install playwright)")
if not CHROMIUM.exists():
    pytest.skip(f"no chromium at {CHROMIUM} (apt-get install chromium)", allow_module_level=True)


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class Server:
    """The running server: its address, data folder and an experimenter API client."""

    def __init__(self, base_url: str, data_dir: Path) -> None:
        self.base_url = base_url
        self.data_dir = data_dir
        self.api = httpx.Client(base_url=base_url, timeout=30,
                                headers={"Authorization": f"Bearer {ADMIN_TOKEN}"})
        self._studies: dict[str, int] = {}

    def study(self, protocol: str) -> int:
        """One study per protocol for the whole run (participants keep tests apart)."""
        if protocol not in self._studies:
            response = self.api.post("/api/studies", json={"protocol": protocol})
            assert response.status_code == 201, response.text
            self._studies[protocol] = response.json()["id"]
        return self._studies[protocol]

    def new_participant(self, protocol: str = "kinova_delivery") -> dict:
        study_id = self.study(protocol)
        response = self.api.post(f"/api/studies/{study_id}/participants", json={})
        assert response.status_code == 201, response.text
        return {"study_id": study_id, **response.json()[0]}

    def step(self, token: str) -> dict:
        response = self.api.get(f"/api/session/{token}/step")
        assert response.status_code == 200, response.text
        return response.json()

    def export(self, study_id: int, table: str) -> str:
        response = self.api.get(f"/api/studies/{study_id}/export/{table}.csv")
        assert response.status_code == 200, response.text
        return response.text


@pytest.fixture(scope="session")
def server(tmp_path_factory) -> Iterator[Server]:
    data_dir = tmp_path_factory.mktemp("e2e-server")
    port = _free_port()
    env = {**os.environ, "AFS_ADMIN_TOKEN": ADMIN_TOKEN, "AFS_DATA_DIR": str(data_dir),
           "AFS_BASE_URL": f"http://127.0.0.1:{port}"}
    env.pop("AFS_DATABASE_URL", None)
    log = (data_dir / "server.log").open("w")
    command = [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--no-demo",
               "--database-url", f"sqlite:///{data_dir / 'study.db'}"]
    process = subprocess.Popen(command, cwd=Path(__file__).resolve().parents[2], env=env,
                               stdout=log, stderr=subprocess.STDOUT)
    base_url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while True:
        if process.poll() is not None:
            raise RuntimeError(f"the server exited: {(data_dir / 'server.log').read_text()}")
        try:
            if httpx.get(f"{base_url}/healthz", timeout=1).status_code == 200:
                break
        except httpx.HTTPError:
            pass
        if time.monotonic() > deadline:
            process.kill()
            raise RuntimeError("the server did not start within 60 s")
        time.sleep(0.2)
    server = Server(base_url, data_dir)
    try:
        yield server
    finally:
        server.api.close()
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
        log.close()


@pytest.fixture(scope="session")
def browser() -> Iterator[object]:
    with playwright_api.sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=str(CHROMIUM), headless=True,
                                             args=CHROMIUM_ARGS)
        yield browser
        browser.close()


@pytest.fixture(scope="session")
def artifacts() -> Path:
    shutil.rmtree(ARTIFACTS, ignore_errors=True)
    ARTIFACTS.mkdir(parents=True)
    return ARTIFACTS


def _open_page(browser, width: int, height: int):
    context = browser.new_context(viewport={"width": width, "height": height},
                                  reduced_motion="no-preference")
    page = context.new_page()
    page.set_default_timeout(15_000)
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.js_errors = errors  # checked by the tests: a page must not throw
    return context, page


@pytest.fixture
def page(browser) -> Iterator[object]:
    context, page = _open_page(browser, 1280, 900)
    yield page
    context.close()


@pytest.fixture
def phone_page(browser) -> Iterator[object]:
    context, page = _open_page(browser, 360, 740)
    yield page
    context.close()
