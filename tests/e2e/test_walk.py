"""A whole session through the page, at a desktop size and a phone size, checking on every step
what issue 13 asks of a study's dialogs.

One walk per viewport of ``vase_pilot`` (every format, practice feedback, three sessions, their
rollouts and the closing comparison; its top-down clips at their full size) and of
``kinova_delivery`` (the 3-D clips of PyBullet, pre-rendered small to keep the test fast), each
with every clip pre-rendered. On every step: the progress bar never goes back nor jumps more
than 5 %; every clip and still the step names is an image (decoded: its frames, its size, not a
blank) and the page shows those images, never its own drawing of the grid; on the first page
of each kind: no scroll key changes the step, axe-core finds nothing, a screenshot; on every
question: the clip and the answers are on the screen together and no clip is drawn larger than
it is.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest
from PIL import Image, ImageChops

from tests.e2e.conftest import fresh_folder
from tests.e2e.driver import (
    SCROLL_KEYS,
    answer_on_page,
    make_bot,
    page_name,
    settle_requests,
    wait_for_step,
)

VIEWPORTS = {"desktop": (1280, 800), "phone": (360, 740)}
PROTOCOL = "vase_pilot"
#: The walked protocols and the server fixture with their clips pre-rendered.
WALKS = {"vase_pilot": "clip_server", "kinova_delivery": "kinova_clip_server"}
MIN_CLIP_BYTES = 500  # a real picture of the scene; a blank or broken file is smaller
MAX_JUMP = 5.0  # percent of the bar per step

#: Every clip on the page and every answer button: on the screen? larger than the picture?
LAYOUT = """() => {
  const vw = window.innerWidth, vh = window.innerHeight;
  const shown = (e) => e.offsetParent !== null;
  const inView = (e) => { const r = e.getBoundingClientRect();
    return r.width > 0 && r.top >= -0.5 && r.left >= -0.5 && r.bottom <= vh + 0.5
      && r.right <= vw + 0.5; };
  const clips = [...document.querySelectorAll(
    '#step .stage .clip-image, #step .stage .grid-picture')].filter(shown);
  const answers = [...document.querySelectorAll('#step [data-answer]')].filter(shown);
  const images = [...document.querySelectorAll('#step img')].filter(shown);
  return {
    clips: clips.length,
    clipsOut: clips.filter((c) => !inView(c)).map((c) => c.outerHTML.slice(0, 80)),
    answersOut: answers.filter((b) => !inView(b)).map((b) => b.dataset.answer),
    tooLarge: images.filter((i) => i.naturalWidth < i.getBoundingClientRect().width - 0.5)
      .map((i) => [i.src, i.naturalWidth, i.getBoundingClientRect().width]),
    scrollWidth: document.documentElement.scrollWidth,
  };
}"""
IMAGES_LOADED = """() => [...document.querySelectorAll('#step img')]
  .every((i) => i.complete && i.naturalWidth > 0)"""
FRAMES = "() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)))"


@pytest.fixture(scope="module")
def walk_folder() -> Path:
    return fresh_folder("walk")


def shot(page, folder: Path, name: str) -> None:
    """What the participant sees first (the viewport, not the whole page)."""
    page.screenshot(path=str(folder / f"{name}.png"))


def axe_violations(page, axe_source: str) -> list[dict]:
    if not page.evaluate("() => typeof window.axe !== 'undefined'"):
        page.add_script_tag(content=axe_source)
    return page.evaluate("""async () => (await axe.run(document)).violations.map((v) => ({
        id: v.id, impact: v.impact, help: v.help,
        nodes: v.nodes.slice(0, 3).map((n) => n.target.join(' '))}))""")


def open_viewport(browser, name: str):
    width, height = VIEWPORTS[name]
    phone = name == "phone"
    context = browser.new_context(viewport={"width": width, "height": height},
                                  has_touch=phone, is_mobile=phone,
                                  reduced_motion="no-preference")
    page = context.new_page()
    page.set_default_timeout(60_000)  # generous: a busy machine is slow, never wrong
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.js_errors = errors
    return context, page


def check_scroll_keys(page, server, token: str, step: dict) -> None:
    """Every scroll key, with the focus on the page's first answer button and then on its
    title, sends no answer: the page's requests are recorded while the keys are pressed and
    until every request they could have started has been reported (an answer's POST starts in
    the key's own handler)."""
    button = page.locator("#step [data-answer], #step [data-action='agree'], "
                          "#step [data-action='continue'], #step button[type='submit']").first
    posts: list[str] = []

    def record(request) -> None:
        if request.method == "POST":
            posts.append(request.url)

    page.on("request", record)
    try:
        for focus in (button, page.locator("#step .step-title").first):
            focus.focus()
            for key in SCROLL_KEYS:
                page.keyboard.press(key)
        settle_requests(page, f"scroll-keys-{step['step_id']}")
    finally:
        page.remove_listener("request", record)
    assert not posts, f"a scroll key answered {step['step_id']}: {posts}"
    assert page.get_attribute("#step", "data-step-id") == str(step["step_id"])
    assert server.step(token)["step_id"] == step["step_id"], f"a scroll key answered {step}"
    page.evaluate("window.scrollTo(0, 0)")


def step_pictures(step: dict) -> tuple[list[str | None], list[str | None]]:
    """The clips (moves) and stills a step names."""
    if step["kind"] in ("query", "feedback"):
        query = step["query"]
        stills = [query["still"]] if query["format"] == "dam" else []
        return list(query["clips"].values()), stills
    if step["kind"] == "rollout":
        return step["rollout"]["clips"], step["rollout"]["stills"]
    if step["kind"] == "questionnaire":
        runs = list((step.get("rollouts") or {}).values())
        return [c for r in runs for c in r["clips"]], [s for r in runs for s in r["stills"]]
    if step["kind"] == "instructions":
        pictures = step.get("pictures") or []
        return ([p["url"] for p in pictures if p["duration_ms"] > 0],
                [p["url"] for p in pictures if p["duration_ms"] == 0])
    return [], []


def check_picture(server, url: str | None, moving: bool, decoded: dict[str, str]) -> None:
    """``url`` is a picture of the clip size: a clip has frames that differ (something moves),
    a still one frame; neither is a blank. Each address is fetched and decoded once."""
    assert url, "a step without its picture's address (the page would draw the grid)"
    if url in decoded:
        return
    response = server.api.get(url)
    assert response.status_code == 200, (url, response.status_code)
    assert len(response.content) >= MIN_CLIP_BYTES, (url, len(response.content))
    with Image.open(io.BytesIO(response.content)) as image:
        assert image.format in ("WEBP", "PNG", "GIF"), (url, image.format)
        assert image.size == server.clip_size, (url, image.size, server.clip_size)
        frames = []
        for index in range(getattr(image, "n_frames", 1)):
            image.seek(index)
            frames.append(image.convert("RGB"))
    low, high = zip(*frames[0].getextrema(), strict=True)
    assert max(high) - min(low) > 32, f"{url}: a blank picture"
    if moving:
        assert len(frames) >= 2, f"{url}: a clip of one frame"
        assert any(ImageChops.difference(frames[0], f).getbbox() for f in frames[1:]), (
            f"{url}: nothing moves in the clip")
    else:
        assert len(frames) == 1, f"{url}: a still of {len(frames)} frames"
    decoded[url] = image.format


#: The pictures the page shows in the step, once every image on it has loaded (a player may
#: change its image meanwhile): their addresses and sizes, and its own drawings of the grid.
PAGE_PICTURES = """() => {
  const images = [...document.querySelectorAll('#step img')];
  if (!images.every((i) => i.complete && i.naturalWidth > 0)) return null;
  return {
    images: images.map((i) => ({ src: new URL(i.src).pathname, width: i.naturalWidth,
      height: i.naturalHeight })),
    drawn: document.querySelectorAll('#step svg.grid-picture').length,
  };
}"""


def check_clips(page, server, step: dict, decoded: dict[str, str]) -> None:
    """Every picture of the step is a decoded image of the clip size, and the page shows them
    as images (a clip that failed to load would be replaced by the page's drawing)."""
    clips, stills = step_pictures(step)
    for url in clips:
        check_picture(server, url, True, decoded)
    for url in stills:
        check_picture(server, url, False, decoded)
    if not clips and not stills:
        return
    shown = page.wait_for_function(PAGE_PICTURES).json_value()
    assert not shown["drawn"], f"step {step['step_id']}: the page drew the grid itself"
    assert shown["images"], (f"step {step['step_id']} ({page_name(step)}): no picture on the "
                             f"page of {len(clips)} clips and {len(stills)} stills")
    names = set(clips) | set(stills)
    for image in shown["images"]:
        assert (image["width"], image["height"]) == server.clip_size, (image, server.clip_size)
        assert image["src"].split("#")[0] in names, (image, names)


def check_layout(page, name: str, kind: str) -> None:
    page.wait_for_function(IMAGES_LOADED)
    page.evaluate(FRAMES)
    layout = page.evaluate(LAYOUT)
    width = page.viewport_size["width"]
    assert layout["scrollWidth"] <= width, f"{name}: the page scrolls sideways"
    assert not layout["tooLarge"], f"{name}: pictures drawn larger than they are {layout}"
    if kind == "query":
        assert layout["clips"], f"{name}: no clip"
        assert not layout["clipsOut"], f"{name}: a clip is off the screen {layout}"
        assert not layout["answersOut"], f"{name}: answers off the screen {layout}"


def check_rules(page, rules: str) -> None:
    panel = page.locator("#step details.rules")
    assert panel.count() == 1, "no Rules panel"
    panel.locator("summary").click()
    first_line = rules.strip().splitlines()[0].strip()
    assert first_line in panel.inner_text()
    panel.locator("summary").click()


def check_reload_keeps_ticks(page, step: dict, body: dict) -> None:
    """Tick every item but the last, reload: the ticks are still there."""
    kept = dict(list(body["answers"].items())[:-1])
    for item_id, value in kept.items():
        slider = page.locator(f"#item-{item_id}-range")
        text = str(int(value)) if float(value).is_integer() else repr(float(value))
        if slider.count():
            slider.fill(text)
        else:
            page.check(f'#step input[name="{item_id}"][value="{text}"]')
    page.reload()
    wait_for_step(page, step["step_id"])
    for item_id, value in kept.items():
        slider = page.locator(f"#item-{item_id}-range")
        text = str(int(value)) if float(value).is_integer() else repr(float(value))
        if slider.count():
            assert slider.input_value() == text
        else:
            assert page.is_checked(f'#step input[name="{item_id}"][value="{text}"]'), item_id
    last = list(body["answers"])[-1]
    assert not page.locator(f'#step input[name="{last}"]:checked').count()


def check_player(page) -> None:
    """Pause, step back to the start, forward and back: the counter follows."""
    player = page.locator("#step [data-player]").first
    play = player.locator("[data-player-action='play']")
    if play.inner_text().strip().endswith("Pause"):
        play.click()
    back = player.locator("[data-player-action='back']")
    while back.is_enabled():
        back.click()
    counter = player.locator(".player-counter")
    assert counter.inner_text().startswith("Start")
    total = counter.inner_text().split("(")[1].split()[0]
    forward = player.locator("[data-player-action='forward']")
    forward.click()
    forward.click()
    assert counter.inner_text() == f"Move 2 of {total}"
    back.click()
    assert counter.inner_text() == f"Move 1 of {total}"


@pytest.mark.parametrize("viewport", list(VIEWPORTS))
@pytest.mark.parametrize("protocol_name", list(WALKS))
def test_a_whole_session(request, browser, axe_source, walk_folder, protocol_name, viewport):
    from app.study.protocol import load_protocol

    protocol = load_protocol(protocol_name)
    rules = protocol.rules
    server = request.getfixturevalue(WALKS[protocol_name])
    participant = server.new_participant(protocol_name)
    token = participant["token"]
    bot = make_bot(protocol_name, seed=7, skip_rate=0.1)
    decoded: dict[str, str] = {}  # picture address -> its format, once decoded
    context, page = open_viewport(browser, viewport)
    seen: set[str] = set()
    found: dict[str, list] = {}
    progress: list[tuple[int, float]] = []
    ties = reloads = 0
    try:
        page.goto(participant["url"])
        for i in range(400):
            step = server.step(token)
            wait_for_step(page, step["step_id"])
            value = float(page.eval_on_selector("#progress", "p => p.value"))
            if progress:
                before = progress[-1][1]
                assert value >= before, f"the bar went back at {step['step_id']}: {progress}"
                assert value - before <= MAX_JUMP + 1e-6, f"a jump at {step['step_id']}"
            progress.append((step["step_id"], value))
            name = page_name(step)
            kind = step["kind"]
            check_layout(page, name, kind)
            check_clips(page, server, step, decoded)
            if name not in seen:
                seen.add(name)
                found[name] = axe_violations(page, axe_source)
                shot(page, walk_folder, f"{protocol_name}-{viewport}-{name}")
                if kind != "done":
                    check_scroll_keys(page, server, token, step)
                if kind == "query" or (kind == "instructions" and step.get("format")):
                    check_rules(page, rules)
                if kind == "rollout":
                    check_player(page)
                if viewport == "phone":
                    assert not page.locator("kbd.key:visible").count(), f"key badges: {name}"
            if kind == "done":
                break
            body = bot.answer(step)
            # The ticks of rating scales survive a reload (the other item types: test_custom_items).
            scales = kind == "questionnaire" and all(
                item.get("type", "scale") == "scale" for item in step["questionnaire"]["items"])
            if scales and (reloads == 0 or step["rollouts"]):
                check_reload_keeps_ticks(page, step, body)
                reloads += 1
            if kind == "questionnaire" and step["rollouts"]:
                assert page.locator("#step .session-group [data-player]").count() == len(
                    step["rollouts"])
            ties += bool(body.get("tie"))
            answer_on_page(page, step, body, keyboard=kind == "query" and i % 3 == 0)
        else:
            raise AssertionError("the session did not end")
    finally:
        (walk_folder / f"axe-{protocol_name}-{viewport}.json").write_text(
            json.dumps(found, indent=1))
        context.close()
    assert not page.js_errors
    assert progress[-1][1] == 100
    for fmt in protocol.formats:
        assert f"query-{fmt}-training" in seen and f"feedback-{fmt}" in seen
    assert {"consent", "instructions", "rollout", "questionnaire-closing", "done"} <= seen
    assert reloads >= 2
    assert len([u for u in decoded if "/clips/" in u]) > 10, "too few pictures decoded"
    if protocol.queries.about_the_same:
        assert ties, "the bot never said About the same"
    rows = csv.DictReader(io.StringIO(server.export(participant["study_id"], "responses")))
    recorded = [json.loads(r["answer"]) for r in rows if int(r["participant"]) ==
                participant["id"] and r["answer"]]
    assert sum(answer == {"tie": True} for answer in recorded) == ties
    violations = {name: v for name, v in found.items() if v}
    assert not violations, json.dumps(violations, indent=1)


@pytest.mark.parametrize("status", ["paused", "withdrawn"])
def test_a_stopped_session_says_so_as_soon_as_the_page_loads(server, browser, axe_source,
                                                             walk_folder, status):
    participant = server.new_participant()
    response = server.api.patch(f"/api/studies/{participant['study_id']}/participants/"
                                f"{participant['id']}", json={"status": status})
    assert response.status_code == 200, response.text
    for viewport in VIEWPORTS:
        context, page = open_viewport(browser, viewport)
        try:
            page.goto(participant["url"])
            page.wait_for_selector('#step[data-kind="stopped"]')
            text = page.inner_text("#step")
            word = {"paused": "paused", "withdrawn": "ended"}[status]
            assert word in text and text.rstrip().endswith("."), text  # a whole sentence
            assert not page.locator("#step button").count()
            assert not page.inner_text("#notice").strip()
            assert axe_violations(page, axe_source) == []
            shot(page, walk_folder, f"{viewport}-stopped-{status}")
            assert not page.js_errors
        finally:
            context.close()


def test_instruction_pictures_are_shown_with_their_captions(clip_server, browser, axe_source,
                                                            walk_folder):
    """An instruction page with the renderer's pictures (InstructionsStep.pictures; the step
    is the server's, with two of its clips as pictures: vase_pilot's domain has none)."""
    server = clip_server
    participant = server.new_participant(PROTOCOL)
    token = participant["token"]
    bot = make_bot(PROTOCOL)
    step = server.step(token)
    while step["kind"] != "query":
        response = server.api.post(f"/api/session/{token}/step/{step['step_id']}",
                                   json=bot.answer(step))
        step = response.json()
    clip = next(iter(step["query"]["clips"].values()))
    pictures = [{"url": clip, "caption": "What a move looks like", "duration_ms": 2400},
                {"url": step["query"]["still"], "caption": "A still", "duration_ms": 0}]
    shown = {**step, "kind": "instructions", "title": "What the clips show", "text": "Look.",
             "format": None, "pictures": pictures}
    shown.pop("query")
    for viewport in VIEWPORTS:
        context, page = open_viewport(browser, viewport)
        try:
            page.route("**/api/session/*/step", lambda route: route.fulfill(
                status=200, content_type="application/json", body=json.dumps(shown)))
            page.goto(participant["url"])
            wait_for_step(page, step["step_id"])
            figures = page.locator("#step .tutorial-picture")
            assert figures.count() == 2
            captions = page.locator("#step .tutorial-picture figcaption").all_inner_texts()
            assert captions == ["A still", "What a move looks like"]  # stills, then clips
            check_layout(page, "pictures", "instructions")
            assert axe_violations(page, axe_source) == []
            shot(page, walk_folder, f"{viewport}-instructions-pictures")
            assert not page.js_errors
        finally:
            context.close()
