"""Browser tests: the study server in a subprocess, Debian's chromium driven by Playwright.

The server is the real ``afs-study serve`` on a free port with a fresh SQLite database (and its
own data folder, so its clip cache is empty unless a test fills it). One headless chromium runs
for the whole session; each test gets a fresh browser context (no shared storage). Screenshots
go to ``tests/artifacts/e2e/`` (ignored by git).
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import pytest

from tests.server import ServerProcess
from tests.shared import vase_pilot_clips

CHROMIUM = Path(os.environ.get("AFS_CHROMIUM", "/usr/bin/chromium"))
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
ARTIFACTS = Path(__file__).resolve().parents[1] / "artifacts" / "e2e"
ADMIN_TOKEN = "e2e-admin-token"

#: ``AFS_REQUIRE_BROWSER=1`` (CI sets it) makes a missing browser a failure instead of a skip.
REQUIRE_BROWSER = os.environ.get("AFS_REQUIRE_BROWSER", "") not in ("", "0")


def _missing(reason: str) -> None:
    if REQUIRE_BROWSER:
        pytest.fail(f"AFS_REQUIRE_BROWSER is set, but the browser tests cannot run: {reason}",
                    pytrace=False)
    pytest.skip(reason, allow_module_level=True)


try:
    import playwright.sync_api as playwright_api
except ImportError:
    _missing("Playwright is not installed (pip install playwright)")
if not CHROMIUM.exists():
    _missing(f"no chromium at {CHROMIUM} (apt-get install chromium)")


class Server:
    """The running server: its address, data folder and an experimenter API client."""

    def __init__(self, base_url: str, data_dir: Path) -> None:
        self.base_url = base_url
        self.data_dir = data_dir
        self.api = httpx.Client(base_url=base_url, timeout=30,
                                headers={"Authorization": f"Bearer {ADMIN_TOKEN}"})
        self._studies: dict[str, int] = {}
        #: (width, height) of its pre-rendered clips; None: it has none (the page draws them).
        self.clip_size: tuple[int, int] | None = None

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


@contextmanager
def _running(data_dir: Path, env: dict[str, str] | None = None) -> Iterator[Server]:
    """The server on a fresh SQLite database in ``data_dir`` (its clips in ``data_dir/clips``,
    more protocols in ``data_dir/protocols``), with more settings in ``env``."""
    (data_dir / "protocols").mkdir(exist_ok=True)  # tests add protocols here, then name them
    process = ServerProcess(f"sqlite:///{data_dir / 'study.db'}", data_dir, ADMIN_TOKEN,
                            env={"AFS_PROTOCOL_DIR": str(data_dir / "protocols"), **(env or {})})
    process.start()
    server = Server(process.url, data_dir)
    try:
        yield server
    finally:
        server.api.close()
        process.stop()


@pytest.fixture(scope="session")
def server(tmp_path_factory) -> Iterator[Server]:
    with _running(tmp_path_factory.mktemp("e2e-server")) as server:
        yield server


@pytest.fixture(scope="session")
def clip_server(tmp_path_factory) -> Iterator[Server]:
    """A server started after every clip of ``vase_pilot`` was pre-rendered into its cache
    (a copy of the run's pre-rendered clips, tests/shared.py)."""
    data_dir = tmp_path_factory.mktemp("e2e-clip-server")
    shutil.copytree(vase_pilot_clips(tmp_path_factory), data_dir / "clips")
    with _running(data_dir) as server:
        server.clip_size = (640, 480)  # the renderer's default size
        yield server


#: The 3-D clips of ``kinova_clip_server``: small and with few frames, so that they render in
#: a fraction of the full size's time (the server finds them through the same settings).
SMALL_CLIPS = {"AFS_CLIP_WIDTH": "160", "AFS_CLIP_HEIGHT": "120", "AFS_CLIP_MOVE_FRAMES": "2"}


@pytest.fixture(scope="session")
def kinova_clip_server(tmp_path_factory) -> Iterator[Server]:
    """A server started after every clip of ``kinova_delivery`` (PyBullet, 3-D) was
    pre-rendered, once per test session, at the small size of ``SMALL_CLIPS``."""
    from app.config import Settings
    from app.render import prerender_domain, render_settings
    from app.study.protocol import load_protocol

    data_dir = tmp_path_factory.mktemp("e2e-kinova-clip-server")
    protocol = load_protocol("kinova_delivery")
    options = Settings(**{name[4:].lower(): value for name, value in SMALL_CLIPS.items()})
    settings = render_settings(protocol.queries.highlight_side_effects,
                               **options.clip_options())
    prerender_domain(protocol.domain.load(), data_dir / "clips", settings=settings,
                     jobs=1, progress=False)
    with _running(data_dir, env=SMALL_CLIPS) as server:
        server.clip_size = (settings.width, settings.height)
        yield server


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


def fresh_folder(name: str) -> Path:
    """``tests/artifacts/<name>/``, emptied: where a test module puts its screenshots."""
    folder = ARTIFACTS.parent / name
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    return folder


def _open_page(browser, width: int, height: int):
    context = browser.new_context(viewport={"width": width, "height": height},
                                  reduced_motion="no-preference")
    page = context.new_page()
    page.set_default_timeout(60_000)  # generous: a busy machine is slow, never wrong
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


#: axe-core, which the browser tests inject into the pages (tests/e2e/package-lock.json pins it).
AXE = Path(__file__).with_name("node_modules") / "axe-core" / "axe.min.js"


@pytest.fixture(scope="session")
def axe_source() -> str:
    if not AXE.exists():
        pytest.fail(f"axe-core is not installed: run `npm ci` in {AXE.parents[2]}")
    return AXE.read_text()
