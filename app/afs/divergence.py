"""Empirical label PMFs and the KL divergence that drives AFS.

Both the collected feedback ``p`` and the model's predictions ``q`` are categorical labels per
(state, action). AFS compares them state by state through their empirical PMFs over the three
NSE categories (Sec. "Critical States Selection": p-hat and q-hat are "the average occurrence
of each NSE category across the actions") and the divergence D_KL(p-hat || q-hat), which feeds
the cluster information gain (Eq. 1-2), the format value V_f (Eq. 3) and the stopping rule.

Smoothing
---------
q-hat is very often zero in some category (q starts all safe, Alg. 2 l.2), so the raw divergence
would be infinite as soon as the human reports a single NSE. Both PMFs are therefore smoothed as
``(x + epsilon) / (1 + 3 epsilon)`` before the divergence is taken. The map is affine and
injective, so the smoothed vectors still sum to one and D_KL is still 0 exactly when
p-hat == q-hat.

``KL_EPSILON = 1e-3`` is chosen so that a disagreement stays a *large* divergence: a category
with mass m in p-hat and none in q-hat contributes about ``m * ln(m / epsilon)``, i.e. roughly
``ln(1 / epsilon) ~ 6.9`` nats per unit of mass (the worst case, p-hat and q-hat on different
categories, is ``ln(1 + 1 / epsilon) / (1 + 3 epsilon) ~ 6.89`` nats). A single disagreeing
action among four (m = 0.25, the worked example) still gives ~1.17 nats, far above the ~0 of an
agreeing state, while the divergence stays bounded, so ratios such as IG(k) / sum IG
(Alg. 1 l.4) and psi / (V_f C) (Eq. 4) never see infinities. A much smaller epsilon would make
every disagreement count as ~ln(1/epsilon) whatever its size; a much larger one would blur
p-hat towards uniform.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from app.afs.labels import N_LABELS

#: Additive smoothing of both PMFs before D_KL (see the module docstring for the choice).
KL_EPSILON = 1e-3


def label_pmf(
    labels: np.ndarray,
    mask: np.ndarray | None = None,
    *,
    on_empty: Literal["raise", "nan"] = "raise",
) -> np.ndarray:
    """Empirical PMF of NSE label codes over the three categories, along the last axis.

    Parameters
    ----------
    labels : array_like of int, shape (..., A)
        Label codes (0 safe, 1 mild, 2 severe); typically rows are states and columns actions.
        Entries where ``mask`` is False are ignored and may hold any integer (e.g. -1).
    mask : array_like of bool, shape (..., A), optional
        Entries to count, typically the valid actions. Broadcast against ``labels``. By default
        every entry counts.
    on_empty : {"raise", "nan"}, default "raise"
        What to do with a row in which no entry is counted. It has no empirical PMF, and any
        filler (all safe, uniform) would silently enter D_KL as if it were data, so by default a
        ``ValueError`` is raised. With ``"nan"`` such rows are all-NaN, for callers that select
        the rows they use afterwards (NaN then propagates through :func:`kl_divergence`).

    Returns
    -------
    ndarray of float, shape (..., 3)
        ``pmf[..., l]`` is the fraction of counted entries of the row that carry label ``l``.

    Raises
    ------
    ValueError
        If a counted entry is not a label code, or a row has no counted entry and
        ``on_empty="raise"``.

    Examples
    --------
    The paper's worked example, p(s) = [2, 0, 0, 0] (Sec. "Critical States Selection"):

    >>> label_pmf([2, 0, 0, 0])
    array([0.75, 0.  , 0.25])
    """
    if on_empty not in ("raise", "nan"):
        raise ValueError(f"on_empty must be 'raise' or 'nan', got {on_empty!r}")
    labels = np.asarray(labels)
    if labels.ndim == 0:
        raise ValueError("labels must have at least one axis (the actions)")
    if not np.issubdtype(labels.dtype, np.integer):
        raise ValueError(f"labels must be integer codes, got dtype {labels.dtype}")
    if mask is None:
        mask = np.ones(labels.shape, dtype=bool)
    else:
        mask = np.broadcast_to(np.asarray(mask, dtype=bool), labels.shape)
    counted = labels[mask]
    if counted.size and (counted.min() < 0 or counted.max() >= N_LABELS):
        raise ValueError(
            f"label codes must lie in [0, {N_LABELS}), got values {np.unique(counted)}"
        )
    # counts[..., l] = #{a : mask(s, a) and label(s, a) = l}: one broadcast comparison, no loop.
    one_hot = (labels[..., None] == np.arange(N_LABELS)) & mask[..., None]
    counts = one_hot.sum(axis=-2, dtype=float)
    totals = counts.sum(axis=-1, keepdims=True)
    empty = totals[..., 0] == 0
    if empty.any() and on_empty == "raise":
        raise ValueError(
            f"{int(empty.sum())} row(s) have no counted entry, so no empirical PMF; "
            "pass on_empty='nan' to get NaN rows instead"
        )
    # p-hat(l | s) = count(l) / #counted actions (Sec. "Critical States Selection").
    with np.errstate(invalid="ignore", divide="ignore"):
        return counts / totals


def smooth_pmf(pmf: np.ndarray, epsilon: float = KL_EPSILON) -> np.ndarray:
    """Additively smoothed PMF ``(pmf + epsilon) / (1 + 3 epsilon)`` along the last axis.

    Parameters
    ----------
    pmf : array_like of float, shape (..., 3)
        PMFs over the three NSE categories.
    epsilon : float, default KL_EPSILON
        Pseudo-mass added to every category; must be >= 0.

    Returns
    -------
    ndarray of float, shape (..., 3)
        Smoothed PMFs; they still sum to one.
    """
    pmf = np.asarray(pmf, dtype=float)
    if epsilon < 0:
        raise ValueError(f"epsilon must be >= 0, got {epsilon}")
    # Smoothing of p-hat and q-hat before D_KL (Eq. 2), see the module docstring.
    return (pmf + epsilon) / (1.0 + N_LABELS * epsilon)


def kl_divergence(
    p_hat: np.ndarray, q_hat: np.ndarray, epsilon: float = KL_EPSILON
) -> np.ndarray:
    """Row-wise D_KL(p-hat || q-hat) in nats between smoothed label PMFs.

    Parameters
    ----------
    p_hat : array_like of float, shape (..., 3)
        PMFs of the collected feedback p (see :func:`label_pmf`).
    q_hat : array_like of float, shape (..., 3)
        PMFs of the model's predictions q; broadcast against ``p_hat``.
    epsilon : float, default KL_EPSILON
        Smoothing applied to both PMFs (:func:`smooth_pmf`). With ``epsilon=0`` the divergence
        is the raw one (``inf`` where q-hat is 0 and p-hat is not).

    Returns
    -------
    ndarray of float, shape (...)
        The divergence of each row; a 0-d array for single PMFs.
    """
    p_hat = np.asarray(p_hat, dtype=float)
    q_hat = np.asarray(q_hat, dtype=float)
    if p_hat.shape[-1:] != (N_LABELS,) or q_hat.shape[-1:] != (N_LABELS,):
        raise ValueError(
            f"PMFs must have {N_LABELS} categories on the last axis, "
            f"got shapes {p_hat.shape} and {q_hat.shape}"
        )
    p = smooth_pmf(p_hat, epsilon)
    q = smooth_pmf(q_hat, epsilon)
    # D_KL(p || q) = sum_l p(l|s) log(p(l|s) / q(l|s)) (Eq. 2); terms with p(l|s) = 0 are 0.
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(p > 0, p * np.log(p / q), 0.0)
    return np.where(np.isnan(p).any(axis=-1) | np.isnan(q).any(axis=-1), np.nan, terms.sum(-1))


def label_divergence(
    p_labels: np.ndarray,
    q_labels: np.ndarray,
    mask: np.ndarray | None = None,
    epsilon: float = KL_EPSILON,
) -> np.ndarray:
    """D_KL(p-hat || q-hat) per row, straight from two label tables.

    Parameters
    ----------
    p_labels, q_labels : array_like of int, shape (..., A)
        Feedback labels p and predicted labels q (rows = states, columns = actions).
    mask : array_like of bool, shape (..., A), optional
        Entries counted in both PMFs (typically the valid actions).
    epsilon : float, default KL_EPSILON
        Smoothing, see :func:`kl_divergence`.

    Returns
    -------
    ndarray of float, shape (...)
        ``kl_divergence(label_pmf(p_labels, mask), label_pmf(q_labels, mask), epsilon)``.
    """
    return kl_divergence(label_pmf(p_labels, mask), label_pmf(q_labels, mask), epsilon)
