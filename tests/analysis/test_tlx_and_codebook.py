"""Weighted TLX (where the pairwise comparisons can go; raw and weighted scores both exported)
and the codebook's items keyed by instrument and item."""

from __future__ import annotations

import copy
import io

import pandas as pd
import pytest

from app.analysis.codebook import codebook_rows, questionnaire_items
from app.analysis.codebook_markdown import codebook_markdown
from app.analysis.exports import StudyExport
from app.analysis.pipeline import analyze_study
from app.analysis.wide_names import weighted_tlx_lists, wide_columns
from app.db.engine import make_engine, session_factory
from app.study.protocol import ProtocolError, load_protocol, protocol_from_dict
from app.study.questionnaires import TLX_DIMENSIONS, TLX_PAIRS
from tests.analysis.db_rows import add_participant, add_study, pages

KINOVA = load_protocol("kinova_delivery").model_dump(mode="json")


def _weighted(after_format: list[str], schedule: dict[str, list[str]]) -> dict:
    data = copy.deepcopy(KINOVA)
    data["tlx"] = {"scale": 7, "weighted": True}
    data["training"]["after_format"] = after_format
    data["questionnaires"] = schedule
    return data


def _problems(data: dict) -> list[str]:
    with pytest.raises(ProtocolError) as info:
        protocol_from_dict(data)
    return info.value.problems


def test_comparisons_where_they_weight_nothing_are_an_error():
    # The case: the 15 comparisons only in closing while TLX is asked after training
    # formats and after each condition; the weights could never be used.
    data = _weighted(["format_ratings", "nasa_tlx"],
                     {"after_condition": ["nasa_tlx", "rosas"],
                      "closing": ["closing", "nasa_tlx_weights"]})
    problems = _problems(data)
    assert len(problems) == 1
    assert problems[0].startswith("questionnaires.closing: 'nasa_tlx_weights' is asked here "
                                  "without 'nasa_tlx', so its weights cannot be used")
    data["questionnaires"]["before_condition"] = ["nasa_tlx_weights"]
    assert [p.split(":")[0] for p in _problems(data)] == ["questionnaires.before_condition",
                                                          "questionnaires.closing"]


def test_only_tlx_pages_beside_their_comparisons_are_weighted():
    # comparisons after each format's practice only: the training TLX pages are weighted, the
    # TLX pages after the conditions have the raw score alone
    protocol = protocol_from_dict(_weighted(
        ["format_ratings", "nasa_tlx", "nasa_tlx_weights"],
        {"after_condition": ["nasa_tlx", "rosas"], "closing": ["closing"]}))
    assert weighted_tlx_lists(protocol) == {"after_format"}
    columns = {c for c, _, _ in wide_columns(protocol)}
    fmt = protocol.formats[0]
    assert {f"train_{fmt}_nasa_tlx", f"train_{fmt}_nasa_tlx_weighted", "afs_nasa_tlx"} <= columns
    assert "afs_nasa_tlx_weighted" not in columns


@pytest.mark.parametrize("placement", [
    (["format_ratings", "nasa_tlx", "nasa_tlx_weights"],
     {"after_condition": ["nasa_tlx_weights", "nasa_tlx", "rosas"], "closing": ["closing"]}),
    (["format_ratings"], {"after_condition": ["rosas"],
                          "closing": ["closing", "nasa_tlx", "nasa_tlx_weights"]}),
    (["format_ratings"], {"before_condition": ["nasa_tlx", "nasa_tlx_weights", "trust"],
                          "after_condition": ["trust", "nasa_tlx"]}),
])
def test_comparisons_beside_every_tlx_page_validate(placement):
    protocol = protocol_from_dict(_weighted(*placement))
    assert protocol.tlx.weighted


def _tlx(**ratings: float) -> dict[str, float]:
    return {d: ratings.get(d, 2.0) for d in TLX_DIMENSIONS}


def _comparisons() -> dict[str, float]:
    # mental wins its five comparisons, then physical its remaining four, ...: weights 5..0
    return {f"{a}_vs_{b}": 0 for a, b in TLX_PAIRS}


def test_weighted_studies_export_the_raw_and_the_weighted_score(database_url):
    protocol = protocol_from_dict(_weighted(
        ["format_ratings", "nasa_tlx", "nasa_tlx_weights"],
        {"after_condition": ["nasa_tlx", "nasa_tlx_weights", "rosas"], "closing": ["closing"]}))
    ratings = _tlx(mental=7, physical=5, temporal=4, performance=3, effort=2, frustration=1)
    raw = sum(ratings.values()) / 6
    weighted = (5 * 7 + 4 * 5 + 3 * 4 + 2 * 3 + 1 * 2 + 0 * 1) / 15
    engine = make_engine(database_url)
    with session_factory(engine)() as session:
        study = add_study(session, protocol)
        p = add_participant(session, study, protocol, status="completed")
        fmt = protocol.formats[0]
        training = {"phase": "training", "fmt": fmt, "timing": None}
        pages(session, p, [("nasa_tlx", ratings, training),
                           ("nasa_tlx_weights", _comparisons(), training),
                           ("nasa_tlx", ratings, {"condition": "afs"}),
                           ("nasa_tlx_weights", _comparisons(), {"condition": "afs"}),
                           ("nasa_tlx", ratings, {"condition": "ri"})])  # weights not yet given
        session.commit()
        export = StudyExport(session, study)
        scores = export.scores
        for rows in (scores[scores["format"] == fmt], scores[scores["condition"] == "afs"]):
            values = dict(zip(rows["measure"], rows["value"], strict=True))
            assert values == {"nasa_tlx": pytest.approx(raw),
                              "nasa_tlx_weighted": pytest.approx(weighted)}
        ri = scores[scores["condition"] == "ri"]
        assert list(ri["measure"]) == ["nasa_tlx"]
        wide = export.wide.set_index("participant").loc[p.id]
        assert wide["afs_nasa_tlx"] == pytest.approx(raw)
        assert wide["afs_nasa_tlx_weighted"] == pytest.approx(weighted)
        assert wide[f"train_{fmt}_nasa_tlx_weighted"] == pytest.approx(weighted)
        codebook = export.codebook
        documented = set(codebook[codebook["table"] == "wide"]["column"])
        assert {"afs_nasa_tlx", "afs_nasa_tlx_weighted",
                f"train_{fmt}_nasa_tlx_weighted"} <= documented
        measure_codes = codebook[(codebook["table"] == "scores")
                                 & (codebook["column"] == "measure")]
        assert {"nasa_tlx", "nasa_tlx_weighted"} <= set(measure_codes["code"])
        analysis, _ = analyze_study(export)
        assert {t.measure for t in analysis.tests} >= {"nasa_tlx", "nasa_tlx_weighted"}
    engine.dispose()


def test_the_codebook_keys_items_by_instrument_and_item(export_dir):
    codebook = pd.read_csv(export_dir / "codebook.csv", keep_default_na=False)
    items = codebook[(codebook["table"] == "questionnaires") & (codebook["column"] == "item")
                     & (codebook["code"] != "")]
    keyed = items.set_index(["instrument", "code"])["description"]
    assert keyed.index.is_unique
    assert keyed[("format_ratings", "effort")].startswith(
        "How much effort does answering questions like these (\"<format>\") take?")
    assert "How hard did you have to work" in keyed[("nasa_tlx", "effort")]
    long = pd.read_csv(export_dir / "questionnaires.csv")
    asked = set(zip(long["instrument"], long["item"], strict=True))
    assert asked <= set(keyed.index)
    # the instrument column is filled only for item codes
    assert (codebook.loc[codebook["column"] != "item", "instrument"] == "").all()
    header = pd.read_csv(io.StringIO((export_dir / "codebook.csv").read_text()), nrows=0)
    assert list(header.columns) == ["table", "column", "type", "instrument", "code",
                                    "description"]


def test_a_german_study_s_codebook_gives_each_item_in_german_and_english():
    data = load_protocol("kinova_delivery").model_dump(mode="json")
    german = protocol_from_dict({**data, "language": "de"})
    items = {(i["instrument"], i["item"]): i for i in questionnaire_items(german)}
    mental = items[("nasa_tlx", "mental")]
    assert mental["text"].startswith("Geistige Anforderung")
    assert mental["text_en"].startswith("Mental Demand")
    assert "unvalidated" in mental["translation"]
    ratings = [i for i in items.values() if i["instrument"] == "format_ratings"]
    assert ratings and all("<format>" in i["text"] and "<format>" in i["text_en"]
                           for i in ratings)
    markdown = codebook_markdown(german)
    assert "| text (de) |" in markdown and "| text (en) |" in markdown
    assert "How mentally demanding was the task?" in markdown and "Wie geistig" in markdown
    meanings = {r["code"]: r["description"] for r in codebook_rows(german)
                if r["column"] == "item" and r["instrument"] == "nasa_tlx"}
    assert "in English: Mental Demand" in meanings["mental"]
    english = questionnaire_items(load_protocol("kinova_delivery"))
    assert all(i["text"] == i["text_en"] and not i["translation"] for i in english)
