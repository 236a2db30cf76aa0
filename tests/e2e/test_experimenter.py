"""An experimenter's study from start to end, in the console only: a protocol made from a
template in the editor (its problems marked at their lines), previewed as a test participant,
a study created from it, two simulated Prolific participants recruited through /join, their
external IDs and completion codes in the console, the private and the research exports, and
the report. Screenshots go to ``tests/artifacts/experimenter/``."""

from __future__ import annotations

import io
import threading
import zipfile
from pathlib import Path

import httpx
import pandas as pd
import pytest

from tests.api.conftest import make_bot
from tests.e2e.conftest import ADMIN_TOKEN, fresh_folder
from tests.e2e.driver import finish_over_http, wait_for_step


@pytest.fixture(scope="module")
def shots() -> Path:
    return fresh_folder("experimenter")


def _sign_in(page, base_url: str) -> None:
    page.goto(f"{base_url}/console")
    page.wait_for_url("**/console/signin?next=/console")
    page.fill("#token", ADMIN_TOKEN)
    page.click("#signin-form button[type=submit]")
    page.wait_for_url(f"{base_url}/console")


def _edit(text: str, replacements: dict[str, str]) -> str:
    for old, new in replacements.items():
        assert old in text, old
        text = text.replace(old, new, 1)
    return text


def _open_editor(page, base_url: str, template: str) -> str:
    _sign_in(page, base_url)
    page.click(f'tr[data-protocol="{template}"] a[data-action="edit"]')
    page.wait_for_url("**/console/protocols/new?from=" + template)
    page.wait_for_function("document.querySelector('#source').value.length > 100")
    return page.input_value("#source")


def _short(name: str, base_url: str) -> dict[str, str]:
    """Edits that make vase_pilot a short study with other conditions and a completion code."""
    return {"id: vase_pilot": f"id: {name}",
            "practice_queries: 5": "practice_queries: 1",
            # Two conditions instead of three: AFS with two clusters, and a fixed format.
            """  - name: ri
    strategy: ri
    budget: 20
    n_critical: 2
    description: RI baseline (Ghosal et al. 2023), random states.
""": "",
            """  - name: afs_random_states
    strategy: afs_random_states
    budget: 20
    n_critical: 2
    description: AFS with random critical states (random Omega).""": """  - name: fixed_ranking
    strategy: afs_fixed_dam
    fixed_format: ranking
    budget: 4
    n_critical: 2
    description: AFS states, always Ranking.""",
            """    budget: 20
    n_critical: 2
    n_clusters: 3""": """    budget: 4
    n_critical: 2
    n_clusters: 2""",
            "after_condition: [alignment, pilot_assessment]": "after_condition: [alignment]",
            "code: null": "code: PAID2027",
            "url: null": f"url: {base_url}/?cc=PAID2027",
            "redirect_after_seconds: 5": "redirect_after_seconds: 1",
            "scheme: latin_square": "scheme: permutation"}


def _line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


def test_the_protocol_editor_marks_problems_at_their_lines(server, page, shots):
    template = _open_editor(page, server.base_url, "vase_pilot")
    assert template.startswith("# The paper's human-subjects pilot study")  # with its comments
    broken = _edit(template, {"id: vase_pilot": "id: editor_check", "budget: 20": "budget: -2",
                              "strategy: afs_random_states": "strategy: afs_random",
                              "after_condition: [alignment, pilot_assessment]":
                                  "after_condition: [alignment, format_ratings]"})
    page.fill("#source", broken)
    page.click("#save")
    page.wait_for_selector("#problems:not([hidden]) li")
    problems = page.inner_text("#problems")
    for needle, field in (("budget: -2", "conditions.0.budget"),
                          ("strategy: afs_random", "conditions.1.strategy"),
                          ("after_condition: [alignment, format_ratings]",
                           "questionnaires.after_condition")):
        line = _line_of(broken, needle)
        assert f"line {line} · {field}" in problems, problems
        mark = page.locator(f'#gutter .line[data-line="{line}"]')
        assert "bad" in mark.get_attribute("class") and field in mark.get_attribute("title")
    assert "nothing was saved" in page.inner_text("#status")
    page.click("#problems li >> nth=0 >> button")  # jumps to the line
    selected = page.evaluate("document.querySelector('#source').value.slice("
                             "document.querySelector('#source').selectionStart,"
                             "document.querySelector('#source').selectionEnd)")
    assert selected.strip() == "budget: -2"
    page.screenshot(path=str(shots / "01-editor-problems.png"), full_page=True)
    page.fill("#source", _edit(broken, {"budget: -2": "budget: 2",
                                        "strategy: afs_random\n": "strategy: afs_random_states\n",
                                        "[alignment, format_ratings]": "[alignment]"}))
    page.click("#check")
    page.wait_for_function(
        "document.querySelector('#status').textContent.startsWith('No problems')")
    assert page.locator("#gutter .line.bad").count() == 0
    page.click("#save")
    page.wait_for_selector("#saved:not([hidden])")
    assert page.inner_text("#saved-id") == "editor_check.v1"
    page.screenshot(path=str(shots / "02-editor-saved.png"), full_page=True)
    stored = server.api.get("/api/protocols/editor_check.v1").json()
    assert stored["based_on"] == "vase_pilot" and stored["protocol"]["conditions"][0]["budget"] == 2
    assert not page.js_errors, page.js_errors


def test_an_experimenter_runs_a_prolific_study_from_the_console(server, browser, page, shots):
    page.on("dialog", lambda dialog: dialog.accept())
    template = _open_editor(page, server.base_url, "vase_pilot")
    page.fill("#source", _edit(template, _short("prolific_run", server.base_url)))
    page.click("#save")
    page.wait_for_selector("#saved:not([hidden])")
    assert page.inner_text("#saved-id") == "prolific_run.v1"

    # Preview: a test participant's page opens in a new tab; walk its first pages there.
    with page.context.expect_page() as popup:
        page.click("#preview")
    preview = popup.value
    preview.wait_for_load_state()
    wait_for_step(preview, 1)
    assert "Consent" in preview.inner_text("#step") or preview.locator(
        '#step [data-action="agree"]').count() == 1
    preview.click('#step [data-action="agree"]')
    wait_for_step(preview, 2)
    preview.screenshot(path=str(shots / "03-preview-participant.png"), full_page=True)
    preview.close()
    assert not page.js_errors, page.js_errors

    # The study, from the saved version.
    page.click("#create-study")
    page.wait_for_url("**/console/studies/*")
    study_id = int(page.url.rstrip("/").rsplit("/", 1)[1])
    page.wait_for_selector("#conditions tbody tr")
    assert "fixed_ranking" in page.inner_text("#conditions")
    assert "code PAID2027" in page.inner_text("#settings")
    join_url = page.inner_text("#join-url")
    assert join_url.endswith("?PROLIFIC_PID=...")

    # A preview inside the study too: a test participant, not counted in the balance.
    with page.context.expect_page() as popup:
        page.click("#preview")
    popup.value.close()
    page.wait_for_selector("#participants tbody tr .badge.test")

    # Two simulated participants join through the recruitment link while the console watches.
    errors: list = []
    pids = ("5f1b2c3d4e5f60718293a4b5", "6a7b8c9d0e1f2a3b4c5d6e7f")
    bots = [threading.Thread(target=_join_and_finish, daemon=True,
                             args=(join_url.replace("...", pid), errors, seed))
            for seed, pid in enumerate(pids)]
    for bot in bots:
        bot.start()
    for bot in bots:  # each ends when its participant is done (or failed)
        bot.join(timeout=600)
    assert not any(bot.is_alive() for bot in bots), "a simulated participant never finished"
    assert not errors, errors
    page.wait_for_function("document.querySelectorAll('#participants code.completion-code')"
                           ".length === 2", timeout=60_000)
    table = page.inner_text("#participants")
    assert all(pid in table for pid in pids) and table.count("PAID2027") == 2
    _fits_1280(page)
    page.screenshot(path=str(shots / "04-study-recruited.png"), full_page=True)

    # Find a participant by external ID; filter by status.
    page.fill("#search", pids[1][:8])
    rows = page.locator("#participants tbody tr:not([hidden])")
    assert rows.count() == 1 and pids[1] in rows.inner_text()
    page.fill("#search", "")
    page.select_option("#filter-status", "completed")
    assert page.locator("#participants tbody tr:not([hidden])").count() == 2
    page.select_option("#filter-status", "")

    # The private export names them and their codes; the research zip does not.
    with page.expect_download() as info:
        page.click("#private-export")
    private = pd.read_csv(info.value.path()).set_index("external_id")
    assert set(private.index) == set(pids)
    assert set(private["completion_code"]) == {"PAID2027"}
    assert set(private["status"]) == {"completed"} and not private["is_test"].any()
    with page.expect_download() as info:
        page.click('a[data-export="all (zip)"]')
    with zipfile.ZipFile(info.value.path()) as archive:
        assert not any("private" in name for name in archive.namelist())
        wide = pd.read_csv(io.BytesIO(archive.read(f"study{study_id}/wide.csv")))
        assert not any(pid.encode() in archive.read(n) for n in archive.namelist()
                       for pid in pids)
    assert len(wide) == 2 and set(wide["participant"]) == set(private["participant"])

    # The report, of the two real participants (the test one is left out).
    page.click("#report-link")
    page.wait_for_selector("#report h2")
    assert page.inner_text("#status").startswith("2 participants")
    page.screenshot(path=str(shots / "05-report.png"), full_page=True)

    # A participant's done page shows the code, then goes to the completion URL.
    detail = server.api.get(f"/api/studies/{study_id}").json()["participants"]
    url = next(p["url"] for p in detail if p["external_id"] == pids[0])
    done = browser.new_context(viewport={"width": 1280, "height": 800}).new_page()
    done.goto(url)
    done.wait_for_selector(".completion-code")
    assert done.inner_text(".completion-code") == "PAID2027"
    done.screenshot(path=str(shots / "06-done-page.png"), full_page=True)
    done.wait_for_url(f"{server.base_url}/?cc=PAID2027", timeout=120_000)  # a hang guard
    done.context.close()
    assert not page.js_errors, page.js_errors


def test_a_preview_is_a_test_participant_left_out_and_deleted_in_bulk(server, page, shots):
    page.on("dialog", lambda dialog: dialog.accept())
    _sign_in(page, server.base_url)
    page.click('tr[data-protocol="kinova_delivery"] button[data-action="create"]')
    page.wait_for_url("**/console/studies/*")
    page.wait_for_selector("#conditions tbody tr")
    for _ in range(2):
        with page.context.expect_page() as popup:
            page.click("#preview")
        tab = popup.value
        tab.wait_for_load_state()
        wait_for_step(tab, 1)  # the participant's page, as a participant sees it
        tab.click('#step [data-action="agree"]')
        wait_for_step(tab, 2)
        tab.close()
    page.wait_for_function("document.querySelectorAll('#participants .badge.test').length === 2")
    page.wait_for_function("document.querySelector('#participants tbody tr td[data-col=now]')"
                           ".textContent.includes('step 2')")
    assert page.inner_text("#balance-hint").startswith("Balanced: every order has 0")
    page.screenshot(path=str(shots / "07-study-previews.png"), full_page=True)
    page.uncheck("#show-tests")
    assert page.locator("#participants tbody tr:not([hidden])").count() == 0
    page.check("#show-tests")
    with page.expect_download() as info:
        page.click('a[data-export="participants.csv"]')
    assert pd.read_csv(info.value.path()).empty  # left out of the research data
    page.check('#export-options input[name="include_test"]')
    with page.expect_download() as info:
        page.click('a[data-export="participants.csv"]')
    included = pd.read_csv(info.value.path())
    assert len(included) == 2 and included["is_test"].all()
    page.click("#delete-tests")
    page.wait_for_selector("#no-participants:not([hidden])")
    assert page.locator("#participants tbody tr").count() == 0
    assert not page.js_errors, page.js_errors


def _join_and_finish(link: str, errors: list, seed: int) -> None:
    """A Prolific participant: follows the study link, then answers every step over HTTP."""
    bot = make_bot("vase_pilot", seed=seed)
    try:
        with httpx.Client(base_url=link.split("/join/")[0], timeout=60) as http:
            landed = http.get(link, follow_redirects=False)
            assert landed.status_code == 303, landed.text
            finish_over_http(http, landed.headers["location"].rsplit("/s/", 1)[1], bot)
    except Exception as exc:  # noqa: BLE001 - reported by the test
        errors.append(exc)


def _fits_1280(page) -> None:
    """The participant table needs no horizontal scroll and every button is on screen."""
    width = page.evaluate("document.documentElement.clientWidth")
    assert page.evaluate("document.documentElement.scrollWidth") <= width
    box = page.locator("#participants").bounding_box()
    assert box["x"] + box["width"] <= width
    for button in page.locator("#participants tbody button").all():
        b = button.bounding_box()
        assert b["x"] + b["width"] <= box["x"] + box["width"] + 0.5, button.inner_text()
