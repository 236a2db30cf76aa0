"""A synthetic long export (``questionnaires.csv``) big enough for significant effects.

Sixteen participants complete four conditions (Latin-square orders); number 17 misses the last
condition; number 18 is withdrawn and number 19 is a test participant, both with complete data
far from everyone else's, so including either would change every result. NASA-TLX has a strong
condition effect with equal variances (sphericity holds); RoSAS competence has an effect and
one condition with a much larger variance (sphericity fails); warmth has no effect.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from app.analysis.measure_names import item_measure
from app.study.questionnaires import ROSAS_FACTORS, TLX_DIMENSIONS

CONDITIONS = ("ri", "afs_random_states", "afs_fixed_dam", "afs")
N_COMPLETE = 16
INCOMPLETE, WITHDRAWN, TEST = 17, 18, 19
_TLX_EFFECT = {"ri": 0.0, "afs_random_states": 0.2, "afs_fixed_dam": 0.8, "afs": 1.4}
_COMPETENCE_EFFECT = {"ri": 0.0, "afs_random_states": 0.4, "afs_fixed_dam": 1.3, "afs": 2.2}
_COMPETENCE_NOISE = {"ri": 0.3, "afs_random_states": 0.3, "afs_fixed_dam": 0.4, "afs": 2.2}


def synthetic_long(seed: int = 7) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    rows = []
    for p in range(1, TEST + 1):
        status = {WITHDRAWN: "withdrawn", INCOMPLETE: "active"}.get(p, "completed")
        order = list(np.roll(CONDITIONS, p % len(CONDITIONS)))
        if p == INCOMPLETE:
            order = order[:-1]
        base = rng.normal(3.5, 0.7)
        outlier = 3.0 if p in (WITHDRAWN, TEST) else 0.0  # far from the others
        for position, condition in enumerate(order):
            who = {"participant": p, "label": "synthetic", "status": status,
                   "is_test": p == TEST, "phase": "condition", "condition": condition,
                   "order_position": position, "format": None, "timing": "after"}
            tlx = base + _TLX_EFFECT[condition] + outlier
            rows += [{**who, "questionnaire": "nasa_tlx", "instrument": "nasa_tlx", "item": d,
                      "value": _clip(tlx + rng.normal(0, 0.5), 1, 7),
                      "step_id": 100 + 10 * position} for d in TLX_DIMENSIONS]
            shift = rng.normal(0, _COMPETENCE_NOISE[condition])
            for factor, items in ROSAS_FACTORS.items():
                level = {"competence": 4 + _COMPETENCE_EFFECT[condition] + shift - outlier,
                         "warmth": 4.5 + outlier, "discomfort": 3.0}[factor]
                rows += [{**who, "questionnaire": "rosas", "instrument": "rosas", "item": item,
                          "value": _clip(base - 3.5 + level + rng.normal(0, 0.4), 1, 9),
                          "step_id": 101 + 10 * position} for item in items]
    frame = pd.DataFrame(rows)
    frame["measure"] = [item_measure(i, item) for i, item in
                        zip(frame["instrument"], frame["item"], strict=True)]
    return frame


def write_synthetic(folder: Path, seed: int = 7) -> Path:
    path = folder / "questionnaires.csv"
    synthetic_long(seed).to_csv(path, index=False)
    return path


def _clip(value: float, low: float, high: float) -> float:
    return float(min(max(value, low), high))
