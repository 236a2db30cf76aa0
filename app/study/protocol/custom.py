"""A protocol's own questionnaires: each item's model, by its ``type``.

Each field is checked here on its own; what needs several fields (an attention answer among the
item's answers, ``min`` below ``max``, ids unique among every questionnaire, a slot naming a
questionnaire that exists) is checked in ``app.study.protocol.checks`` at its field path.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, StringConstraints

from app.study.protocol.fields import FirstSeen

#: Every kind of item a protocol's questionnaire may have.
ITEM_TYPES = ("likert", "slider", "choice", "multi", "number", "text")
#: The item types that may be attention checks.
ATTENTION_TYPES = ("likert", "choice")
#: A slider's steps from min to max at most (a page draws and a person can tell apart).
MAX_SLIDER_POSITIONS = 10_000

_Id = Annotated[str, StringConstraints(pattern=r"^[a-z][a-z0-9_]*$", max_length=60)]
_Text = Annotated[str, StringConstraints(strip_whitespace=True, min_length=1, max_length=2000)]
_Option = Annotated[str, StringConstraints(strip_whitespace=True, min_length=1, max_length=200)]
_Anchors = Annotated[list[_Option], Field(min_length=2, max_length=2)]
_Options = Annotated[list[_Option], Field(min_length=2, max_length=30)]


class _Item(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)

    id: _Id
    text: _Text
    required: bool = True


class LikertItem(_Item):
    """``points`` answers 1..points; ``attention`` the expected point."""

    type: Literal["likert"]
    points: int = Field(default=7, ge=2, le=11)
    anchors: _Anchors | None = None
    attention: int | None = None


class SliderItem(_Item):
    """A number in [min, max] on the grid min + k * step."""

    type: Literal["slider"]
    min: float = 0
    max: float = 100
    step: float = Field(default=1, gt=0)
    anchors: _Anchors | None = None


class ChoiceItem(_Item):
    """One of ``options`` (its text); ``attention`` the expected option."""

    type: Literal["choice"]
    options: _Options
    attention: _Option | None = None


class MultiItem(_Item):
    """Any of ``options`` (a list of their texts; none is an answer too)."""

    type: Literal["multi"]
    options: _Options


class NumberItem(_Item):
    """A number typed in: in [min, max] when given, a whole number when ``integer``."""

    type: Literal["number"]
    min: float | None = None
    max: float | None = None
    integer: bool = True


class TextItem(_Item):
    """Free text of at most ``max_length`` characters; ``lines`` 1 is one line."""

    type: Literal["text"]
    max_length: int = Field(default=1000, ge=1, le=5000)
    lines: int = Field(default=4, ge=1, le=20)


CustomItem = Annotated[LikertItem | SliderItem | ChoiceItem | MultiItem | NumberItem | TextItem,
                       Field(discriminator="type")]


class CustomQuestionnaire(BaseModel):
    """A page of the protocol's own items, asked wherever a slot names its ``id``."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)

    id: _Id
    title: _Text
    text: Annotated[str, StringConstraints(strip_whitespace=True, max_length=5000)] = ""
    items: Annotated[list[CustomItem], Field(min_length=1, max_length=100)]


def item_problems(item: CustomItem, path: str) -> list[str]:
    """What is wrong with one item beyond its fields' own checks, each at its field path."""
    problems: list[str] = []
    if isinstance(item, SliderItem | NumberItem) and item.min is not None and \
            item.max is not None and item.min >= item.max:
        problems.append(f"{path}.max: must be greater than min ({item.min})")
    if isinstance(item, SliderItem) and item.min < item.max:
        k = (item.max - item.min) / item.step
        if not math.isfinite(k) or k > MAX_SLIDER_POSITIONS:
            problems.append(f"{path}.step: {item.step} is too small: a slider has at most "
                            f"{MAX_SLIDER_POSITIONS} steps from min to max")
        elif abs(k - round(k)) > 1e-9:
            problems.append(f"{path}.step: {item.step} does not divide max - min "
                            f"({item.max - item.min})")
    if isinstance(item, ChoiceItem | MultiItem):
        twice = sorted({o for i, o in enumerate(item.options) if o in item.options[:i]})
        if twice:
            problems.append(f"{path}.options: listed more than once: {twice}")
    if isinstance(item, MultiItem):
        # The wide export joins the options ticked with ';', so one must not hold it.
        problems += [f"{path}.options.{k}: {o!r} contains ';', which separates a multi's "
                     "options in the wide export" for k, o in enumerate(item.options) if ";" in o]
    if isinstance(item, LikertItem) and item.attention is not None and not \
            1 <= item.attention <= item.points:
        problems.append(f"{path}.attention: {item.attention} is not one of the answers 1-"
                        f"{item.points}")
    if isinstance(item, ChoiceItem) and item.attention is not None and \
            item.attention not in item.options:
        problems.append(f"{path}.attention: {item.attention!r} is not one of the options "
                        f"{item.options}")
    return problems


def questionnaire_problems(items: list[tuple[int, CustomItem]], path: str) -> list[str]:
    """Item ids unique within a questionnaire (``path``), then each item's own problems;
    ``items`` are the items that validated, each with its index."""
    problems: list[str] = []
    ids = FirstSeen(f"{path}.items", "item id")
    for i, item in items:
        if duplicate := ids.duplicate(item.id, i, f"{path}.items.{i}.id"):
            problems.append(duplicate)
        problems.extend(item_problems(item, f"{path}.items.{i}"))
    return problems
