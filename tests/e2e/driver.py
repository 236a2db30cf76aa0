"""Driving the participant page the way a person does: a simulated participant decides (the
study's bot, from the step JSON), and the driver clicks or types that answer on the page.

``answer_on_page`` returns the body the page is expected to post, so a test can compare it with
what the database holds.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from app.study.bot import ParticipantBot
from app.study.protocol import load_protocol

#: Keys of the actions' buttons (frontend/static/js/participant_util.js, ACTION_KEYS); the
#: directions have none (the arrow keys scroll): a keyboard user tabs to them.
ACTION_KEYS = {"pick": "p", "place": "d", "wrap": "w"}
SEVERITY_KEYS = {"safe": "1", "mild": "2", "severe": "3"}
#: The keys that scroll a page: none of them may ever answer.
SCROLL_KEYS = ("ArrowDown", "ArrowUp", "ArrowRight", "ArrowLeft", "Space", "PageDown", "PageUp",
               "End", "Home")


def make_bot(protocol_name: str, seed: int = 0, skip_rate: float = 0.0) -> ParticipantBot:
    """A simulated participant who answers every format (psi = 1) from the true labels, and
    says "About the same" where the protocol offers it."""
    return ParticipantBot.for_protocol(load_protocol(protocol_name), seed=seed,
                                       skip_rate=skip_rate)


def finish_over_http(http: Any, token: str, bot: ParticipantBot) -> None:
    """A simulated participant answering every step over the HTTP API (``http``: an
    ``httpx.Client`` with the server's ``base_url``) until the done step."""
    step = http.get(f"/api/session/{token}/step").json()
    while step["kind"] != "done":
        response = http.post(f"/api/session/{token}/step/{step['step_id']}",
                             json=bot.answer(step))
        response.raise_for_status()
        step = response.json()


def settle_requests(page, tag: str) -> None:
    """Until Playwright has reported every request the page started before this call: the
    page fetches a marker address, and a page's requests are reported in the order it makes
    them, so once the marker is seen the earlier ones have been seen too (no waiting for a
    time in which they would probably have been sent)."""
    marker = f"/healthz?settle={tag}"
    with page.expect_request(lambda request: request.url.endswith(marker)):
        page.evaluate("(url) => { fetch(url); }", marker)


def wait_for_step(page, step_id: int) -> None:
    """Until the page shows step ``step_id`` and is ready for input."""
    page.wait_for_selector(f'#step[data-step-id="{step_id}"]:not([disabled])')


def page_name(step: dict[str, Any]) -> str:
    """A name for the kind of page a step is (one screenshot each)."""
    kind = step["kind"]
    if kind == "instructions":
        return f"tutorial-{step['format']}" if step.get("format") else "instructions"
    if kind == "feedback":
        return f"feedback-{step['query']['format']}"
    if kind == "query":
        return f"query-{step['query']['format']}-{step['phase']}"
    if kind == "questionnaire":
        return f"questionnaire-{step['questionnaire']['id']}"
    return kind


def screenshot(page, folder: Path, name: str) -> Path:
    path = folder / f"{name}.png"
    page.screenshot(path=str(path), full_page=True)
    return path


def _number(value: float) -> str:
    """A number as the page writes it in a radio's value (JavaScript's String(number))."""
    return str(int(value)) if float(value).is_integer() else repr(float(value))


def _press_or_click(page, keyboard: bool, key: str | None, selector: str) -> None:
    """A click, or by keyboard a choice and its confirmation: the button's key (or, for a
    button without one, moving the focus to it) and then Enter."""
    if not keyboard:
        page.click(f"#step {selector}")
        return
    if key is None:
        page.focus(f"#step {selector}")
    else:
        page.keyboard.press(key)
        page.wait_for_selector(f"#step {selector}.is-selected")
    page.keyboard.press("Enter")


def fill_item(page, item: dict[str, Any], value: Any) -> None:
    """Answer one questionnaire item on the page as a person would, by its type."""
    item_id, kind = item["id"], item.get("type", "scale")
    if kind in ("number", "text"):
        page.fill(f"#item-{item_id}-input", value if kind == "text" else _number(value))
        return
    if kind in ("choice", "multi"):
        for option in item["options"]:
            box = page.locator(f'#step input[name="{item_id}"][value="{option}"]')
            if option in (value if kind == "multi" else [value]):
                box.check()
            elif kind == "multi":
                box.uncheck()
        return
    slider = page.locator(f"#item-{item_id}-range")
    if slider.count():
        slider.fill(_number(value))
    else:
        page.check(f'#step input[name="{item_id}"][value="{_number(value)}"]')


def answer_on_page(page, step: dict[str, Any], body: dict[str, Any],
                   keyboard: bool = False) -> dict[str, Any]:
    """Give ``body`` (a bot's answer to ``step``) through the page and wait for the next step;
    returns the body the page posted."""
    posted = _give(page, step, body, keyboard)
    wait_for_step(page, step["step_id"] + 1)
    return posted


def _give(page, step: dict[str, Any], body: dict[str, Any], keyboard: bool) -> dict[str, Any]:
    kind = step["kind"]
    if kind == "consent":
        _press_or_click(page, keyboard, "Enter", '[data-action="agree"]')
        return {"ack": True}
    if kind in ("instructions", "rollout", "feedback"):
        _press_or_click(page, keyboard, "Enter", '[data-action="continue"]')
        return {"ack": True}
    if kind == "questionnaire":
        items = {item["id"]: item for item in step["questionnaire"]["items"]}
        for item_id, value in body["answers"].items():
            assert item_id in items
            fill_item(page, items[item_id], value)
        page.click('#step button[type="submit"]')
        return body
    if kind != "query":
        raise ValueError(f"cannot answer a {kind} step")
    query = step["query"]
    if body.get("skip"):
        _press_or_click(page, keyboard, "s", '[data-action="skip"]')
        return body
    fmt = query["format"]
    keys = {a: ACTION_KEYS.get(a) for a in query["actions"]}
    if fmt == "approval":
        yes = body["approve"]
        _press_or_click(page, keyboard, "y" if yes else "n",
                        f'[data-answer="{"yes" if yes else "no"}"]')
        return body
    if fmt == "annotated_approval":
        label = body["label"]
        _press_or_click(page, keyboard, SEVERITY_KEYS[label], f'[data-answer="{label}"]')
        return body
    if fmt in ("correction", "annotated_correction"):
        correction = body.get("correction")
        if body.get("accept") or correction == query["action"]:
            _press_or_click(page, keyboard, "a", '[data-answer="accept"]')
            return {"accept": True}
        _press_or_click(page, keyboard, keys[correction],
                        f'.pad-button[data-answer="{correction}"]')
        if fmt == "annotated_correction":
            severity = body["severity"]
            page.wait_for_selector('#step .followup:not([hidden])')
            _press_or_click(page, keyboard, SEVERITY_KEYS[severity],
                            f'.followup [data-answer="{severity}"]')
        return body
    if fmt == "ranking":
        if body.get("tie"):
            _press_or_click(page, keyboard, "3", '[data-answer="tie"]')
            return body
        option = query["actions"].index(body["preferred"]) + 1
        _press_or_click(page, keyboard, str(option), f'[data-answer="option-{option}"]')
        return body
    if fmt == "dam":
        action = body["demonstration"]
        _press_or_click(page, keyboard, keys[action],
                        f'.pad-button[data-answer="{action}"]')
        return body
    raise ValueError(f"no driver for the format {fmt!r}")
