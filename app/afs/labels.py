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


def highest_score_label(scores: np.ndarray, classes: np.ndarray) -> np.ndarray:
    """The label of highest score in each row; an exact tie goes to the MORE SEVERE label.

    The one tie rule of the NSE model, used wherever a label is decided from label weights:
    a forest's mean class probabilities (prediction), a training row's label counts (what
    "the row's label" means when its fit is measured) and the cross-validation's predictions.
    When the evidence for "safe" and "severe" is equal, the penalty that plans as if the NSE
    were real errs on the safe side (a mispredicted NSE costs a detour, a missed one the
    side effect); the first-class rule of ``argmax`` instead gave every tie to "safe".

    Parameters
    ----------
    scores : ndarray, shape (n, k)
        Weights of the ``k`` labels in ``classes`` for each row (probabilities or counts).
    classes : ndarray of int, shape (k,)
        The label codes of the columns, in increasing order (more severe = larger code).

    Returns
    -------
    ndarray of int, shape (n,)
    """
    scores = np.asarray(scores)
    last = scores.shape[1] - 1
    # argmax takes the first maximum; on the reversed columns that is the last, most severe.
    return np.asarray(classes).take(last - np.argmax(scores[:, ::-1], axis=1), axis=0)
