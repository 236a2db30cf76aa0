"""NSE severity labels and their penalties.

The paper uses three categories: l_a (no NSE), l_m (mild NSE) and l_h (severe NSE), mapped to
penalties 0, 5 and 10 (Sec. "Formalizing NSE Model Learning"; costs as in "Domains, Metrics and
Feedback Formats"). Labels are stored as small integers everywhere so that they index arrays.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class Label(IntEnum):
    """NSE severity label; the integer value is also the class code the classifier predicts."""

    SAFE = 0  # l_a
    MILD = 1  # l_m
    SEVERE = 2  # l_h


N_LABELS = len(Label)

#: Penalty (as a cost) of each label, indexed by the label code: R_N(s, a) = PENALTY[label].
PENALTY = np.array([0.0, 5.0, 10.0])

#: Names used at the edges (JSON answers, CSV exports).
LABEL_NAMES = ("safe", "mild", "severe")


def label_from_name(name: str) -> Label:
    """Return the label called ``name`` ("safe", "mild" or "severe")."""
    try:
        return Label(LABEL_NAMES.index(name))
    except ValueError:
        raise ValueError(f"unknown NSE label {name!r}; expected one of {LABEL_NAMES}") from None
