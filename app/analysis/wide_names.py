"""The wide export: one row per participant, one column per condition (or format) x measure.

Column names are built from the protocol, so they are the same for every export of a study and
valid variable names in SPSS, JASP and R (letters, digits and underscores, starting with a
letter):

- ``<condition>_<measure>`` a score in a condition, e.g. ``afs_nasa_tlx`` (raw TLX; with
  weighting also ``afs_nasa_tlx_weighted``), ``ri_rosas_competence``; a questionnaire asked
  both before and after a condition adds the timing, ``afs_trust_before`` /
  ``afs_trust_after``, and then ``afs_trust_change``.
- ``<condition>_<result>`` the learned policy on the true NSEs, e.g. ``afs_nse_penalty``,
  ``afs_mild_nse``, ``afs_severe_nse``; ``<condition>_position`` its 0-based place in the order.
- ``<condition>_<instrument>_<item>`` the items of multi-item instruments (NASA-TLX, RoSAS).
- ``train_<format>_<measure>`` / ``train_<format>_<instrument>_<item>`` training ratings of a
  format; ``pref_<format>_psi|cost|beta`` the preference model; ``train_<format>_answered``
  practice queries answered.
- ``closing_<item>`` closing items that are not about one condition.
- Items of the protocol's own questionnaires and of ``demographics`` (typed items: likert,
  slider, number, choice, multi), one column each, named by where they were asked:
  ``<questionnaire>_<item>`` after consent (``demographics_age``), ``<condition>_<questionnaire>_
  <item>`` around a condition, ``train_<format>_<questionnaire>_<item>`` after a format's
  training, ``closing_<questionnaire>_<item>`` in the closing list. A number item holds the
  number; a choice the option's text; a multi the options ticked, in the options' order,
  separated by ``;`` (so equal answers are equal strings; no option may contain ``;``), plus one
  0/1 column per option, ``<column>_<k>`` for the k-th option (1 = first), which tell "none
  ticked" (all 0) from "not answered" (empty). Free-text items are in the long table only: a
  paragraph is not a variable to test, and it may identify the person.

Every name is the table's only column of that name: a protocol whose own items would meet in
one (or meet a column above) is refused when it is checked (``app.analysis.wide_clashes``).
"""

from __future__ import annotations

from typing import Any, NamedTuple

from app.afs.formats import get_format
from app.analysis.measure_names import MEASURES, item_measure
from app.study.protocol import Protocol
from app.study.questionnaires import Item, Questionnaire, get_questionnaire

#: Instruments whose items are exported besides their score.
ITEMIZED = ("nasa_tlx", "rosas", "nasa_tlx_weights")
RESULT_TEXTS = {
    "nse_penalty": "NSE penalty of the learned policy (5 per mild + 10 per severe NSE, mean of "
                   "100 rollouts; H1)",
    "mild_nse": "mild NSEs per episode of the learned policy",
    "severe_nse": "severe NSEs per episode of the learned policy",
    "task_cost": "task cost per episode of the learned policy",
    "budget_used": "feedback budget spent", "iterations": "query rounds",
    "queries": "queries asked"}
BASE_COLUMNS = (
    ("participant", "integer", "participant id"),
    ("label", "string", "the experimenter's label"),
    ("status", "string", "active, paused, withdrawn, or how the session ended (withdrawn "
                         "participants are left out unless included: include_withdrawn)"),
    ("is_test", "boolean", "a test participant (left out unless included: include_test)"),
    ("order_index", "integer", "0-based index of the condition order"),
    ("condition_order", "string", "conditions in the order met, separated by '>'"),
    ("completed", "boolean", "reached the end of the session"),
    ("outcome", "string", "how the session ended: completed, no_consent, screened_out or "
                          "timed_out (as participants.csv); empty while it runs"),
    ("time_on_task_s", "number", "seconds from the first answer to the last"))


class WideColumn(NamedTuple):
    """A column of the wide table; ``item`` names the typed item it holds: (questionnaire,
    item id, where it was asked), None for every other column."""

    name: str
    type: str
    description: str
    item: tuple[str, str, str] | None = None


def timed_instruments(protocol: Protocol) -> set[str]:
    """Instruments asked both before and after a condition: their columns carry the timing."""
    schedule = protocol.questionnaires
    return set(schedule.before_condition) & set(schedule.after_condition)


def _suffix(instrument: str, timing: Any, timed: set[str]) -> str:
    """``_before`` / ``_after`` around a condition; never after consent, where a timed
    instrument may be asked too (its column there is ``<questionnaire>_<item>``)."""
    return f"_{timing}" if timing in ("before", "after") and instrument in timed else ""


def _prefix(condition: Any, fmt: Any, phase: Any, timing: Any) -> str:
    """Where a row was asked, as its columns begin ("" after consent: before any task)."""
    if isinstance(condition, str) and condition:
        return condition
    if timing == "after_consent":
        return ""
    if phase == "training" and isinstance(fmt, str) and fmt:
        return f"train_{fmt}"
    return "closing"


def _name(*parts: str) -> str:
    return "_".join(p for p in parts if p)


def score_column(row: dict[str, Any], timed: set[str]) -> str:
    """The wide column of a row of the score table."""
    prefix = _prefix(row["condition"], row["format"], row["phase"], row["timing"])
    measure = row["measure"]
    if prefix == "closing":
        return measure if measure.startswith("closing_") else f"closing_{measure}"
    return _name(prefix, measure) + _suffix(row["instrument"], row["timing"], timed)


def item_column(row: dict[str, Any], timed: set[str]) -> str:
    """The wide column of an item row of the long table (``ITEMIZED`` instruments and typed
    items)."""
    prefix = _prefix(row["condition"], row["format"], row["phase"], row["timing"])
    return (_name(prefix, row["instrument"], row["item"])
            + _suffix(row["instrument"], row["timing"], timed))


def _typed(item: Item) -> bool:
    """An item with a type of its own (a protocol's questionnaires, demographics): exported
    item by item, not scored into a measure with others."""
    return item.type != "scale"


def typed_names(column: str, item: Item) -> list[str]:
    """The wide columns of one typed item whose column is ``column``: none for free text, a
    multi's 0/1 column per option after its own (``<column>_<k>``, k = 1 for the first)."""
    if item.type == "text":
        return []
    if item.type == "multi":
        return [column, *(f"{column}_{k}" for k in range(1, len(item.options) + 1))]
    return [column]


def _typed_columns(q: Questionnaire, prefix: str, suffix: str,
                   where: str) -> list[WideColumn]:
    """The wide columns of ``q``'s typed items (free text: none, see the module's note)."""
    cols: list[WideColumn] = []
    for item in q.items:
        names = typed_names(_name(prefix, q.instrument, item.id) + suffix, item) if _typed(
            item) else []
        if not names:
            continue
        name, *ticks = names
        about = f"{where}: {q.instrument} item {item.id}, {item.text!r}"
        check = (f"; attention check, expected answer {item.attention}"
                 if item.attention is not None else "")
        if item.type == "choice":
            kind, text = "string", (f"{about}: the option chosen (its text), one of "
                                    f"{'; '.join(item.options)}{check}")
        elif item.type == "multi":
            kind, text = "string", (f"{about}: the options ticked, in the options' order, "
                                    f"separated by ';' (empty: none, or not answered)")
        else:
            whole = item.type == "likert" or (item.type == "number" and item.step == 1)
            scale = (f"{item.min:g}-{item.max:g}" if item.min is not None
                     and item.max is not None else "a number")
            kind, text = "integer" if whole else "number", f"{about}: {item.type}, {scale}{check}"
        source = (q.instrument, item.id, where)
        cols.append(WideColumn(name, kind, text, source))
        if ticks:  # a multi's, one per option
            cols += [WideColumn(tick, "integer", f"{about}: 1 if {option!r} was ticked, 0 if "
                                                 f"not; empty: not answered", source)
                     for tick, option in zip(ticks, item.options, strict=True)]
    return cols


def typed_items(protocol: Protocol) -> dict[tuple[str, str], Item]:
    """(instrument, item id) -> item, for every typed item the protocol asks."""
    schedule = protocol.questionnaires
    qids = (*schedule.after_consent, *schedule.before_condition, *schedule.after_condition,
            *schedule.closing, *protocol.training.after_format)
    out: dict[tuple[str, str], Item] = {}
    for qid in dict.fromkeys(qids):
        if qid in ("format_ratings", "closing"):
            continue  # scale items only, and they need a format or the conditions to be built
        q = get_questionnaire(qid, protocol)
        out.update({(q.instrument, i.id): i for i in q.items if _typed(i)})
    return out




def weighted_tlx_lists(protocol: Protocol) -> set[str]:
    """The questionnaire lists whose TLX page is also scored as weighted TLX.

    With ``tlx.weighted``, a TLX page is weighted by the comparisons asked in the same list
    (``after_format``, ``before_condition``, ``after_condition`` or ``closing``); a TLX page in
    a list without them gives the raw score only.
    """
    if not protocol.tlx.weighted:
        return set()
    schedule = protocol.questionnaires
    lists = {"after_format": protocol.training.after_format,
             "before_condition": schedule.before_condition,
             "after_condition": schedule.after_condition, "closing": schedule.closing}
    return {name for name, ids in lists.items() if {"nasa_tlx", "nasa_tlx_weights"} <= set(ids)}


def _measures(q: Questionnaire, weighted: bool) -> list[str]:
    """The measures a questionnaire's scale items give (``weighted``: weighted TLX beside
    raw); typed items have columns of their own (:func:`_typed_columns`)."""
    out: dict[str, None] = {}
    for item in q.items:
        if q.instrument == "nasa_tlx_weights" or _typed(item):
            continue
        out[item_measure(q.instrument, item.id)] = None
        if q.instrument == "nasa_tlx" and weighted:
            out["nasa_tlx_weighted"] = None
    return list(out)


def wide_columns(protocol: Protocol) -> list[tuple[str, str, str]]:
    """(column, type, description) of every column of the wide table, in order."""
    return [(c.name, c.type, c.description) for c in wide_column_sources(protocol)]


def wide_column_sources(protocol: Protocol) -> list[WideColumn]:
    """Every column of the wide table, in order, each with the typed item it holds (the
    protocol check finds two columns of one name in these: ``app.analysis.wide_clashes``)."""
    timed = timed_instruments(protocol)
    weighted = weighted_tlx_lists(protocol)
    schedule = protocol.questionnaires
    cols: list[tuple[Any, ...]] = list(BASE_COLUMNS)
    for qid in schedule.after_consent:
        cols += _typed_columns(get_questionnaire(qid, protocol), "", "", "after consent")
    around = [("before", q) for q in schedule.before_condition] + [
        ("after", q) for q in schedule.after_condition]
    for c in protocol.condition_names:
        cols.append((f"{c}_position", "integer", f"0-based position of {c} in the order"))
        cols += [(f"{c}_{r}", "integer" if r in ("iterations", "queries") else "number",
                  f"{c}: {text}") for r, text in RESULT_TEXTS.items()]
        for timing, qid in around:
            q = get_questionnaire(qid, protocol)
            suffix = _suffix(q.instrument, timing, timed)
            for m in _measures(q, f"{timing}_condition" in weighted):
                cols.append((f"{c}_{m}{suffix}", "number",
                             f"{c}, {timing}: {MEASURES.get(m, m)}"))
            cols += _typed_columns(q, c, suffix, f"{c}, {timing}")
        if "trust" in timed:
            cols.append((f"{c}_trust_change", "number", f"{c}: {MEASURES['trust_change']}"))
        if "closing" in schedule.closing:
            cols += [(f"{c}_closing_{a}", "number", f"{c}: {MEASURES[f'closing_{a}']}")
                     for a in ("speed", "safety")]
        for timing, qid in around:
            q = get_questionnaire(qid, protocol)
            if q.instrument in ITEMIZED:
                suffix = _suffix(q.instrument, timing, timed)
                cols += [(f"{c}_{q.instrument}_{i.id}{suffix}", "number",
                          f"{c}, {timing}: {q.instrument} item {i.id} ({i.min:g}-{i.max:g})")
                         for i in q.items]
    for f in protocol.formats:
        title = get_format(f).title
        cols += [(f"pref_{f}_psi", "number", f"{title}: psi(f) of the preference model (0-1)"),
                 (f"pref_{f}_cost", "number", f"{title}: C(f) of the preference model"),
                 (f"pref_{f}_beta", "number", f"{title}: RI's fitted rationality beta"),
                 (f"train_{f}_answered", "integer", f"{title}: practice queries answered")]
        for qid in protocol.training.after_format:
            q = get_questionnaire(qid, protocol, {"format": f})
            cols += [(f"train_{f}_{m}", "number", f"{title}, training: {MEASURES.get(m, m)}")
                     for m in _measures(q, "after_format" in weighted)]
            cols += _typed_columns(q, f"train_{f}", "", f"{title}, training")
            if q.instrument in ITEMIZED:
                cols += [(f"train_{f}_{q.instrument}_{i.id}", "number",
                          f"{title}, training: {q.instrument} item {i.id}") for i in q.items]
    for qid in schedule.closing:
        q = get_questionnaire(qid, protocol, {"conditions": list(protocol.condition_names)})
        texts = {item_measure(q.instrument, i.id): i.text for i in q.items}
        for measure in _measures(q, "closing" in weighted):
            if measure in ("closing_speed", "closing_safety"):
                continue  # per condition, above
            name = measure if measure.startswith("closing_") else f"closing_{measure}"
            cols.append((name, "number",
                         f"closing: {MEASURES.get(measure, texts.get(measure, measure))}"))
        cols += _typed_columns(q, "closing", "", "closing")
    return [WideColumn(*c) for c in cols]
