"""A study in German, walked through the page at a desktop and a phone size: every kind of page
(consent, instructions, each format's tutorial, practice and its feedback, each query format,
every shipped questionnaire, rollout, done) says ``lang="de"``, shows none of the English
catalogue's interface words, and axe-core finds nothing; a screenshot of each in
``tests/artifacts/language/``.

The protocol is ``vase_pilot`` with ``language: de``, its own texts in German (they stay as the
protocol writes them) and every shipped questionnaire scheduled.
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
from tests.e2e.conftest import fresh_folder
from tests.e2e.driver import answer_on_page, make_bot, page_name, wait_for_step
from tests.e2e.test_walk import VIEWPORTS, axe_violations, open_viewport, shot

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


@pytest.fixture(scope="module")
def language_folder() -> Path:
    return fresh_folder("language")


@pytest.mark.parametrize("viewport", list(VIEWPORTS))
def test_a_german_study_is_german_on_every_page(clip_server, browser, axe_source,
                                                language_folder, viewport):
    server = clip_server
    (server.data_dir / "protocols" / f"{PROTOCOL}.yaml").write_text(
        yaml.safe_dump(german_protocol(), allow_unicode=True))
    participant = server.new_participant(PROTOCOL)
    token = participant["token"]
    bot = make_bot(str(server.data_dir / "protocols" / f"{PROTOCOL}.yaml"), seed=3)
    english = english_words()
    context, page = open_viewport(browser, viewport)
    seen: set[str] = set()
    questionnaires: set[str] = set()
    found: dict[str, list] = {}
    leaks: dict[str, list[str]] = {}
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
                assert page.get_attribute("html", "lang") == "de"
                if page.locator("#step details.rules").count():  # its words count too
                    page.locator("#step details.rules summary").first.click()
                text = page.evaluate(VISIBLE_TEXT)
                shown = [p.pattern for p in english if p.search(text)]
                if shown:
                    leaks[name] = shown
                found[name] = axe_violations(page, axe_source)
                shot(page, language_folder, f"{viewport}-{name}")
            if kind == "done":
                break
            answer_on_page(page, step, bot.answer(step))
        else:
            raise AssertionError("the session did not end")
    finally:
        (language_folder / f"axe-{viewport}.json").write_text(json.dumps(found, indent=1))
        context.close()
    assert not page.js_errors
    for fmt in ("approval", "annotated_approval", "correction", "annotated_correction",
                "ranking", "dam"):
        assert f"query-{fmt}-training" in seen and f"feedback-{fmt}" in seen, fmt
        assert f"tutorial-{fmt}" in seen, fmt
    assert {"consent", "rollout", "done"} <= seen, seen
    assert questionnaires == set(PLACEMENT), questionnaires
    assert not leaks, json.dumps(leaks, indent=1, ensure_ascii=False)
    violations = {name: v for name, v in found.items() if v}
    assert not violations, json.dumps(violations, indent=1)
