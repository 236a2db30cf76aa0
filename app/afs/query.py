"""One question to the human about one critical state (what every format asks and answers)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Query:
    """One question to the human about one critical state.

    ``action`` is the robot's action where the format has one (the action to approve, the
    policy's action to correct, or, for DAM, the policy action the demonstration is compared
    with; DAM does not show it). ``options`` are the actions the person may choose from.
    """

    format: str
    state: int
    action: int | None
    options: tuple[int, ...]

    def to_dict(self) -> dict[str, Any]:
        return {"format": self.format, "state": self.state, "action": self.action,
                "options": list(self.options)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Query:
        action = data["action"]
        return cls(format=data["format"], state=int(data["state"]),
                   action=None if action is None else int(action),
                   options=tuple(int(a) for a in data["options"]))
