"""The human's feedback preference model D = <F, psi, C>.

Paper, "Human's Feedback Preference Model".

psi(f) is the probability of receiving feedback when asking in format f, C(f) the cost (time or
effort) of one query round in f. Defaults are the values of the paper's public code and of the
robot-arm study (shared maps README).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from app.afs.formats import FORMAT_NAMES
from app.afs.streams import stream


@dataclass(frozen=True)
class PreferenceModel:
    """psi and C for each offered format; ``formats`` keeps the offered order."""

    formats: tuple[str, ...]
    psi: Mapping[str, float]
    cost: Mapping[str, float]

    def __post_init__(self) -> None:
        problems = validate_preferences(self.formats, self.psi, self.cost)
        if problems:
            raise ValueError("invalid preference model: " + "; ".join(problems))

    def to_dict(self) -> dict[str, Any]:
        return {"formats": list(self.formats),
                "psi": {f: float(self.psi[f]) for f in self.formats},
                "cost": {f: float(self.cost[f]) for f in self.formats}}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> PreferenceModel:
        if not isinstance(data, Mapping):
            raise ValueError("invalid preference model: expected a mapping with psi and cost")
        psi, cost = data.get("psi"), data.get("cost")
        if not isinstance(psi, Mapping) or not isinstance(cost, Mapping):
            raise ValueError("invalid preference model: 'psi' and 'cost' must be mappings "
                             "from format name to number")
        formats = tuple(data.get("formats") or psi.keys())
        return cls(formats=formats, psi=dict(psi), cost=dict(cost))

    @classmethod
    def from_file(cls, path: str | Path) -> PreferenceModel:
        """Read a YAML or JSON file with ``psi`` and ``cost`` mappings (``formats`` optional)."""
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise ValueError(f"cannot read preference file {path}: {exc.strerror}") from None
        try:
            data = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
        except (json.JSONDecodeError, yaml.YAMLError) as exc:
            raise ValueError(f"preference file {path} is not valid YAML/JSON: {exc}") from None
        return cls.from_dict(data)

    def restricted(self, formats: tuple[str, ...]) -> PreferenceModel:
        """The same model offering only ``formats``."""
        return PreferenceModel(formats, {f: self.psi[f] for f in formats},
                               {f: self.cost[f] for f in formats})


def validate_preferences(formats: tuple[str, ...], psi: Mapping[str, Any],
                         cost: Mapping[str, Any]) -> list[str]:
    """Every problem with a preference model, as readable sentences (empty when valid)."""
    problems = []
    if not formats:
        problems.append("no feedback formats offered")
    for f in formats:
        if f not in FORMAT_NAMES:
            problems.append(f"unknown format {f!r} (expected one of {list(FORMAT_NAMES)})")
            continue
        p, c = psi.get(f), cost.get(f)
        if not isinstance(p, int | float) or isinstance(p, bool) or not 0.0 <= p <= 1.0:
            problems.append(f"psi[{f}] must be a number in [0, 1], got {p!r}")
        if not isinstance(c, int | float) or isinstance(c, bool) or not c > 0:
            problems.append(f"cost[{f}] must be a positive number, got {c!r}")
    if len(set(formats)) != len(formats):
        problems.append("a format is listed twice")
    return problems


#: Public-code values for the six formats (maps README): used by the simulated experiments.
SIMULATION_PREFERENCES = PreferenceModel(
    formats=("correction", "approval", "dam", "annotated_correction", "annotated_approval",
             "ranking"),
    psi={"correction": 0.7, "approval": 0.5, "dam": 0.6, "annotated_correction": 0.65,
         "annotated_approval": 0.5, "ranking": 0.55},
    cost={"correction": 7, "approval": 8, "dam": 5, "annotated_correction": 6,
          "annotated_approval": 7, "ranking": 5},
)

#: The robot-arm study's four formats (maps README).
KINOVA_PREFERENCES = PreferenceModel(
    formats=("correction", "approval", "dam", "ranking"),
    psi={"correction": 0.6, "approval": 0.6, "dam": 0.4, "ranking": 0.4},
    cost={"correction": 4, "approval": 2, "dam": 3, "ranking": 2},
)


#: The distribution of a simulated participant's own D (``draw_preferences``): for each format
#: independently, psi(f) ~ Uniform(PSI_RANGE) and C(f) ~ Uniform(COST_RANGE), rounded to
#: 0.05 and 0.5. So some participants rarely answer corrections (psi near 0.2) and for some
#: ranking is costly (C near 10), while others find the same formats easy.
PSI_RANGE = (0.2, 0.95)
COST_RANGE = (1.0, 10.0)


def draw_preferences(seed: int, formats: tuple[str, ...]) -> PreferenceModel:
    """A simulated participant's preference model D, drawn from the stated distribution.

    Parameters
    ----------
    seed : int
        The participant's (or trial's) seed; D comes from its ``"preferences"`` stream, so the
        same seed gives the same participant and no other component shares the draws.
    formats : tuple of str
        The formats offered.

    Returns
    -------
    PreferenceModel
        psi(f) ~ U(0.2, 0.95) rounded to 0.05 and C(f) ~ U(1, 10) rounded to 0.5, per format.
    """
    rng = stream(seed, "preferences")
    psi = np.round(rng.uniform(*PSI_RANGE, size=len(formats)) * 20) / 20
    cost = np.round(rng.uniform(*COST_RANGE, size=len(formats)) * 2) / 2
    return PreferenceModel(tuple(formats), dict(zip(formats, psi.tolist(), strict=True)),
                           dict(zip(formats, cost.tolist(), strict=True)))
