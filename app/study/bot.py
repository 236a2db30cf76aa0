"""A simulated participant: the engine's simulated human answering the step API's JSON.

``bot_answer`` is a plain function from a step (as the API returns it) to the body a person
would post. Queries are answered by ``SimulatedHuman`` (true labels, softmax over safe actions);
questionnaires get seeded values on each item's scale.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from app.afs.domains.base import TabularMDP
from app.afs.formats import Query
from app.afs.human import SimulatedHuman


class ParticipantBot:
    """Answers every kind of step; ``skip_rate`` declines skippable queries at that rate."""

    def __init__(self, mdp: TabularMDP, human: SimulatedHuman, rng: np.random.Generator,
                 skip_rate: float = 0.0) -> None:
        self.mdp = mdp
        self.human = human
        self.rng = rng
        self.skip_rate = skip_rate

    def answer(self, step: dict[str, Any]) -> dict[str, Any]:
        kind = step["kind"]
        if kind in ("consent", "instructions", "rollout"):
            return {"ack": True}
        if kind == "questionnaire":
            return {"answers": {item["id"]: self._value(item)
                                for item in step["questionnaire"]["items"]}}
        if kind == "query":
            view = step["query"]
            if view["skippable"] and self.rng.random() < self.skip_rate:
                return {"skip": True}
            return self.human.answer(self.query(view))
        raise ValueError(f"the bot cannot answer a {kind!r} step")

    def query(self, view: dict[str, Any]) -> Query:
        """The engine query behind a query view (the robot's hidden DAM action is not needed)."""
        options = tuple(self.mdp.action_index(a) for a in view["actions"])
        action = self.mdp.action_index(view["action"]) if view["action"] else options[0]
        return Query(view["format"], int(view["state"]["id"]), action, options)

    def _value(self, item: dict[str, Any]) -> float:
        n = int(round((item["max"] - item["min"]) / item["step"]))
        return float(item["min"] + item["step"] * int(self.rng.integers(0, n + 1)))
