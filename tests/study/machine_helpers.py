"""A small study and a participant walking it through the step machine alone (no HTTP, no
database): what ``tests/study/test_machine.py`` and ``test_stages.py`` share."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

from app.afs.nse_model import ModelCache
from app.study.bot import ParticipantBot
from app.study.context import SessionContext
from app.study.machine import Outcome, answer_step, current_step, new_session
from app.study.protocol import load_protocol, protocol_from_dict

NOW = "2026-01-01T00:00:00+00:00"
CLOCK = 1_767_225_600_000.0  # 2026-01-01 in epoch milliseconds


def small_context(**changes: Any) -> SessionContext:
    """``vase_pilot`` cut down: two formats, one practice query each with feedback, ties offered
    and resolved at random, two conditions of small budgets; ``changes`` update sections."""
    data = load_protocol("vase_pilot").model_dump(mode="json")
    data["formats"] = ["approval", "ranking"]
    data["training"] |= {"practice_queries": 1, "feedback": True, "skippable": True}
    data["training"]["tutorial"] = {f: t for f, t in data["training"]["tutorial"].items()
                                    if f in data["formats"]}
    data["queries"] |= {"about_the_same": True, "tie_labels": "random"}
    data["conditions"] = [c | {"budget": 4} for c in data["conditions"][1:]]
    for section, value in changes.items():
        data[section] = data[section] | value if isinstance(value, dict) else value
    protocol = protocol_from_dict(data, source="small")
    return SessionContext(protocol, protocol.domain.load(), ModelCache(16))


def reloaded(state: dict[str, Any]) -> dict[str, Any]:
    """The state as a restarted server reads it back from its JSON column."""
    return json.loads(json.dumps(state))


@dataclass
class Walker:
    """A participant answering with the bot; ``through_json`` reloads the state after every
    answer (a server restarted between any two requests)."""

    ctx: SessionContext
    seed: int = 11
    through_json: bool = False
    state: dict[str, Any] = field(init=False)
    bot: ParticipantBot = field(init=False)
    outcomes: list[Outcome] = field(default_factory=list)

    def __post_init__(self) -> None:
        orders = self.ctx.protocol.condition_orders()
        self.state = new_session(self.ctx, list(orders[0]), self.seed, NOW)
        self.bot = ParticipantBot.for_protocol(self.ctx.protocol, seed=self.seed)

    def step(self):
        return current_step(self.ctx, self.state)

    def body(self) -> dict[str, Any]:
        return self.bot.answer(self.step().model_dump(mode="json"))

    def post(self, body: dict[str, Any], step_id: int | None = None) -> Outcome:
        step_id = self.step().step_id if step_id is None else step_id
        outcome = answer_step(self.ctx, self.state, step_id, body, NOW)
        self.state = reloaded(outcome.state) if self.through_json else outcome.state
        self.outcomes.append(outcome)
        return outcome

    def until(self, stage_kind: str, limit: int = 500) -> None:
        """Answer with the bot until the cursor is on a stage of ``stage_kind``."""
        for _ in range(limit):
            if self.stage().kind == stage_kind:
                return
            self.post(self.body())
        raise AssertionError(f"no {stage_kind} stage within {limit} steps")

    def stage(self):
        return self.ctx.outline(self.state["order"])[self.state["stage"]]

    def finish(self, limit: int = 500) -> None:
        self.until("done", limit)
