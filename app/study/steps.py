"""The participant's step contract: what ``GET /api/session/{token}/step`` returns, typed.

A step is one of the step models the stage kinds declare (``app.study.stages``: ``Step`` is
their union, told apart by ``kind``), built from the views below; the step machine builds them
and the web layer declares them as its response models, so ``/openapi.json`` documents the
whole contract. What a participant may post back is in :mod:`app.study.bodies`.

Domain-specific descriptions of a state (its features, what the arm carries, the obstacle in a
cell) vary with the domain: :class:`StateView` and :class:`CellView` document the fields every
domain has and carry the others as additional properties.
"""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field


class _View(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Progress(_View):
    """Steps answered so far and an estimate of the whole session's steps."""

    done: int = Field(ge=0)
    total: int = Field(ge=0)


class CellView(BaseModel):
    """A state as a person sees it: its cell (column, row from the top-left, 0-based) and the
    domain's description of it (e.g. ``carrying``, ``obstacle``, ``fragile``)."""

    model_config = ConfigDict(extra="allow", frozen=True)
    cell: list[int] = Field(min_length=2, max_length=2)


class StateView(CellView):
    """The state a query is about: its id (for tooling), cell, features and description."""

    id: int = Field(ge=0)


class QueryView(_View):
    """One question to the participant about one situation, in one feedback format.

    ``action`` is the robot's action when the format shows it (Approval, Correction), else
    null; ``actions`` are the options the answer may name; ``outcomes`` says for each option
    what the clip shows at the end of the move; ``clips`` the address of each option's clip
    (null: the page draws the move itself); ``still`` the state before any move.
    """

    format: str
    format_title: str
    question: str
    state: StateView
    action: str | None
    actions: list[str]
    outcomes: dict[str, CellView]
    clips: dict[str, str | None]
    skippable: bool
    about_the_same: bool = Field(default=False, description="Ranking: the answer may be "
                                                            "{\"tie\": true}")
    iteration: int | None = Field(default=None, description="the learning round, when the "
                                                            "query teaches a condition's robot")
    still: str | None = Field(default=None, description="a still of the state, as the clips "
                                                        "show it (what DAM shows; null: the "
                                                        "page draws the grid)")


class ItemView(_View):
    """One question. ``scale``, ``likert``, ``slider``: the answer is min + k * step, at most
    max; ``number``: a number in [min, max] (each where given), whole when ``step`` is 1;
    ``choice``: one of ``options``; ``multi``: a list of them; ``text``: at most
    ``max_length`` characters in a box of ``lines`` lines."""

    id: str
    text: str
    type: Literal["scale", "likert", "slider", "choice", "multi", "number", "text"] = "scale"
    min: float | None
    max: float | None
    step: float | None
    anchors: list[str] | None = Field(description="labels of the min and max ends")
    options: list[str] | None = None
    required: bool = True
    max_length: int | None = None
    lines: int | None = None


class QuestionnaireView(_View):
    id: str
    title: str
    instrument: str
    instructions: str
    items: list[ItemView]


class RolloutView(_View):
    """One run of the robot's learned policy from the start: states, their cells, actions, and
    the clip of each move (``states[i]`` --``actions[i]``--> ``states[i + 1]``)."""

    states: list[int]
    cells: list[list[int]]
    actions: list[str]
    clips: list[str | None] = Field(description="each move's clip, or null (the page animates "
                                                "the cells itself)")
    clip_ms: list[int | None] = Field(description="each move clip's length in milliseconds")
    stills: list[str | None] = Field(default_factory=list,
                                     description="a still of each state of the run (to show "
                                                 "when the run is paused there)")


class StepBase(_View):
    """What every step has. Each stage kind's module (``app.study.stages``) declares its step
    model on this base; the step's ``kind`` is also the name of the page renderer that draws
    it (``participant.js``), and ``codebook`` says in a sentence what a step of the kind is."""

    codebook: ClassVar[str] = ""

    step_id: int = Field(ge=1, description="post the answer to .../step/{step_id}")
    phase: Literal["training", "condition", "closing"]
    condition: str | None = Field(description="the condition being taught; null in training "
                                              "and closing")
    progress: Progress
    served_at: str = Field(description="when the step was first sent (ISO 8601, UTC)")
    time_left_seconds: float | None = Field(
        default=None, description="the time the session has left, once it is short "
        "(recruitment.time_limit_minutes); null otherwise")


class PictureView(_View):
    """A picture made by the same renderer as the questions' clips, with its caption."""

    url: str
    caption: str
    duration_ms: int = Field(description="how long the clip plays before it loops (0: a still)")
