"""The experimenter console in a real browser: sign in, create a study and participants, watch a
simulated participant's progress appear while the page polls, download exports, open the
participant's detail and the analysis report.

The simulated participant is driven step by step from the test: at each new phase (training,
each condition, closing) it waits until the page shows that step before it answers, so the page
sees every phase however busy the machine is (it never has to catch a participant racing by).

Uses the session's server and chromium (``tests/e2e/conftest.py``); screenshots go to
``tests/artifacts/console/``.
"""

from __future__ import annotations

from pathlib import Path

import httpx
import pandas as pd
import pytest

from tests.api.conftest import make_bot
from tests.e2e.conftest import ADMIN_TOKEN, fresh_folder

#: How long the page may take to show a step (it polls every 2 s; a busy machine is slow).
SHOWN_MS = 60_000


@pytest.fixture(scope="module")
def shots() -> Path:
    return fresh_folder("console")


def _cell(page, participant_id: int, column: str) -> str:
    return page.inner_text(f'tr[data-participant="{participant_id}"] td[data-col="{column}"]')


def _wait_until_shown(page, participant_id: int, step: dict) -> list[str]:
    """Until the participants table shows ``step`` (its phase and its number) in the row of
    ``participant_id``; returns the lines of its "now" cell."""
    page.wait_for_function(
        """([pid, phase, hint]) => {
          const cell = document.querySelector(
            `tr[data-participant="${pid}"] td[data-col="now"]`);
          if (!cell) return false;
          const lines = cell.innerText.split("\\n");
          return lines[0].split(" · ")[0] === phase && lines[lines.length - 1] === hint;
        }""",
        arg=[participant_id, step["phase"], f"{step['kind']} · step {step['step_id']}"],
        timeout=SHOWN_MS)
    return _cell(page, participant_id, "now").splitlines()


def test_console_end_to_end(server, page, shots):
    page.on("dialog", lambda dialog: dialog.accept())
    # Without the token every console page sends the browser to the sign-in page.
    page.goto(f"{server.base_url}/console")
    page.wait_for_url("**/console/signin?next=/console")
    page.fill("#token", "not-the-token")
    page.click("#signin-form button[type=submit]")
    page.wait_for_selector("#signin-error:not([hidden])")
    page.screenshot(path=str(shots / "01-signin.png"))
    page.fill("#token", ADMIN_TOKEN)
    page.click("#signin-form button[type=submit]")
    page.wait_for_url(f"{server.base_url}/console")

    # A study from a protocol.
    page.wait_for_selector('tr[data-protocol="vase_pilot"]')
    page.screenshot(path=str(shots / "02-studies.png"), full_page=True)
    page.click('tr[data-protocol="vase_pilot"] button[data-action="create"]')
    page.wait_for_url("**/console/studies/*")
    study_id = int(page.url.rstrip("/").rsplit("/", 1)[1])
    page.wait_for_selector("#conditions tbody tr")
    assert "ri" in page.inner_text("#conditions")

    # Two participant links with a label.
    page.fill("#count", "2")
    page.fill("#label", "room-7")
    page.click("#add-participants button[type=submit]")
    page.wait_for_selector("#new-links-list li code")
    links = [c.inner_text() for c in page.query_selector_all("#new-links-list li code")]
    assert len(links) == 2 and all("/s/" in link for link in links)
    page.wait_for_selector("#participants tbody tr >> nth=1")
    rows = page.query_selector_all("#participants tbody tr")
    ids = [int(r.get_attribute("data-participant")) for r in rows]
    assert _cell(page, ids[0], "who") == "room-7"
    assert _cell(page, ids[0], "now").splitlines() == ["training", "consent · step 1"]
    assert page.inner_text("#balance-hint").startswith("Balanced")

    # The second participant is paused from the page.
    page.click(f'tr[data-participant="{ids[1]}"] button[data-action="pause"]')
    page.wait_for_function(
        f"""document.querySelector('tr[data-participant="{ids[1]}"] td[data-col="status"]')
            .textContent === 'paused'""")

    # A simulated participant answers through the API; the page shows its progress as it goes.
    # At each new phase or condition the participant waits until the page shows where it is.
    token = links[0].rsplit("/s/", 1)[1]
    bot = make_bot("vase_pilot", seed=5)
    seen_steps, seen_phases = set(), set()
    shown_at = None
    with httpx.Client(base_url=server.base_url, timeout=60) as http:
        step = http.get(f"/api/session/{token}/step").json()
        while step["kind"] != "done":
            where = (step["phase"], step["condition"])
            if where != shown_at:
                now = _wait_until_shown(page, ids[0], step)
                seen_steps.add(now[-1])
                if step["phase"] == "condition" and "condition" not in seen_phases:
                    page.screenshot(path=str(shots / "03-study-progress.png"), full_page=True)
                seen_phases.add(now[0].split(" · ")[0])
                shown_at = where
            response = http.post(f"/api/session/{token}/step/{step['step_id']}",
                                 json=bot.answer(step))
            assert response.status_code == 200, response.text
            step = response.json()
    page.wait_for_function(
        f"""document.querySelector('tr[data-participant="{ids[0]}"] td[data-col="status"]')
            .textContent === 'completed'""", timeout=SHOWN_MS)
    assert len(seen_steps) >= 4, seen_steps  # progress appeared step by step, without a reload
    assert {"training", "condition", "closing"} <= seen_phases, seen_phases
    assert _cell(page, ids[0], "progress") == "done"
    # a participant who finished can still be withdrawn (consent withdrawn afterwards)
    assert page.query_selector(f'tr[data-participant="{ids[0]}"] button[data-action="withdraw"]')
    assert _cell(page, ids[0], "last").splitlines()[0] != "–"
    page.screenshot(path=str(shots / "04-study-completed.png"), full_page=True)

    # Exports download from the page.
    with page.expect_download() as info:
        page.click('a[data-export="wide.csv"]')
    wide = pd.read_csv(info.value.path())
    assert len(wide) == 2 and set(wide["participant"]) == set(ids)
    done = wide.set_index("participant").loc[ids[0]]
    assert done["status"] == "completed" and done["afs_nse_penalty"] >= 0
    with page.expect_download() as info:
        page.click('a[data-export="questionnaires.csv"]')
    long = pd.read_csv(info.value.path())
    assert set(long["participant"]) == {ids[0]} and {"instrument", "item", "value"} <= set(
        long.columns)

    # The participant's detail: preference model, utilities, pictures of the learned NSEs.
    page.click(f'tr[data-participant="{ids[0]}"] td[data-col="id"] a')
    page.wait_for_selector("section.condition svg.plot")
    # Cells as the participants read them (1-based), a legend that is not cut, round ticks.
    assert "column " in page.inner_text("section.condition table.queries")
    assert "(0," not in page.inner_text("section.condition table.queries")
    legend = page.locator("section.condition .plot-legend").first
    assert "format asked, no answer" in legend.inner_text()
    for tick in page.locator("section.condition svg.plot text.tick").all_text_contents():
        assert len(tick.replace(".", "")) <= 4 or tick.startswith("1e"), tick
    assert len(page.query_selector_all("section.condition")) == 3
    assert len(page.query_selector_all("#preferences tbody tr")) == 6
    assert page.query_selector_all("section.condition .grid-figure svg")
    page.screenshot(path=str(shots / "05-participant.png"), full_page=True)

    # The analysis report.
    page.goto(f"{server.base_url}/console/studies/{study_id}/report")
    page.wait_for_selector("#report h2")
    assert "Across learning conditions" in page.inner_text("#report")
    assert page.query_selector_all("#report img.report-figure")
    page.screenshot(path=str(shots / "06-report.png"), full_page=True)
    with page.expect_download() as info:
        page.click("text=Download report.html")
    assert Path(info.value.path()).read_text().startswith("<!doctype html>")

    # Signing out closes the console again, also for a copy of the cookie.
    (cookie,) = [c["value"] for c in page.context.cookies() if c["name"] == "afs_admin"]
    page.click("#signout")
    page.wait_for_url("**/console/signin")
    page.goto(f"{server.base_url}/console/studies/{study_id}")
    page.wait_for_url("**/console/signin?next=**")
    assert not page.js_errors, page.js_errors
    copied = httpx.get(f"{server.base_url}/api/studies/{study_id}",
                       cookies={"afs_admin": cookie})
    assert copied.status_code == 403, copied.text
    # The exports refuse the browser now (no cookie) and a participant's token.
    assert httpx.get(f"{server.base_url}/api/studies/{study_id}/export/wide.csv").status_code \
        == 401
    as_participant = httpx.get(f"{server.base_url}/api/studies/{study_id}/export/wide.csv",
                               headers={"Authorization": f"Bearer {token}"})
    assert as_participant.status_code == 403


def test_a_banner_shows_while_the_database_is_away(server, page):
    study = server.api.post("/api/studies", json={"protocol": "vase_pilot"}).json()
    page.goto(f"{server.base_url}/console/signin")
    page.fill("#token", ADMIN_TOKEN)
    page.click("#signin-form button[type=submit]")
    page.wait_for_url(f"{server.base_url}/console")
    page.goto(f"{server.base_url}/console/studies/{study['id']}")
    page.wait_for_selector("#conditions tbody tr")
    assert page.locator("#connection-banner").count() == 0

    def unavailable(route):
        route.fulfill(status=503, headers={"Retry-After": "2"}, content_type="application/json",
                      body='{"detail": "the database cannot be reached just now"}')

    page.route(f"**/api/studies/{study['id']}", unavailable)
    banner = page.locator("#connection-banner")
    banner.wait_for()  # at the page's next poll
    assert "database" in banner.inner_text()
    page.unroute(f"**/api/studies/{study['id']}")
    banner.wait_for(state="detached")
