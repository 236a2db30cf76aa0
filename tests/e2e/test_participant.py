"""The participant's pages in a real browser, from the participant link to the thank-you page."""

from __future__ import annotations

import csv
import io
import json
import time

from tests.e2e.driver import (
    answer_on_page,
    make_bot,
    page_name,
    screenshot,
    settle_requests,
    wait_for_step,
)


def _rows(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


#: Each drawn clip on the page (no clips were rendered): its action and what it says it shows.
DRAWN_MOVES = """() => [...document.querySelectorAll('#step .stage figure.clip[data-action]')]
  .filter((f) => f.querySelector('svg.grid-picture'))
  .map((f) => ({ action: f.dataset.action, desc: f.querySelector('svg desc').textContent }))"""


def _check_drawn_moves(page, step: dict) -> int:
    """The page's drawing of each move ends where the server says it does (``outcomes``)."""
    query = step["query"]
    drawn = page.evaluate(DRAWN_MOVES)
    for move in drawn:
        if move["action"] not in ("up", "down", "left", "right"):
            continue
        x, y = query["outcomes"][move["action"]]["cell"]
        if [x, y] == query["state"]["cell"]:
            assert "stays where it is" in move["desc"], (move, query["outcomes"])
        else:
            assert f"to column {x + 1}, row {y + 1}" in move["desc"], (move, query["outcomes"])
    return len(drawn)


def _no_horizontal_scroll(page) -> None:
    width = page.evaluate("document.documentElement.scrollWidth")
    viewport = page.viewport_size["width"]
    assert width <= viewport, f"the page is {width} px wide in a {viewport} px viewport"
    outside = page.evaluate("""(w) => [...document.querySelectorAll('#step button')]
        .filter((b) => b.offsetParent !== null)
        .filter((b) => { const r = b.getBoundingClientRect(); return r.left < 0 || r.right > w; })
        .map((b) => b.textContent)""", viewport)
    assert not outside, f"buttons outside the viewport: {outside}"


def test_complete_kinova_delivery_by_clicking(server, page, artifacts):
    """The whole kinova_delivery protocol through the page, every format answered by clicking
    (and every third step by keyboard); the database holds every answer."""
    participant = server.new_participant("kinova_delivery")
    token = participant["token"]
    bot = make_bot("kinova_delivery", seed=3, skip_rate=0.1)
    page.goto(participant["url"])
    sent: dict[int, dict] = {}  # step_id -> the query answer the page posted
    n_items = 0
    seen: set[str] = set()
    formats_by: dict[str, set[str]] = {"click": set(), "keyboard": set()}
    drawn = 0  # moves the page drew itself (no clips here), checked against the server's
    started = time.monotonic()
    for i in range(2000):
        step = server.step(token)
        wait_for_step(page, step["step_id"])
        name = page_name(step)
        if name not in seen:
            seen.add(name)
            screenshot(page, artifacts, f"desktop-{name}")
        if step["kind"] == "done":
            break
        if step["kind"] == "query":
            drawn += _check_drawn_moves(page, step)
        body = bot.answer(step)
        keyboard = i % 3 == 2 and step["kind"] != "questionnaire"
        posted = answer_on_page(page, step, body, keyboard=keyboard)
        if step["kind"] == "query":
            sent[step["step_id"]] = posted
            if not posted.get("skip"):
                formats_by["keyboard" if keyboard else "click"].add(step["query"]["format"])
        elif step["kind"] == "questionnaire":
            n_items += len(posted["answers"])
    else:
        raise AssertionError("the session did not end")
    elapsed = time.monotonic() - started
    print(f"\nkinova_delivery through the browser: {i} steps, {len(sent)} queries, "
          f"{elapsed:.1f} s")
    assert not page.js_errors
    assert "Thank you" in page.inner_text("#step")
    assert page.inner_text("#progress-text") == "Finished"
    formats = {"approval", "correction", "ranking", "dam"}
    assert formats <= formats_by["click"], formats_by
    assert formats_by["keyboard"], "no format was answered by keyboard"
    assert drawn > 10, drawn
    for expected in ("consent", "instructions", "tutorial-approval", "query-approval-training",
                     "query-dam-condition", "questionnaire-nasa_tlx", "questionnaire-rosas",
                     "questionnaire-trust", "questionnaire-alignment",
                     "questionnaire-format_ratings", "questionnaire-closing", "rollout", "done"):
        assert expected in seen, f"never saw a {expected} page"

    responses = [r for r in _rows(server.export(participant["study_id"], "responses"))
                 if int(r["participant"]) == participant["id"]]
    assert len(responses) == len(sent)
    for row in responses:
        posted = sent[int(row["step_id"])]
        if posted.get("skip"):
            assert row["skipped"] == "True"
        else:
            assert json.loads(row["answer"]) == posted, row
    questionnaires = [r for r in _rows(server.export(participant["study_id"], "questionnaires"))
                      if int(r["participant"]) == participant["id"]]
    assert len(questionnaires) == n_items


def test_vase_pilot_training_shows_every_format(server, page, artifacts):
    """The six formats of vase_pilot (a grid domain, annotated formats, Skip) in training."""
    participant = server.new_participant("vase_pilot")
    token = participant["token"]
    bot = make_bot("vase_pilot", seed=5, skip_rate=0.2)
    page.goto(participant["url"])
    seen, answered = set(), 0
    while True:
        step = server.step(token)
        if step["phase"] != "training":
            break
        wait_for_step(page, step["step_id"])
        name = page_name(step)
        if name not in seen:
            seen.add(name)
            screenshot(page, artifacts, f"vase-{name}")
        posted = answer_on_page(page, step, bot.answer(step), keyboard=answered % 2 == 1)
        answered += step["kind"] == "query"
    assert not page.js_errors
    for fmt in ("approval", "annotated_approval", "correction", "annotated_correction",
                "ranking", "dam"):
        assert f"query-{fmt}-training" in seen
        assert f"tutorial-{fmt}" in seen
    responses = [r for r in _rows(server.export(participant["study_id"], "responses"))
                 if int(r["participant"]) == participant["id"]]
    assert len(responses) == answered == 30
    assert posted is not None


def test_reload_and_reopen_return_to_the_same_step(server, browser, page):
    participant = server.new_participant()
    token = participant["token"]
    bot = make_bot("kinova_delivery")
    page.goto(participant["url"])
    # consent, instructions, the first tutorial, a practice question and its feedback
    while (step := server.step(token))["kind"] != "query" or step["step_id"] < 7:
        wait_for_step(page, step["step_id"])
        answer_on_page(page, step, bot.answer(step))
    wait_for_step(page, step["step_id"])
    assert step["kind"] == "query"
    page.reload()
    wait_for_step(page, step["step_id"])
    assert page.get_attribute("#step", "data-kind") == "query"
    # A closed tab: a new browser context (nothing stored in the browser) opens the link again.
    context = browser.new_context()
    try:
        again = context.new_page()
        again.goto(participant["url"])
        wait_for_step(again, step["step_id"])
        assert again.get_attribute("#step", "data-format") == step["query"]["format"]
    finally:
        context.close()
    assert server.step(token)["step_id"] == step["step_id"]


def test_double_click_submits_once(server, page):
    participant = server.new_participant()
    token = participant["token"]
    posts: list[str] = []
    page.on("request", lambda r: posts.append(r.url) if r.method == "POST" else None)
    page.goto(participant["url"])
    wait_for_step(page, 1)
    page.dblclick('#step [data-action="agree"]')
    wait_for_step(page, 2)
    settle_requests(page, "double-click-consent")
    assert len(posts) == 1
    assert server.step(token)["step_id"] == 2
    bot = make_bot("kinova_delivery")
    while (step := server.step(token))["kind"] != "query":
        wait_for_step(page, step["step_id"])
        answer_on_page(page, step, bot.answer(step))
    wait_for_step(page, step["step_id"])
    posts.clear()
    page.dblclick('#step [data-answer="yes"]')
    wait_for_step(page, step["step_id"] + 1)
    settle_requests(page, "double-click-answer")
    assert len(posts) == 1
    responses = [r for r in _rows(server.export(participant["study_id"], "responses"))
                 if int(r["participant"]) == participant["id"]]
    assert len(responses) == 1


def test_lost_connection_is_retried_until_it_is_back(server, page, artifacts):
    participant = server.new_participant()
    # The first load fails: a message and a Retry button, never a blank page.
    page.route("**/api/session/*/step", lambda route: route.abort("internetdisconnected"))
    page.goto(participant["url"])
    notice = page.locator("#notice")
    notice.get_by_role("button", name="Retry").wait_for()
    assert "connection" in notice.inner_text()
    assert page.inner_text("#step").strip()
    page.unroute("**/api/session/*/step")
    wait_for_step(page, 1)  # tried again by itself
    assert notice.inner_text() == ""
    # An answer that cannot be sent: the step stays, with the message, and goes by itself.
    page.route("**/api/session/*/step/*", lambda route: route.abort("internetdisconnected"))
    page.click('#step [data-action="agree"]')
    notice.get_by_role("button", name="Retry").wait_for()
    assert "could not be sent" in notice.inner_text()
    assert page.get_attribute("#step", "data-kind") == "consent"
    assert page.locator('#step [data-action="agree"]').is_enabled()
    screenshot(page, artifacts, "desktop-connection-lost")
    page.unroute("**/api/session/*/step/*")
    wait_for_step(page, 2)
    assert server.step(participant["token"])["step_id"] == 2
    # The server's 503 (its database is away): the same answer again after Retry-After.
    unavailable = []

    def once_unavailable(route):
        if unavailable:
            route.continue_()
            return
        unavailable.append(route.request.post_data)
        route.fulfill(status=503, headers={"Retry-After": "1"}, content_type="application/json",
                      body='{"detail": "the database cannot be reached just now"}')

    page.route("**/api/session/*/step/*", once_unavailable)
    step = server.step(participant["token"])  # the demographics questionnaire
    answer_on_page(page, step, make_bot("kinova_delivery").answer(step))
    assert len(unavailable) == 1
    assert server.step(participant["token"])["step_id"] == 3
    assert not page.js_errors


def test_unanswered_questionnaire_is_not_sent(server, page, artifacts):
    participant = server.new_participant()
    token = participant["token"]
    bot = make_bot("kinova_delivery")
    page.goto(participant["url"])
    # The first questionnaire of rating scales only (demographics, after consent, has other
    # item types and an optional item).
    while not ((step := server.step(token))["kind"] == "questionnaire" and all(
            item["type"] == "scale" for item in step["questionnaire"]["items"])):
        wait_for_step(page, step["step_id"])
        answer_on_page(page, step, bot.answer(step))
    wait_for_step(page, step["step_id"])
    first = step["questionnaire"]["items"][0]
    page.check(f'#step input[name="{first["id"]}"][value="{int(first["min"])}"]')
    page.click('#step button[type="submit"]')
    errors = page.locator("#step .form-errors")
    assert "not answered" in errors.inner_text()
    assert page.locator("#step .item.is-invalid").count() == len(step["questionnaire"]["items"]) - 1
    screenshot(page, artifacts, "desktop-questionnaire-missing-answers")
    assert server.step(token)["step_id"] == step["step_id"]


def test_phone_width_360(server, phone_page, artifacts):
    """At 360 px nothing scrolls sideways and every button is on the screen."""
    page = phone_page
    participant = server.new_participant()
    token = participant["token"]
    bot = make_bot("kinova_delivery", seed=1)
    page.goto(participant["url"])
    seen: set[str] = set()
    while True:
        step = server.step(token)
        if step["phase"] != "training":
            break
        wait_for_step(page, step["step_id"])
        _no_horizontal_scroll(page)
        name = page_name(step)
        if name not in seen:
            seen.add(name)
            screenshot(page, artifacts, f"phone-{name}")
        answer_on_page(page, step, bot.answer(step))
    assert {"query-correction-training", "query-ranking-training", "query-dam-training",
            "questionnaire-nasa_tlx"} <= seen
    assert not page.js_errors


def test_prerendered_clips_play_with_replay(clip_server, page, artifacts):
    """With the study's clips pre-rendered before the server starts, the dialog shows them
    (two for Ranking); Replay restarts them."""
    participant = clip_server.new_participant("vase_pilot")
    token = participant["token"]
    bot = make_bot("vase_pilot")
    page.goto(participant["url"])
    for fmt, n_clips in (("approval", 1), ("ranking", 2)):
        step = clip_server.step(token)
        while step["kind"] != "query" or step["query"]["format"] != fmt:
            wait_for_step(page, step["step_id"])
            answer_on_page(page, step, bot.answer(step))
            step = clip_server.step(token)
        wait_for_step(page, step["step_id"])
        images = page.locator("#step img.clip-image")
        assert images.count() == n_clips
        for i in range(n_clips):
            page.wait_for_function("(img) => img.complete && img.naturalWidth > 0",
                                   arg=images.nth(i).element_handle())
        screenshot(page, artifacts, f"desktop-query-{fmt}-with-clip")
        first = images.first.get_attribute("src")
        page.keyboard.press("r")  # picks Replay; Enter presses it
        assert images.first.get_attribute("src") == first
        page.keyboard.press("Enter")
        assert images.first.get_attribute("src") == f"{first}#replay-1"
        answer_on_page(page, step, bot.answer(step))
    assert not page.js_errors


def test_standard_and_weighted_tlx(server, page, artifacts):
    """A protocol asking the 0-100 TLX (sliders in steps of 5) and the 15 pairwise comparisons
    of weighted TLX: both pages are answered through the page and accepted."""
    import yaml

    from app.study.protocol import PROTOCOL_DIR

    data = yaml.safe_load((PROTOCOL_DIR / "kinova_delivery.yaml").read_text())
    data["id"] = "kinova_weighted_tlx"
    data["tlx"] = {"scale": 100, "weighted": True}
    data["training"].update(practice_queries=1,
                            after_format=["format_ratings", "nasa_tlx", "nasa_tlx_weights"])
    (server.data_dir / "protocols" / "kinova_weighted_tlx.yaml").write_text(yaml.safe_dump(data))
    participant = server.new_participant("kinova_weighted_tlx")
    token = participant["token"]
    bot = make_bot("kinova_delivery", seed=2)
    page.goto(participant["url"])
    asked: dict[str, dict] = {}
    while len(asked) < 2:
        step = server.step(token)
        wait_for_step(page, step["step_id"])
        qid = (step.get("questionnaire") or {}).get("id")
        if qid in ("nasa_tlx", "nasa_tlx_weights"):
            screenshot(page, artifacts, f"desktop-questionnaire-{qid}-{step['step_id']}")
            if qid == "nasa_tlx":
                assert page.locator("#step input[type=range]").count() == 6
            else:
                assert page.locator("#step input[type=radio]").count() == 30
        body = bot.answer(step)
        answer_on_page(page, step, body)
        if qid in ("nasa_tlx", "nasa_tlx_weights"):
            asked[qid] = body["answers"]
    rows = [r for r in _rows(server.export(participant["study_id"], "questionnaires"))
            if int(r["participant"]) == participant["id"]]
    for qid, answers in asked.items():
        got = {r["item"]: float(r["value"]) for r in rows if r["instrument"] == qid}
        assert got == answers
    assert not page.js_errors


def test_a_stale_tab_moves_to_the_current_step(server, browser, page):
    """Two tabs on one link: answering in the one left behind (409) shows the current step."""
    participant = server.new_participant()
    page.goto(participant["url"])
    wait_for_step(page, 1)
    context = browser.new_context()
    try:
        other = context.new_page()
        other.goto(participant["url"])
        wait_for_step(other, 1)
        answer_on_page(other, server.step(participant["token"]), {"ack": True})
        step = server.step(participant["token"])  # the demographics questionnaire
        answer_on_page(other, step, make_bot("kinova_delivery").answer(step))  # now at 3
    finally:
        context.close()
    page.click('#step [data-action="agree"]')  # an answer to step 1, long gone: 409
    wait_for_step(page, 3)
    assert "out of date" in page.inner_text("#status")
    assert server.step(participant["token"])["step_id"] == 3
