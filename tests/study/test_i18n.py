"""The participant pages' catalogues: complete, current with the sources, and used.

A message without a translation, a catalogue behind the sources, a placeholder lost in a
translation or a page-script key with no message fails here.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from app.study.catalogues import extract, read_catalogue
from app.study.i18n import LANGUAGES, check_language, gettext_for, number, percent
from app.study.page_messages import MESSAGES, page_messages
from app.study.protocol import ProtocolError, load_protocol, protocol_from_dict
from app.study.questionnaires import PLACEMENT, get_questionnaire

ROOT = Path(__file__).resolve().parents[2]
SCRIPTS = sorted((ROOT / "frontend" / "static" / "js").glob("participant*.js"))
_PLACEHOLDER = re.compile(r"\{(\w*)\}")


@pytest.mark.parametrize("language", LANGUAGES)
def test_every_message_has_a_translation(language: str) -> None:
    catalog = read_catalogue(language)
    missing = [m.id for m in catalog if m.id and not m.string]
    fuzzy = [m.id for m in catalog if m.id and m.fuzzy]
    assert not missing and not fuzzy, (missing, fuzzy)
    assert len([m for m in catalog if m.id]) > 250


@pytest.mark.parametrize("language", LANGUAGES)
def test_translations_keep_their_placeholders(language: str) -> None:
    for message in read_catalogue(language):
        if message.id:
            assert sorted(_PLACEHOLDER.findall(message.string)) == sorted(
                _PLACEHOLDER.findall(message.id)), message.id


@pytest.mark.parametrize("language", LANGUAGES)
def test_catalogues_are_current_with_the_sources(language: str) -> None:
    """An extraction (``python -m app.study.catalogues``) would find nothing new or drop any."""
    extracted = {m.id for m in extract() if m.id}
    assert extracted >= set(MESSAGES.values())
    assert {m.id for m in read_catalogue(language) if m.id} == extracted


def test_the_page_scripts_look_up_only_keys_that_have_messages() -> None:
    used: set[str] = set()
    for script in SCRIPTS:
        used |= set(re.findall(r"\bt\(\"(\w+)\"", script.read_text()))
    # Keys passed through a table (HOWTO, SEVERITIES): quoted snake_case words in those files.
    assert used and used <= set(MESSAGES), used - set(MESSAGES)
    instructions = (ROOT / "frontend/static/js/participant_instructions.js").read_text()
    table = set(re.findall(r"\"([a-z_]+)\"", instructions.split("export function")[0]))
    assert table - {"pick_keys"} <= set(MESSAGES) | {"approval", "dam"}


def test_german_pages_and_questionnaires_are_german() -> None:
    de = page_messages("de")
    assert de.keys() == MESSAGES.keys()
    assert de["retry"] == "Erneut versuchen" and page_messages("en")["retry"] == "Retry"
    protocol = load_protocol("kinova_delivery")
    for qid in PLACEMENT:
        if qid == "nasa_tlx_weights" and not protocol.tlx.weighted:
            continue
        context = {"format": protocol.formats[0]}
        english = get_questionnaire(qid, protocol, context, language="en")
        german = get_questionnaire(qid, protocol, context, language="de")
        assert english.item_ids == german.item_ids
        assert english.title != german.title, qid
        same = [e.text for e, g in zip(english.items, german.items, strict=True)
                if e.text == g.text]
        assert same in ([], ["Emotional"]), (qid, same)  # the one word German shares
    tlx = get_questionnaire("nasa_tlx", protocol, language="de")
    assert tlx.items[0].text.startswith("Geistige Anforderung")


def test_language_is_a_bcp47_tag_with_a_shipped_catalogue() -> None:
    assert check_language("de-AT") == "de-AT" and gettext_for("de-AT")("Yes") == "Ja"
    for bad in ("fr", "german", "de_DE", ""):
        with pytest.raises(ValueError):
            check_language(bad)
    data = load_protocol("vase_pilot").model_dump(mode="json")
    with pytest.raises(ProtocolError) as info:
        protocol_from_dict({**data, "language": "fr"})
    assert any(p.startswith("language: ") and "'fr'" in p for p in info.value.problems)
    german = protocol_from_dict({**data, "language": "de", "training": {
        **data["training"], "tutorial": {}}})
    assert german.language == "de"
    assert german.training.tutorial["approval"].startswith("Der Roboter zeigt Ihnen")


def test_numbers_are_written_the_language_s_way() -> None:
    assert number(0.5, "de") == "0,5" and number(0.5, "en") == "0.5"
    assert percent(0.4, "de").replace("\xa0", " ") == "40 %" and percent(0.4, "en") == "40%"


def test_outcome_messages_and_demographics_options_are_translated() -> None:
    from app.study.wording import DEMOGRAPHICS, OUTCOMES

    de = gettext_for("de")
    for outcome, message in OUTCOMES.items():
        assert de(message) != message, outcome
    protocol = load_protocol("kinova_delivery")
    german = get_questionnaire("demographics", protocol, language="de")
    assert german.items[1].options[:2] == ("Frau", "Mann")
    assert german.items[1].options != DEMOGRAPHICS["gender_options"]


def test_a_german_answer_is_refused_in_german_and_a_shipped_choice_stored_in_english() -> None:
    from app.study.items import QuestionnaireError, validate_answers
    from app.study.stages.questionnaire import stored
    from app.study.wording import DEMOGRAPHICS

    protocol = load_protocol("kinova_delivery")
    german = get_questionnaire("demographics", protocol, language="de")
    items = {i.id: i for i in german.items}
    with pytest.raises(QuestionnaireError) as info:
        validate_answers(german, {"age": 17, "gender": "Frau",
                                  "robot_experience": items["robot_experience"].options[0]},
                         gettext_for("de"))
    assert "außerhalb des Bereichs" in info.value.message
    with pytest.raises(QuestionnaireError) as info:
        validate_answers(german, {"age": 17})  # English unless told otherwise
    assert "out of range" in info.value.message
    assert stored(items["gender"], "Frau") == {"value": 1.0, "text": "Woman",
                                               "attention_failed": None}
    english = {i.id: i for i in get_questionnaire("demographics", protocol).items}
    for option_de, option_en in zip(items["gender"].options, DEMOGRAPHICS["gender_options"],
                                    strict=True):
        assert stored(items["gender"], option_de) == stored(english["gender"], option_en)
    custom = protocol_from_dict({**load_protocol("vase_pilot").model_dump(mode="json"),
                                 "language": "de", "custom_questionnaires": [{
                                     "id": "mine", "title": "Meine Fragen", "items": [{
                                         "id": "farbe", "type": "choice", "text": "Farbe?",
                                         "options": ["Rot", "Blau"]}]}]})
    item = get_questionnaire("mine", custom).items[0]
    assert stored(item, "Blau")["text"] == "Blau"  # a protocol's own options as written
