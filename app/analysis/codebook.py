"""The codebook: every column of every export and every code, for one study's protocol.

The column lists here are the single source of each table's header (``exports._frame``), so a
column cannot be exported without being documented. ``codebook.csv`` has one row per column
(``code`` empty) followed by one row per code of that column; the codes of the ``item`` column
are keyed by (``instrument``, ``code``), since instruments share item ids (NASA-TLX's ``effort``
and the effort rating C(f) of ``format_ratings``). ``codebook.md`` is the same for people, plus
the questionnaire items with their wording and scales, and which participants the export holds
(written by ``app.analysis.codebook_markdown``).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from app.afs.formats import get_format
from app.afs.labels import LABEL_NAMES, PENALTY
from app.afs.strategies import STRATEGY_NAMES
from app.analysis.analysis_columns import ANALYSIS_TABLES
from app.analysis.measure_names import MEASURES, item_measure
from app.analysis.wide_names import weighted_tlx_lists, wide_columns
from app.study.i18n import gettext_for
from app.study.protocol import Protocol
from app.study.questionnaires import INSTRUMENT_SOURCES, TRANSLATION_NOTES, get_questionnaire
from app.study.stages import STEP_DESCRIPTIONS
from app.study.wording import TITLES

CODEBOOK_COLUMNS = ("table", "column", "type", "instrument", "code", "description")
#: A code: its value, or (instrument, value) for the items of the ``item`` column.
Code = str | tuple[str, str]

_P = ("participant", "integer", "participant id (numeric; the same in every table)")
_LABEL = ("label", "string", "the experimenter's label for the participant (e.g. a Prolific "
                             "or room ID); empty if none")
_PHASE = ("phase", "string", "part of the session: training, condition or closing")
_COND = ("condition", "string", "the learning condition (protocol name); empty in training")
_POS = ("order_position", "integer", "0-based position of the condition in the participant's "
                                     "condition order; empty in training")
_STATUS_COLUMN = ("status", "string",
                  "the participant's status (see the codes); withdrawn participants are left "
                  "out of the exports and the analysis unless they are included "
                  "(include_withdrawn)")
_TEST_COLUMN = ("is_test", "boolean",
                "a test participant (the experimenter's preview); left out of the exports and "
                "the analysis unless they are included (include_test)")
_WHO = (_P, _LABEL, _STATUS_COLUMN, _TEST_COLUMN)
_BASE = (*_WHO, _PHASE, _COND, _POS)
#: When a step was sent and answered, by the server's clock and by the participant's.
_TIMING = (
    ("served_at", "datetime", "when the server sent the step: after it had processed the "
                              "previous answer, retraining included (server clock, ISO 8601)"),
    ("answered_at", "datetime", "when the answer reached the server (server clock, ISO 8601)"),
    ("server_response_time_s", "number", "answered_at - served_at in seconds: includes the "
                                         "network and the page's loading"),
    ("client_shown_at", "datetime", "when the page first showed the step (the participant's "
                                    "clock, ISO 8601; kept across a reload of the step)"),
    ("client_answered_at", "datetime", "when the participant answered (their clock, ISO "
                                       "8601)"),
    ("client_response_time_s", "number", "client_answered_at - client_shown_at in seconds: "
                                         "the participant's own time on the step"),
    ("client_time_ms", "number", "the page's time on screen before the answer (ms), since "
                                 "the step was last drawn"),
)
_STEP = ("step_id", "integer", "number of the step in the participant's session (1 = consent)")

#: table -> ((column, type, description), ...); ``wide`` is per protocol (``wide.py``).
TABLES: dict[str, tuple[tuple[str, str, str], ...]] = {
    "participants": (
        *_WHO,
        ("order_index", "integer", "0-based index of the participant's condition order among "
                                   "the orders of the counterbalancing scheme"),
        ("condition_order", "string", "the participant's conditions in the order met, "
                                      "separated by '>'"),
        ("language", "string", "the language of the participant's pages (a BCP 47 tag: the "
                               "protocol's language)"),
        ("created_at", "datetime", "when the participant's link was created (ISO 8601, UTC)"),
        ("last_activity_at", "datetime", "the last answer (or creation) (ISO 8601, UTC)"),
        ("steps_answered", "integer", "steps answered so far"),
        ("time_on_task_s", "number", "seconds from the first answer (consent) to the last one"),
        ("completed", "boolean", "the participant reached the end of the session (also when "
                                 "withdrawn afterwards)"),
        ("outcome", "string", "how the session ended, as its done step said (see the codes); "
                              "empty while it runs"),
        ("attention_failures", "integer", "attention checks the participant failed"),
    ),
    "questionnaires": (
        *_WHO, _PHASE,
        ("condition", "string", "the condition the item was asked about: the running condition, "
                                "or for a closing item '<condition>_<aspect>' the condition it "
                                "rates; empty otherwise"),
        ("order_position", "integer", "0-based position of that condition in the participant's "
                                      "condition order; empty in training"),
        ("format", "string", "training: the feedback format the questionnaire asked about"),
        ("timing", "string", "before or after the condition (for questionnaires asked around a "
                             "condition); empty otherwise"),
        ("questionnaire", "string", "the questionnaire id of the protocol"),
        ("instrument", "string", "the instrument (see the codes)"),
        ("item", "string", "the item id within the instrument (see the items: an item is "
                           "identified by instrument and item together)"),
        ("measure", "string", "the measure the item scores (see the codes); the mean of a "
                              "measure's items is its score (raw TLX, RoSAS factors)"),
        ("value", "number", "the answer on the item's scale; a choice: its option's number "
                            "(1 = first); a multi: how many options were ticked; empty for a "
                            "text"),
        ("text", "string", "a choice's option, a multi's options (a JSON list) or a text item's "
                           "text (possibly identifying: see the items); empty otherwise. A "
                           "shipped questionnaire's options are stored in English whatever "
                           "the study's language (the items give them in both); a protocol's "
                           "own options as it writes them"),
        ("attention_failed", "boolean", "an attention check: whether the answer was not the "
                                        "expected one; empty for other items"),
        _STEP,
    ),
    "scores": (
        *_BASE,
        ("format", "string", "training: the feedback format the score is about"),
        ("timing", "string", "before or after the condition; empty otherwise"),
        ("instrument", "string", "the instrument, or condition_result for the H1 measures"),
        ("measure", "string", "the measure (see the codes)"),
        ("value", "number", "the score"),
    ),
    "responses": (
        *_BASE, _STEP,
        ("iteration", "integer", "the learner's iteration t (Alg. 2) the query belongs to; "
                                 "empty for practice queries"),
        ("format", "string", "the feedback format of the query"),
        ("state", "integer", "the queried state (index into the domain's states)"),
        ("x", "integer", "grid column of the state's cell"),
        ("y", "integer", "grid row of the state's cell (0 = far edge)"),
        ("robot_action", "string", "the robot's action shown (formats that show one)"),
        ("options", "string", "the actions offered, separated by spaces"),
        ("skipped", "boolean", "the participant declined to answer (no feedback)"),
        ("answer", "json", "the answer as posted (JSON); empty when skipped"),
        ("tie", "boolean", "a Ranking answered \"About the same\""),
        ("labels", "json", "the NSE labels the answer implies: [[state, action, label code]]; "
                           "a tie implies none unless the protocol's queries.tie_labels is "
                           "random (then one of the two, picked at random, is acceptable)"),
        ("matches_rules", "boolean", "practice queries: the answer fits the domain's rules "
                                     "(what the practice feedback told the participant); "
                                     "empty when skipped and for learning queries"),
        *_TIMING,
    ),
    "steps": (
        *_BASE, _STEP,
        ("kind", "string", "what the step was (see the codes)"),
        *_TIMING,
    ),
    "iterations": (
        *_BASE,
        ("t", "integer", "iteration number t of Alg. 2 (from 1)"),
        ("format", "string", "the format chosen this round, f* (Eq. 4)"),
        ("received", "boolean", "some feedback came back this round (Alg. 2 l.6)"),
        ("budget", "number", "budget B left after the round (Alg. 2 l.13: B -= C(f*))"),
        ("n_states", "integer", "critical states queried this round, |Omega|"),
        ("states", "string", "the critical states (indices), separated by spaces"),
        ("kl_omega", "number", "V_f* after the round: mean KL divergence on Omega (Eq. 3)"),
        ("values", "json", "V_f of every format after the round"),
        ("utilities", "json", "the utility of every format when f* was chosen (Eq. 4)"),
    ),
    "preference_models": (
        *_WHO,
        ("format", "string", "the feedback format"),
        ("psi", "number", "psi(f): probability of answering a query in f (0-1)"),
        ("cost", "number", "C(f): cost of one query round in f (the effort rating, 1-7)"),
        ("beta", "number", "RI's rationality beta for f, fitted from the training answers"),
        ("source", "string", "where psi and C came from: self_report, response_rate or fixed"),
    ),
    "condition_results": (
        *_BASE,
        ("strategy", "string", "the condition's selection strategy"),
        ("nse_penalty", "number", "NSE penalty of the learned policy on the true NSEs per "
                                  "episode: 5 per mild + 10 per severe (mean of 100 rollouts; "
                                  "H1)"),
        ("mild_nse", "number", "mild NSEs per episode (mean of 100 rollouts)"),
        ("severe_nse", "number", "severe NSEs per episode (mean of 100 rollouts)"),
        ("task_cost", "number", "task cost (steps) per episode (mean of 100 rollouts)"),
        ("budget_used", "number", "feedback budget spent (sum of C(f) over the rounds)"),
        ("iterations", "integer", "learner iterations (query rounds)"),
        ("queries", "integer", "queries asked (states over all rounds)"),
    ),
    "codebook": (
        ("table", "string", "the export table (file <table>.csv), or a table of the analysis "
                            "report (anova, descriptives, posthoc)"),
        ("column", "string", "the column"),
        ("type", "string", "integer, number, string, boolean, datetime or json"),
        ("instrument", "string", "for the codes of an 'item' column: the instrument the item "
                                 "belongs to (items are keyed by instrument and item); empty "
                                 "otherwise"),
        ("code", "string", "a value of the column; empty on the row describing the column"),
        ("description", "string", "what the column, or the code, means"),
    ),
}

_STATUS = {"active": "taking part (or not started yet)",
           "paused": "paused by the experimenter: cannot answer until resumed",
           "withdrawn": "withdrawn: cannot answer; data kept, but left out of the exports and "
                        "the analysis (whatever was answered before) unless they are included "
                        "(include_withdrawn)",
           "completed": "reached the end of the session",
           "no_consent": "declined consent: nothing but the decline is kept",
           "screened_out": "failed screening.screen_out_after attention checks; left out of "
                           "the analysis",
           "timed_out": "not finished within recruitment.time_limit_minutes; the data so far "
                        "kept, left out of the analysis"}
def columns(table: str) -> list[str]:
    return [c for c, _, _ in TABLES[table]]


def column_types(table: str) -> dict[str, str]:
    return {c: t for c, t, _ in TABLES[table]}


def questionnaire_items(protocol: Protocol) -> list[dict[str, Any]]:
    """Every item the protocol asks: instrument, item id, wording, scale, measure.

    ``text`` and ``anchors`` are in the study's language (what participants read), ``text_en``
    and ``anchors_en`` in English; ``translation`` says how a non-English wording came about.
    """
    seen: set[tuple[str, str]] = set()
    out = []
    schedule = protocol.questionnaires
    asked = [(q, {"format": protocol.formats[0]}) for q in protocol.training.after_format]
    asked += [(q, {}) for q in (*schedule.after_consent, *schedule.before_condition,
                                *schedule.after_condition)]
    asked += [(q, {"conditions": list(protocol.condition_names),
                   "condition_labels": {c: f"<{c}>" for c in protocol.condition_names}})
              for q in schedule.closing]
    language = protocol.language
    notes = TRANSLATION_NOTES.get(language.split("-")[0].lower(), {})
    for qid, context in asked:
        questionnaire = get_questionnaire(qid, protocol, context)
        english = get_questionnaire(qid, protocol, context, language="en")
        for item, item_en in zip(questionnaire.items, english.items, strict=True):
            key = (questionnaire.instrument, item.id)
            if key in seen:
                continue
            seen.add(key)
            text, text_en = item.text, item_en.text
            if qid == "format_ratings":
                fmt = TITLES[protocol.formats[0]]
                text = text.replace(gettext_for(language)(fmt), "<format>")
                text_en = text_en.replace(fmt, "<format>")
            out.append({"instrument": questionnaire.instrument, "item": item.id, "text": text,
                        "text_en": text_en, "type": item.type, "min": item.min,
                        "max": item.max, "step": item.step, "anchors": item.anchors,
                        "anchors_en": item_en.anchors, "options": list(item.options),
                        "options_en": list(item_en.options), "max_length": item.max_length,
                        "attention": item.attention, "required": item.required,
                        "translation": notes.get(qid, ""),
                        "measure": item_measure(questionnaire.instrument, item.id)})
    return out


def column_codes(protocol: Protocol) -> dict[str, dict[Code, str]]:
    """column -> code -> meaning, for the categorical columns of the export tables."""
    items = questionnaire_items(protocol)
    instruments = dict.fromkeys(i["instrument"] for i in items)
    measures: dict[str, None] = {}
    for i in items:
        if i["measure"] != "nasa_tlx_weights":
            measures[i["measure"]] = None
        if i["measure"] == "nasa_tlx" and weighted_tlx_lists(protocol):
            measures["nasa_tlx_weighted"] = None
    if "trust" in measures:
        measures["trust_change"] = None
    measures = {**{m: None for m in ("nse_penalty", "mild_nse", "severe_nse", "task_cost")},
                **measures}
    return {
        "phase": {"training": "consent, instructions and practice of each format",
                  "condition": "a learning condition", "closing": "the closing questionnaire"},
        "condition": {c.name: f"strategy {c.strategy}, budget {c.budget:g}"
                              + (f", {c.n_critical} states per round" if c.n_critical else "")
                              + (f": {c.description.strip()}" if c.description else "")
                      for c in protocol.conditions},
        "format": {f: get_format(f).title for f in protocol.formats},
        "timing": {"before": "asked before the condition's learning",
                   "after": "asked after the condition's rollout",
                   "after_consent": "asked right after consent, before the instructions"},
        "instrument": {**{i: INSTRUMENT_SOURCES.get(i, i) for i in instruments},
                       "condition_result": "the learned policy on the true NSEs (H1)"},
        "item": {(i["instrument"], i["item"]): _item_meaning(i) for i in items},
        "measure": {m: MEASURES.get(m, m) for m in measures},
        "status": _STATUS,
        "outcome": {o: _STATUS[o] for o in ("completed", "no_consent", "screened_out",
                                            "timed_out")},
        "is_test": {"True": "a test participant (the experimenter's preview); left out unless "
                            "included (include_test)",
                    "False": "a real participant"},
        "kind": STEP_DESCRIPTIONS,
        "strategy": {s: "the selection strategy of app.afs.strategies" for s in STRATEGY_NAMES
                     if s in {c.strategy for c in protocol.conditions}},
        "source": {"self_report": "psi = format_ratings.psi / 100, C = its effort rating",
                   "response_rate": "psi = share of practice prompts answered, C = effort rating",
                   "fixed": "psi and C given by the protocol"},
        "labels": {str(i): f"{name} (penalty {PENALTY[i]:g})"
                   for i, name in enumerate(LABEL_NAMES)},
    }


def _item_meaning(item: dict[str, Any]) -> str:
    if (item["text"] == item["text_en"] and item["anchors"] == item["anchors_en"]
            and item["options"] == item["options_en"]):
        return f"{item['text']} ({item_scale(item)})"
    return (f"{item['text']} ({item_scale(item)}); in English: {item['text_en']} "
            f"({item_scale(item, english=True)}); {item['translation']}")


def item_scale(item: dict[str, Any], english: bool = False) -> str:
    """An item's type and what it accepts, its attention check and whether it may identify;
    its anchors and options in English if ``english``, else in the study's language."""
    kind = item.get("type", "scale")
    anchors = item["anchors_en" if english else "anchors"]
    options = item["options_en" if english else "options"]
    if kind in ("choice", "multi"):
        text = (f"{kind}: " if kind == "multi" else "choice: ") + "; ".join(
            f"{n} = {o}" for n, o in enumerate(options, 1))
    elif kind == "text":
        text = (f"text, at most {item['max_length']} characters; free text, possibly "
                "identifying: read it before sharing the data")
    elif kind == "number" and (item["min"] is None or item["max"] is None):
        text = f"number{' (whole)' if item['step'] else ''}" + "".join(
            f", {w} {item[k]:g}" for w, k in (("min", "min"), ("max", "max"))
            if item[k] is not None)
    else:
        text = f"{item['min']:g}-{item['max']:g} in steps of {item['step']:g}"
        if kind == "number" and not item["step"]:
            text = f"{item['min']:g}-{item['max']:g}, any number"
        if kind != "scale":
            text = f"{kind}: {text}"
    if anchors:
        text += f"; {item['min']:g} = {anchors[0]}, {item['max']:g} = {anchors[1]}"
    if item.get("attention") is not None:
        text += f"; attention check, expected answer {item['attention']}"
    if item.get("required") is False:
        text += "; optional"
    return text


def table_columns(protocol: Protocol) -> Iterator[tuple[str, tuple[str, str, str]]]:
    for table, cols in TABLES.items():
        if table == "codebook":
            continue
        for col in cols:
            yield table, col
        if table == "scores":  # the wide table follows the tables it is built from
            for col in wide_columns(protocol):
                yield "wide", col


def codebook_rows(protocol: Protocol) -> list[dict[str, str]]:
    """The rows of ``codebook.csv``: each column, then each of its codes."""
    codes = column_codes(protocol)
    rows = []
    for table, (column, kind, description) in table_columns(protocol):
        rows.append(_row(table, column, kind, "", description))
        if table == "wide":
            continue
        for code, meaning in codes.get(column, {}).items():
            rows.append(_row(table, column, kind, code, meaning))
    for table, cols in ANALYSIS_TABLES.items():
        rows += [_row(table, column, kind, "", description) for column, kind, description in cols]
    for column, kind, description in TABLES["codebook"]:
        rows.append(_row("codebook", column, kind, "", description))
    return rows


def _row(table: str, column: str, kind: str, code: Code, description: str) -> dict[str, str]:
    instrument, value = code if isinstance(code, tuple) else ("", code)
    return {"table": table, "column": column, "type": kind, "instrument": instrument,
            "code": value, "description": description}
