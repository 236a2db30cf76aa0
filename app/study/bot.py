"""A simulated participant: the engine's simulated human answering the step API's JSON.

``ParticipantBot.answer`` is a plain function from a step (the API's JSON, read through the
typed step contract) to the body a person would post: the stage kind that shows the step says
how (``StageKind.bot_answer``). Queries are answered by ``SimulatedHuman`` (true labels,
softmax over safe actions) from what the query shows; questionnaires get seeded values on each
item's scale.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import TypeAdapter

from app.afs.domains.base import TabularMDP
from app.afs.formats import Query
from app.afs.human import SimulatedHuman
from app.afs.preferences import PreferenceModel
from app.afs.streams import bot_streams
from app.study.protocol import Protocol
from app.study.stages import STAGE_OF_STEP, Step
from app.study.steps import ItemView, QueryView

_STEP = TypeAdapter(Step)


class ParticipantBot:
    """Answers every kind of step; ``skip_rate`` declines skippable queries at that rate."""

    def __init__(self, mdp: TabularMDP, human: SimulatedHuman, rng: np.random.Generator,
                 skip_rate: float = 0.0) -> None:
        self.mdp = mdp
        self.human = human
        self.rng = rng
        self.skip_rate = skip_rate

    @classmethod
    def for_protocol(cls, protocol: Protocol, seed: int = 0,
                     skip_rate: float = 0.0) -> ParticipantBot:
        """A bot for ``protocol``'s domain whose human answers every format when asked (its
        ratings are the bot's own); it says "About the same" where the protocol offers it."""
        mdp = protocol.domain.load()
        formats = tuple(protocol.formats)
        prefs = PreferenceModel(formats, dict.fromkeys(formats, 1.0), dict.fromkeys(formats, 1.0))
        human_rng, rng = bot_streams(seed)
        human = SimulatedHuman(mdp, prefs, human_rng, ties=protocol.queries.about_the_same)
        return cls(mdp, human, rng, skip_rate=skip_rate)

    def answer(self, step: dict[str, Any]) -> dict[str, Any]:
        """The body to post for ``step`` (the JSON of ``GET .../step``)."""
        typed = _STEP.validate_python(step)
        return STAGE_OF_STEP[typed.kind].bot_answer(typed, self)

    def answer_query(self, view: QueryView) -> dict[str, Any]:
        """A skip (at ``skip_rate``, where allowed) or the simulated human's answer, as posted
        (its typed answer's JSON is also the body of its format)."""
        if view.skippable and self.rng.random() < self.skip_rate:
            return {"skip": True}
        return self.human.answer(self.query(view)).to_json(self.mdp)

    def query(self, view: QueryView) -> Query:
        """What the query asks, as the engine's query (a hidden DAM action is not needed)."""
        options = tuple(self.mdp.action_index(a) for a in view.actions)
        action = self.mdp.action_index(view.action) if view.action else options[0]
        return Query(view.format, view.state.id, action, options)

    def item_value(self, item: ItemView) -> float | str | list[str]:
        """A seeded answer of the item's type."""
        if item.type == "choice":
            return str(self.rng.choice(item.options))
        if item.type == "multi":
            return [o for o in item.options if self.rng.random() < 0.5]
        if item.type == "text":
            return "An answer."
        if item.type == "number":
            lo = item.min if item.min is not None else 0
            hi = item.max if item.max is not None else lo + 100
            return float(int(self.rng.integers(int(lo), int(hi) + 1))) if item.step else \
                float(self.rng.uniform(lo, hi))
        return self.scale_value(item)

    def scale_value(self, item: ItemView) -> float:
        """A seeded value on the item's scale."""
        n = int(round((item.max - item.min) / item.step))
        return float(item.min + item.step * int(self.rng.integers(0, n + 1)))
