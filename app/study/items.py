"""What a questionnaire is: a page of items, how a posted answer to it is checked, and the
items a protocol writes itself (``custom_questionnaires``: likert, slider, choice, multi,
number or text).

An answer is a number (scales, likert, slider, number), a choice its option's text, a multi a
list of option texts, a text a string. ``validate_answers`` is what the server calls on a
posted questionnaire. The shipped instruments are built in ``app.study.questionnaires``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from app.afs.formats import AnswerError
from app.study.i18n import N_, Gettext


class QuestionnaireError(AnswerError):
    """A questionnaire answer that does not fit; ``field`` is like ``answers.mental``.

    A subclass of the engine's ``AnswerError``, so the web layer maps both to one 422.
    """


#: Item types whose answer is a number.
NUMERIC_TYPES = ("scale", "likert", "slider", "number")


@dataclass(frozen=True)
class Item:
    """One question.

    ``scale`` (the shipped instruments), ``likert`` and ``slider``: a number in [min, max] on
    the grid min + k * step; ``number``: a number typed in, in [min, max] where given, whole
    when ``step`` is 1 (``step`` None: any); ``choice``: one of ``options``; ``multi``: a list
    of them; ``text``: at most ``max_length`` characters. ``attention`` is the expected answer
    of an attention check. ``option_keys`` are a shipped item's options in English (their
    message ids), what is stored whatever language the options are shown in; a protocol's own
    item has none and is stored as written.
    """

    id: str
    text: str
    min: float | None = None
    max: float | None = None
    step: float | None = None
    anchors: tuple[str, str] | None = None  # labels of the min and max ends
    type: str = "scale"
    options: tuple[str, ...] = ()
    required: bool = True
    max_length: int | None = None
    lines: int | None = None
    attention: float | str | None = None
    option_keys: tuple[str, ...] = ()

    def key_of(self, option: str) -> str:
        """What is stored for ``option`` (one of ``options``): its English key where the item
        has keys, else the option as written."""
        return self.option_keys[self.options.index(option)] if self.option_keys else option

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "text": self.text, "type": self.type, "min": self.min,
                "max": self.max, "step": self.step,
                "anchors": None if self.anchors is None else list(self.anchors),
                "options": list(self.options) or None, "required": self.required,
                "max_length": self.max_length, "lines": self.lines}

    def failed_attention(self, value: Any) -> bool:
        """Whether ``value`` (a checked answer) fails this item's attention check."""
        return self.attention is not None and value != self.attention


@dataclass(frozen=True)
class Questionnaire:
    """A page of items.

    ``id`` is what a protocol schedules; ``instrument`` the code the analysis groups answers by
    (today the same; :data:`INSTRUMENT_SOURCES` says where each comes from).
    """

    id: str
    title: str
    instrument: str
    items: tuple[Item, ...]
    instructions: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "title": self.title, "instrument": self.instrument,
                "instructions": self.instructions, "items": [i.to_dict() for i in self.items]}

    @property
    def item_ids(self) -> tuple[str, ...]:
        return tuple(i.id for i in self.items)


def custom_questionnaire(spec: Any) -> Questionnaire:
    """A protocol's own questionnaire (``app.study.protocol.custom.CustomQuestionnaire``)."""
    return Questionnaire(spec.id, spec.title, spec.id,
                         tuple(_custom_item(i) for i in spec.items), spec.text)


def _custom_item(spec: Any) -> Item:
    common = {"required": spec.required, "type": spec.type}
    anchors = tuple(spec.anchors) if getattr(spec, "anchors", None) else None
    if spec.type == "likert":
        return Item(spec.id, spec.text, 1, spec.points, 1, anchors, attention=spec.attention,
                    **common)
    if spec.type == "slider":
        return Item(spec.id, spec.text, spec.min, spec.max, spec.step, anchors, **common)
    if spec.type == "number":
        return Item(spec.id, spec.text, spec.min, spec.max, 1 if spec.integer else None,
                    **common)
    if spec.type in ("choice", "multi"):
        return Item(spec.id, spec.text, options=tuple(spec.options),
                    attention=getattr(spec, "attention", None), **common)
    return Item(spec.id, spec.text, max_length=spec.max_length, lines=spec.lines, **common)


Value = float | str | list[str]


def validate_answers(q: Questionnaire, answers: Any,
                     _: Gettext = str) -> dict[str, Value]:
    """Check a posted questionnaire and return its answers in item order (numbers as floats).

    ``_`` translates the problems (the participant's page shows them at the item): the
    study's ``gettext``; English by default.

    Raises
    ------
    QuestionnaireError
        On the first problem, in item order: a missing required item, an answer that does not
        fit its item (see :func:`check_value`); then an item the questionnaire does not have.
        ``field`` is ``answers.<item id>``.
    """
    if not isinstance(answers, Mapping):
        raise QuestionnaireError("answers", _(N_("expected an object mapping item id to an "
                                                 "answer")))
    out: dict[str, Value] = {}
    for item in q.items:
        field = f"answers.{item.id}"
        if item.id not in answers:
            if item.required:
                raise QuestionnaireError(field, _(N_("missing: this item must be answered")))
            continue
        problem = check_value(item, answers[item.id], _)
        if problem is not None:
            raise QuestionnaireError(field, problem)
        value = answers[item.id]
        out[item.id] = float(value) if item.type in NUMERIC_TYPES else value
    unknown = [key for key in answers if key not in q.item_ids]
    if unknown:
        raise QuestionnaireError(f"answers.{unknown[0]}", _(N_(
            "unknown item; expected only {items}")).format(items=list(q.item_ids)))
    return out


def check_value(item: Item, value: Any, _: Gettext = str) -> str | None:
    """Why ``value`` is no answer to ``item`` (in the language of ``_``), or None.

    Numbers: booleans, strings, NaN and infinities are refused, as is a value out of [min, max]
    or off the grid min + k * step. A choice is one option's text, a multi a list of distinct
    option texts, a text a string of at most ``max_length`` characters (an empty string of an
    optional item is no answer: leave it out).
    """
    if item.type in NUMERIC_TYPES:
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
                value):
            return _(N_("expected a number, got {value}")).format(value=repr(value))
        if (item.min is not None and value < item.min) or (item.max is not None and
                                                           value > item.max):
            return _(N_("{value} is out of range [{min}, {max}]")).format(
                value=f"{value:g}", min=_bound(item.min), max=_bound(item.max))
        if item.step is not None:
            k = (value - (item.min or 0)) / item.step
            if abs(k - round(k)) > 1e-9:
                return _(N_("{value} is not on the scale: expected {min} plus a multiple of "
                            "{step}")).format(value=f"{value:g}", min=f"{item.min or 0:g}",
                                              step=f"{item.step:g}")
        return None
    options = list(item.options)
    if item.type == "choice":
        if not isinstance(value, str) or value not in item.options:
            return _(N_("expected one of the options {options}, got {value}")).format(
                options=options, value=repr(value))
        return None
    if item.type == "multi":
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            return _(N_("expected a list of options, got {value}")).format(value=repr(value))
        wrong = [v for v in value if v not in item.options]
        if wrong:
            return _(N_("{value} is not one of the options {options}")).format(
                value=repr(wrong[0]), options=options)
        if len(set(value)) != len(value):
            return _(N_("an option is listed more than once"))
        return None
    if not isinstance(value, str):
        return _(N_("expected a text, got {value}")).format(value=repr(value))
    if not value.strip():
        return _(N_("empty: write an answer") if item.required else
                 N_("empty: leave the item out"))
    if item.max_length is not None and len(value) > item.max_length:
        return _(N_("{n} characters; at most {max}")).format(n=len(value), max=item.max_length)
    return None


def _bound(value: float | None) -> str:
    """An end of an item's range as a participant reads it (18, not 18.0; none: no bound)."""
    return "" if value is None else f"{value:g}"
