"""A protocol's own questionnaire in a real browser, at a desktop and a phone size: demographics
after consent, an item of every type with an attention check, a reload that keeps every answer,
the decline and the screen-out pages; axe-core finds nothing on any of them.

Screenshots of each new kind of page go to ``tests/artifacts/custom_items/``.
"""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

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


@pytest.fixture(scope="module")
def study_id(server) -> int:
    stored = server.api.post("/api/protocols", content=yaml.safe_dump(_protocol()),
                             headers={"Content-Type": "application/yaml"})
    assert stored.status_code == 201, stored.text
    study = server.api.post("/api/studies", json={"protocol": stored.json()["id"]})
    assert study.status_code == 201, study.text
    return study.json()["id"]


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
