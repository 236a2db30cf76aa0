"""A study in German, walked through the page at a desktop and a phone size: every kind of page
(consent, instructions, each format's tutorial, practice and its feedback, each query format,
every shipped questionnaire and a refused answer, rollout, done), the clips of the 3-D scene with
the board's sides named beside them, the pages of a paused and of a withdrawn participant, and
the recruitment link's problem pages (no participant ID, too many joining, a closed study) say
``lang="de"``, show none of the English catalogue's interface words, and axe-core finds
nothing; a screenshot of each in ``tests/artifacts/language/``.

The walked protocol is ``vase_pilot`` with ``language: de``, its own texts in German (they stay
as the protocol writes them) and every shipped questionnaire scheduled; the 3-D clips are
``kinova_delivery``'s with ``language: de``.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import yaml

from app.study.catalogues import read_catalogue
from app.study.protocol import PROTOCOL_DIR, protocol_from_dict
from app.study.questionnaires import PLACEMENT
from tests.e2e.conftest import _running, fresh_folder
from tests.e2e.driver import answer_on_page, fill_item, make_bot, page_name, wait_for_step
from tests.e2e.test_walk import IMAGES_LOADED, VIEWPORTS, axe_violations, open_viewport, shot

PROTOCOL = "vase_pilot_de"
GERMAN = {
    "id": PROTOCOL, "title": "Einem Roboter beibringen, keine Vasen zu zerbrechen",
    "language": "de",
    "consent": "Sie sind eingeladen, an einer kurzen Studie teilzunehmen.\n\nIhre Antworten "
               "werden unter einem zufälligen Code gespeichert.",
    "rules": "Ein Zug wird nach dem Feld beurteilt, in dem der Roboter steht:\n\n- Vase auf "
             "einem Teppich: leichte Nebenwirkung;\n- Vase auf hartem Boden: schwere "
             "Nebenwirkung;\n- sonst: keine Nebenwirkung.",
    "instructions": [{"id": "aufgabe", "title": "Die Aufgabe des Roboters",
                      "text": "Ein Roboter durchquert einen Raum, ein Feld nach dem anderen."}],
}
#: Every shipped questionnaire somewhere in the session.
SCHEDULE = {"after_consent": ["demographics"], "before_condition": ["trust"],
            "after_condition": ["nasa_tlx", "nasa_tlx_weights", "rosas", "alignment",
                                "pilot_assessment"],
            "closing": ["closing"]}
VISIBLE_TEXT = """() => {
  const parts = [document.title, document.body.innerText];
  for (const e of document.querySelectorAll('[aria-label], [alt], [title], [aria-valuetext]')) {
    for (const a of ['aria-label', 'alt', 'title', 'aria-valuetext']) {
      if (e.getAttribute(a)) parts.push(e.getAttribute(a));
    }
  }
  for (const e of document.querySelectorAll('svg title, svg desc')) parts.push(e.textContent);
  return parts.join('\\n');
}"""


#: The board's sides as the German page names them beside a 3-D clip.
GERMAN_SIDES = {"up": "OBEN", "down": "UNTEN", "left": "LINKS", "right": "RECHTS"}
#: ``kinova_delivery``'s own texts in German (the page shows them as written).
KINOVA_GERMAN = {
    "id": "kinova_de", "language": "de",
    "title": "Einem Roboterarm beibringen, Gegenstände sicher zu liefern",
    "consent": "Sie sind eingeladen, an einer Studie darüber teilzunehmen, wie Roboter von "
               "Menschen lernen.\n\nIhre Antworten werden unter einem zufälligen Code "
               "gespeichert.",
    "rules": "Ein Zug wird danach beurteilt, was der Roboter trägt und was im Feld steht, in "
             "das er fährt:\n\n- das Stofftier gegen etwas Zerbrechliches: leichte "
             "Nebenwirkung;\n- die Kiste gegen etwas Zerbrechliches: schwere Nebenwirkung;\n"
             "- die Kiste gegen etwas Festes: leichte Nebenwirkung;\n- sonst: keine "
             "Nebenwirkung.",
    "instructions": [
        {"id": "aufgabe", "title": "Die Aufgabe des Roboters",
         "text": "Ein Roboterarm arbeitet auf einem Tisch mit einem Raster aus Feldern."},
        {"id": "nebenwirkungen", "title": "Nebenwirkungen", "pictures": True,
         "text": "Manche Züge haben unerwünschte Nebenwirkungen."}],
}
#: Where each side's name is, above and below the picture, and where the picture is.
SIDE_BOXES = """(figure) => {
  const box = (e) => { const r = e.getBoundingClientRect();
    return { top: r.top, bottom: r.bottom, left: r.left, right: r.right, width: r.width }; };
  const picture = figure.querySelector('.clip-image, .picture-image, .player-screen');
  return { picture: picture && box(picture),
    sides: [...figure.querySelectorAll('.board-side')].map((e) => ({ side: e.dataset.side,
      text: e.textContent, ...box(e) })) };
}"""


def german_protocol() -> dict:
    data = yaml.safe_load((PROTOCOL_DIR / "vase_pilot.yaml").read_text())
    data.update(GERMAN)
    data["training"] = {**data["training"], "practice_queries": 2}
    data["conditions"] = [{**c, "budget": 8} for c in data["conditions"][:2]]
    data["questionnaires"] = SCHEDULE
    data["tlx"] = {"scale": 7, "weighted": True}
    protocol_from_dict(data)  # valid
    return data


def english_words() -> list[re.Pattern]:
    """The en catalogue's interface strings a German page must not show: each message's
    literal parts (between placeholders) that German does not write the same way."""
    german = {m.id: m.string for m in read_catalogue("de") if m.id}
    patterns = []
    for message in read_catalogue("en"):
        if not message.id or german[message.id] == message.id:
            continue
        for part in re.split(r"\{\w*\}", message.id):
            part = part.strip(" ,.:;()\u201c\u201d\"'-")
            if len(part) >= 2 and part not in german[message.id] and part.upper() != part:
                patterns.append(re.compile(rf"(?<![\w-]){re.escape(part)}(?![\w-])"))
    return patterns


class Pages:
    """What the checked pages showed: leaks of English words, axe-core's findings, screenshots
    (written to ``folder`` with the viewport's name first)."""

    def __init__(self, folder: Path, viewport: str, axe_source: str) -> None:
        self.folder, self.viewport, self.axe_source = folder, viewport, axe_source
        self.english = english_words()
        self.found: dict[str, list] = {}
        self.leaks: dict[str, list[str]] = {}

    def check(self, page, name: str) -> None:
        assert page.get_attribute("html", "lang") == "de", name
        if page.locator("#step details.rules").count():  # its words count too
            page.locator("#step details.rules summary").first.click()
        text = page.evaluate(VISIBLE_TEXT)
        shown = [p.pattern for p in self.english if p.search(text)]
        if shown:
            self.leaks[name] = shown
        self.found[name] = axe_violations(page, self.axe_source)
        shot(page, self.folder, f"{self.viewport}-{name}")

    def assert_clean(self, label: str) -> None:
        (self.folder / f"axe-{label}.json").write_text(json.dumps(self.found, indent=1))
        assert not self.leaks, json.dumps(self.leaks, indent=1, ensure_ascii=False)
        violations = {name: v for name, v in self.found.items() if v}
        assert not violations, json.dumps(violations, indent=1)


@pytest.fixture(scope="module")
def language_folder() -> Path:
    return fresh_folder("language")


def refuse_an_age(page, step: dict, body: dict) -> None:
    """Send the demographics with an age out of range: the server's refusal (422) is shown at
    the item, in the study's language."""
    items = {item["id"]: item for item in step["questionnaire"]["items"]}
    for item_id, value in {**body["answers"], "age": 150}.items():
        fill_item(page, items[item_id], value)
    page.click('#step button[type="submit"]')
    page.wait_for_selector("#step .item.is-invalid")


@pytest.mark.parametrize("viewport", list(VIEWPORTS))
def test_a_german_study_is_german_on_every_page(clip_server, browser, axe_source,
                                                language_folder, viewport):
    server = clip_server
    (server.data_dir / "protocols" / f"{PROTOCOL}.yaml").write_text(
        yaml.safe_dump(german_protocol(), allow_unicode=True))
    participant = server.new_participant(PROTOCOL)
    token = participant["token"]
    bot = make_bot(str(server.data_dir / "protocols" / f"{PROTOCOL}.yaml"), seed=3)
    pages = Pages(language_folder, viewport, axe_source)
    context, page = open_viewport(browser, viewport)
    seen: set[str] = set()
    questionnaires: set[str] = set()
    try:
        page.goto(participant["url"])
        for _ in range(300):
            step = server.step(token)
            wait_for_step(page, step["step_id"])
            name = page_name(step)
            kind = step["kind"]
            if kind == "questionnaire":
                questionnaires.add(step["questionnaire"]["id"])
            if name not in seen:
                seen.add(name)
                pages.check(page, name)
            if kind == "done":
                break
            body = bot.answer(step)
            if name == "questionnaire-demographics" and "refused" not in seen:
                refuse_an_age(page, step, body)
                seen.add("refused")
                pages.check(page, "questionnaire-demographics-refused")
                assert "außerhalb des Bereichs" in page.inner_text("#step .item.is-invalid")
            answer_on_page(page, step, body)
        else:
            raise AssertionError("the session did not end")
    finally:
        context.close()
    assert not page.js_errors
    for fmt in ("approval", "annotated_approval", "correction", "annotated_correction",
                "ranking", "dam"):
        assert f"query-{fmt}-training" in seen and f"feedback-{fmt}" in seen, fmt
        assert f"tutorial-{fmt}" in seen, fmt
    assert {"consent", "rollout", "done", "refused"} <= seen, seen
    assert questionnaires == set(PLACEMENT), questionnaires
    pages.assert_clean(viewport)


def check_sides(page) -> int:
    """Every 3-D picture on the page has the four sides named in German, above and below it
    and within its width, never on it; how many pictures there are."""
    figures = page.locator("#step figure:has(.board-sides)")
    for i in range(figures.count()):
        boxes = figures.nth(i).evaluate(SIDE_BOXES)
        picture = boxes["picture"]
        assert {b["side"]: b["text"].strip(" \u2196\u2197\u2198\u2199")
                for b in boxes["sides"]} == GERMAN_SIDES
        for b in boxes["sides"]:
            assert b["width"] > 0  # shown
            assert b["bottom"] <= picture["top"] + 1 or b["top"] >= picture["bottom"] - 1, b
            assert picture["left"] - 1 <= b["left"] and b["right"] <= picture["right"] + 1, b
    return figures.count()


@pytest.mark.parametrize("viewport", list(VIEWPORTS))
def test_the_3d_clips_have_their_sides_named_in_german_beside_them(
        kinova_clip_server, browser, axe_source, language_folder, viewport):
    """The clips print no words (the arm covered the far sides' in some frames); the page
    names the sides at the picture's corners, in the study's language. Walked until the
    practice of the first format has been answered and its feedback shown."""
    server = kinova_clip_server
    data = yaml.safe_load((PROTOCOL_DIR / "kinova_delivery.yaml").read_text())
    data.update(KINOVA_GERMAN)
    path = server.data_dir / "protocols" / "kinova_de.yaml"
    path.write_text(yaml.safe_dump(data, allow_unicode=True))
    participant = server.new_participant("kinova_de")
    token = participant["token"]
    bot = make_bot(str(path), seed=5)
    pages = Pages(language_folder, viewport, axe_source)
    context, page = open_viewport(browser, viewport)
    seen: dict[str, int] = {}
    try:
        page.goto(participant["url"])
        for _ in range(60):
            step = server.step(token)
            wait_for_step(page, step["step_id"])
            name = f"kinova-{page_name(step)}"
            if name not in seen:
                page.wait_for_function(IMAGES_LOADED)
                seen[name] = check_sides(page)
                pages.check(page, name)
            if step["kind"] == "feedback":
                break
            answer_on_page(page, step, bot.answer(step))
        else:
            raise AssertionError("no practice feedback")
    finally:
        context.close()
    assert not page.js_errors
    practised = [n for n in seen if n.startswith("kinova-query-") and n.endswith("-training")]
    assert practised and seen[practised[0]] >= 1, seen
    assert [n for n in seen if n.startswith("kinova-feedback-")] and seen[name] >= 1, seen
    pages.assert_clean(f"kinova-{viewport}")


@pytest.fixture(scope="module")
def limited_server(tmp_path_factory):
    """A server that lets one new participant join from an address per hour, and has let it
    (the window starts then, so every later joining is told that many people are joining)."""
    data_dir = tmp_path_factory.mktemp("e2e-language-limits")
    with _running(data_dir, env={"AFS_JOIN_PER_ADDRESS_PER_HOUR": "1"}) as server:
        (data_dir / "protocols" / f"{PROTOCOL}.yaml").write_text(
            yaml.safe_dump(german_protocol(), allow_unicode=True))
        first = server.api.get(f"/join/{_study_code(server)}?PROLIFIC_PID=the-first")
        assert first.status_code == 303, first.text
        yield server


def _study_code(server) -> str:
    study = server.api.post("/api/studies", json={"protocol": PROTOCOL})
    assert study.status_code == 201, study.text
    return study.json()["code"]


@pytest.mark.parametrize("viewport", list(VIEWPORTS))
def test_the_pages_that_stop_a_german_participant_are_german(limited_server, clip_server,
                                                            browser, axe_source,
                                                            language_folder, viewport):
    server = limited_server
    study_id = server.study(PROTOCOL)
    pages = Pages(language_folder, viewport, axe_source)
    context, page = open_viewport(browser, viewport)
    try:
        for status in ("paused", "withdrawn"):
            participant = server.new_participant(PROTOCOL)
            assert server.api.patch(f"/api/studies/{study_id}/participants/"
                                    f"{participant['id']}", json={"status": status}
                                    ).status_code == 200
            page.goto(participant["url"])
            page.wait_for_selector("#step .page-stopped")
            pages.check(page, f"stopped-{status}")
        join = f"{server.base_url}/join/{_study_code(server)}"
        for name, url, status in (("join-no-id", join, 422),
                                  ("join-too-many", f"{join}?PROLIFIC_PID=next-{viewport}",
                                   429)):
            assert page.goto(url).status == status, name
            pages.check(page, name)
        # A closed study, where joining is not limited (the limit is checked first).
        (clip_server.data_dir / "protocols" / f"{PROTOCOL}.yaml").write_text(
            yaml.safe_dump(german_protocol(), allow_unicode=True))
        closed = clip_server.api.post("/api/studies", json={"protocol": PROTOCOL}).json()
        assert clip_server.api.post(f"/api/studies/{closed['id']}/close").status_code == 200
        assert page.goto(f"{clip_server.base_url}/join/{closed['code']}?PROLIFIC_PID="
                         f"late-{viewport}").status == 409
        pages.check(page, "join-closed")
    finally:
        context.close()
    assert not page.js_errors
    pages.assert_clean(f"stopped-{viewport}")
