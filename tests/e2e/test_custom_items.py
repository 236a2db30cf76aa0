"""A protocol's own questionnaire in a real browser, at a desktop and a phone size: demographics
after consent, an item of every type with an attention check, a reload that keeps every answer,
the decline, the screen-out and the time-out pages; axe-core finds nothing on any of them.

The time limit is driven by the session's recorded start, not by waiting: the test moves the
``started_at`` of the participant's stored state back (what the server's clock would show that
many minutes later), then the page's next request meets the limit.

Screenshots of each new kind of page go to ``tests/artifacts/custom_items/``.
"""

from __future__ import annotations

import copy
import io
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pandas as pd
import pytest
import yaml
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.db.engine import make_engine
from app.db.models import Participant
from app.study.protocol import PROTOCOL_DIR
from app.study.wording import OUTCOMES
from tests.e2e.conftest import fresh_folder
from tests.e2e.driver import answer_on_page, fill_item, make_bot, page_name, wait_for_step
from tests.e2e.test_walk import VIEWPORTS, axe_violations, open_viewport
from tests.study.test_custom_questionnaires import EVERY_TYPE

GOOD = {"comfort": 4, "effort": 2.5, "check_1": "Rarely", "liked": ["Clips", "Robot"],
        "hours": 12, "remarks": "Nothing more."}


def _protocol() -> dict:
    data = yaml.safe_load((PROTOCOL_DIR / "vase_pilot.yaml").read_text())
    data.update(id="custom_items_walk", formats=["approval"], rollout=False,
                custom_questionnaires=[copy.deepcopy(EVERY_TYPE)],
                screening={"screen_out_after": 1},
                completion={"code": "DONE", "no_consent": {"code": "NOCONSENT"},
                            "screened_out": {"code": "SCREENED"}})
    data["training"] = {"practice_queries": 1, "skippable": True,
                        "after_format": ["format_ratings"]}
    data["conditions"] = [{"name": "afs", "strategy": "afs", "budget": 2, "n_critical": 1}]
    data["questionnaires"] = {"after_consent": ["demographics", "experience"],
                              "after_condition": ["trust"]}
    return data


@pytest.fixture(scope="module")
def folder() -> Path:
    return fresh_folder("custom_items")


#: The timed protocol's limit (minutes) and its time-out code.
LIMIT, LATE = 30, "LATE"


def _timed_protocol() -> dict:
    data = _protocol()
    data.update(id="custom_items_timed", recruitment={"time_limit_minutes": LIMIT})
    data["completion"] = {**data["completion"], "timed_out": {"code": LATE}}
    return data


def _study(server, data: dict) -> int:
    stored = server.api.post("/api/protocols", content=yaml.safe_dump(data),
                             headers={"Content-Type": "application/yaml"})
    assert stored.status_code == 201, stored.text
    study = server.api.post("/api/studies", json={"protocol": stored.json()["id"]})
    assert study.status_code == 201, study.text
    return study.json()["id"]


@pytest.fixture(scope="module")
def study_id(server) -> int:
    return _study(server, _protocol())


@pytest.fixture(scope="module")
def timed_study_id(server) -> int:
    return _study(server, _timed_protocol())


def _started_minutes_ago(server, token: str, minutes: float) -> None:
    """Move the session's start back, as if ``minutes`` had passed since its first step."""
    engine = make_engine(f"sqlite:///{server.data_dir / 'study.db'}")
    try:
        with Session(engine) as session, session.begin():
            participant = session.scalars(select(Participant).where(
                Participant.token == token)).one()
            start = datetime.now(UTC) - timedelta(minutes=minutes)
            participant.state = {**participant.state, "started_at": start.isoformat()}
    finally:
        engine.dispose()


def _participant(server, study_id: int) -> dict:
    response = server.api.post(f"/api/studies/{study_id}/participants", json={})
    assert response.status_code == 201, response.text
    return response.json()[0]


def _check_page(page, axe_source: str, folder: Path, name: str) -> None:
    violations = axe_violations(page, axe_source)
    assert not violations, f"{name}: {violations}"
    page.screenshot(path=str(folder / f"{name}.png"), full_page=True)


def _reload_keeps_answers(page, step: dict) -> None:
    items = {i["id"]: i for i in step["questionnaire"]["items"]}
    for item_id, value in GOOD.items():
        fill_item(page, items[item_id], value)
    page.wait_for_function("() => Object.keys(localStorage).length > 0")
    page.reload()
    wait_for_step(page, step["step_id"])
    assert page.is_checked('#step input[name="comfort"][value="4"]')
    assert page.is_checked('#step input[name="check_1"][value="Rarely"]')
    assert page.is_checked('#step input[name="liked"][value="Robot"]')
    assert not page.is_checked('#step input[name="liked"][value="Questions"]')
    assert page.input_value("#item-hours-input") == "12"
    assert page.input_value("#item-remarks-input") == "Nothing more."
    assert "13 of 20 characters" in page.inner_text("#item-remarks")
    assert page.get_attribute("#item-hours-input", "inputmode") == "numeric"


@pytest.mark.parametrize("viewport", list(VIEWPORTS))
def test_every_item_type_and_each_ending_in_the_browser(server, browser, study_id, folder,
                                                        axe_source, viewport):  # noqa: F811
    context, page = open_viewport(browser, viewport)
    try:
        # Declining consent: the page says so, with the NOCONSENT code.
        declined = _participant(server, study_id)
        page.goto(declined["url"])
        wait_for_step(page, server.step(declined["token"])["step_id"])
        _check_page(page, axe_source, folder, f"{viewport}-consent")
        page.click('#step [data-action="decline"]')
        page.wait_for_selector('#step[data-kind="done"]')
        assert OUTCOMES["no_consent"] in page.inner_text("#step")
        assert "NOCONSENT" in page.inner_text("#step")
        _check_page(page, axe_source, folder, f"{viewport}-done-no_consent")

        # A whole session: demographics, every item type (kept across a reload), completion.
        walker = _participant(server, study_id)
        token = walker["token"]
        bot = make_bot("vase_pilot", seed=4)
        page.goto(walker["url"])
        seen: set[str] = set()
        for _ in range(200):
            step = server.step(token)
            wait_for_step(page, step["step_id"])
            name = page_name(step)
            if step["kind"] == "done":
                break
            if name in ("questionnaire-demographics", "questionnaire-experience"):
                _check_page(page, axe_source, folder, f"{viewport}-{name}")
            if name == "questionnaire-experience":
                _reload_keeps_answers(page, step)
                answer_on_page(page, step, {"answers": GOOD})
            else:
                answer_on_page(page, step, bot.answer(step))
            seen.add(name)
        else:
            raise AssertionError("the session did not end")
        assert {"questionnaire-demographics", "questionnaire-experience"} <= seen
        assert "Thank you" in page.inner_text("#step") and "DONE" in page.inner_text("#step")
        _check_page(page, axe_source, folder, f"{viewport}-done-completed")

        # A failed attention check ends the session as screened out.
        screened = _participant(server, study_id)
        page.goto(screened["url"])
        for _ in range(3):
            step = server.step(screened["token"])
            wait_for_step(page, step["step_id"])
            body = ({"answers": {**GOOD, "check_1": "Always"}}
                    if page_name(step) == "questionnaire-experience" else bot.answer(step))
            answer_on_page(page, step, body)
        page.wait_for_selector('#step[data-kind="done"]')
        assert OUTCOMES["screened_out"] in page.inner_text("#step")
        _check_page(page, axe_source, folder, f"{viewport}-done-screened_out")
        assert not page.js_errors
    finally:
        context.close()


@pytest.mark.parametrize("viewport", list(VIEWPORTS))
def test_the_time_left_and_the_time_out_in_the_browser(server, browser, timed_study_id, folder,
                                                       axe_source, viewport):  # noqa: F811
    context, page = open_viewport(browser, viewport)
    try:
        late = _participant(server, timed_study_id)
        token, bot = late["token"], make_bot("vase_pilot", seed=5)
        page.goto(late["url"])
        consent = server.step(token)
        wait_for_step(page, consent["step_id"])
        assert page.is_hidden("#time-left")  # plenty of time: nothing shown
        answer_on_page(page, consent, {"ack": True})
        # Four minutes left: every step says so.
        _started_minutes_ago(server, token, LIMIT - 4)
        page.reload()
        step = server.step(token)
        assert step["kind"] == "questionnaire" and 0 < step["time_left_seconds"] <= 4 * 60
        wait_for_step(page, step["step_id"])
        page.wait_for_selector("#time-left:not([hidden])")
        assert page.inner_text("#time-left") == "Time left: 4 min"
        _check_page(page, axe_source, folder, f"{viewport}-time-left")
        # The limit passes while the page is open: its answer meets the time-out.
        _started_minutes_ago(server, token, LIMIT + 1)
        answer_on_page(page, step, bot.answer(step))
        page.wait_for_selector('#step[data-kind="done"]')
        text = page.inner_text("#step")
        assert OUTCOMES["timed_out"] in text and LATE in text
        assert page.is_hidden("#time-left")
        _check_page(page, axe_source, folder, f"{viewport}-done-timed_out")
        assert not page.js_errors
        # In the exports: timed out, and the answer that came too late is not kept.
        participants = pd.read_csv(io.StringIO(server.export(timed_study_id, "participants")))
        row = participants.set_index("participant").loc[late["id"]]
        assert (row["outcome"], bool(row["completed"])) == ("timed_out", False)
        answers = pd.read_csv(io.StringIO(server.export(timed_study_id, "questionnaires")))
        assert late["id"] not in set(answers["participant"])
    finally:
        context.close()
