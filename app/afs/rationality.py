"""The Boltzmann-rational human of RI (Ghosal et al. 2023), and fitting its rationality beta.

In each format f the human is modelled as choosing among the answers a query admits with
probability proportional to exp(beta_f * u), where u is the answer's utility under a penalty
hypothesis (the NSE reward r = -R_N):

- Approval: approve has utility -R_N(s, a); disapprove the reference -2.5 (halfway between no
  NSE and a mild one).
- Annotated Approval: label l has utility -|penalty(l) - R_N(s, a)| (the closer severity).
- Correction, DAM: choosing action a (the robot's own action for an acceptance) has -R_N(s, a).
- Annotated Correction: accepting has -R_N(s, a_robot); correcting to a with severity l has
  -R_N(s, a) - |penalty(l) - R_N(s, a_robot)|.
- Ranking: each of the two actions has -R_N(s, a). With ``ties`` the choice set also holds
  "about the same", with the mean of the two utilities (Davidson's tie model with nu = 1: a tie
  is likely when the two penalties are close, and as likely as either preference when they are
  equal). A tie broken at random afterwards is still a tie to this model: the random pick
  carries no information about the penalty.

beta_f is the maximum a posteriori estimate from calibration answers whose true penalties are
known, under a log-normal prior (median 1, log-sd 1) within [0.1, 10]: without a prior, 4
answers per format drove the estimate to the search bounds (100 for the approval formats, 0.09
for correction and ranking in vase).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping, Sequence
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.special import logsumexp

from app.afs.answers import (
    Answer,
    ApprovalAnswer,
    DemonstrationAnswer,
    LabelAnswer,
    RankingAnswer,
)
from app.afs.domains.base import TabularMDP
from app.afs.formats import Query
from app.afs.labels import N_LABELS, PENALTY

#: Utility of "disapprove" in an Approval query: halfway between no NSE and a mild one.
APPROVAL_REFERENCE = -PENALTY[1] / 2
#: Sensible range of beta: at 0.1 a 5-point difference in penalty moves the odds 1.6 : 1, at 10
#: a 1-point difference e^10 : 1.
BETA_BOUNDS = (0.1, 10.0)
#: Log-normal prior of beta: median and standard deviation of log beta.
BETA_PRIOR_MEDIAN = 1.0
BETA_PRIOR_LOG_SD = 1.0

#: (states, actions) -> penalty per hypothesis, shape (M, *states.shape); ints work too.
PenaltyFn = Callable[[Any, Any], np.ndarray]


def _has_tie(query: Query, ties: bool) -> bool:
    return ties and query.format == "ranking" and len(query.options) == 2


def n_alternatives(query: Query, ties: bool = True) -> int:
    """The size of the query's Boltzmann choice set."""
    if query.format == "approval":
        return 2
    if query.format == "annotated_approval":
        return N_LABELS
    if query.format == "annotated_correction":
        return 1 + 2 * sum(a != query.action for a in query.options)
    return len(query.options) + _has_tie(query, ties)


def answer_index(query: Query, parsed: Answer, mdp: TabularMDP,
                 ties: bool = True) -> int | None:
    """Which alternative a typed answer is; None for a tie the choice set does not hold."""
    if isinstance(parsed, ApprovalAnswer):
        return 0 if parsed.approve else 1
    if isinstance(parsed, LabelAnswer):
        return int(parsed.label)
    if isinstance(parsed, RankingAnswer):
        if parsed.tie:
            return len(query.options) if _has_tie(query, ties) else None
        return query.options.index(parsed.preferred)
    if isinstance(parsed, DemonstrationAnswer):
        return query.options.index(parsed.demonstration)
    chosen = parsed.correction
    if query.format == "correction":
        return query.options.index(query.action if chosen is None else chosen)
    if chosen is None:
        return 0
    others = [a for a in query.options if a != query.action]
    return 1 + 2 * others.index(chosen) + (int(parsed.severity) - 1)


def stacked_utilities(queries: Sequence[Query], penalty: PenaltyFn,
                      ties: bool = True) -> np.ndarray:
    """Utilities of queries of one format and choice-set size, shape (Q, M, n_alternatives)."""
    fmt = queries[0].format
    states = np.array([q.state for q in queries])
    if fmt in ("approval", "annotated_approval", "annotated_correction"):
        robot = penalty(states, np.array([q.action for q in queries]))  # (M, Q)
        if fmt == "approval":
            utilities = np.stack([-robot, np.full_like(robot, APPROVAL_REFERENCE)], axis=2)
        elif fmt == "annotated_approval":
            utilities = -np.abs(PENALTY[None, None, :] - robot[:, :, None])
        else:
            others = np.array([[a for a in q.options if a != q.action] for q in queries],
                              dtype=int).reshape(len(queries), -1)
            severity = PENALTY[[1, 2]]  # mild, severe: the order of ``answer_index``
            corrected = (-penalty(states[:, None], others)[..., None]
                         - np.abs(severity - robot[:, :, None, None]))
            utilities = np.concatenate(
                [-robot[:, :, None], corrected.reshape(*robot.shape, -1)], axis=2)
    else:
        options = np.array([q.options for q in queries])
        utilities = -penalty(states[:, None], options)
        if _has_tie(queries[0], ties):  # "about the same": the mean utility (Davidson)
            utilities = np.concatenate([utilities, utilities.mean(axis=2, keepdims=True)],
                                       axis=2)
    return np.ascontiguousarray(utilities.transpose(1, 0, 2))


def grouped_log_choice_probs(queries: Sequence[Query], penalty: PenaltyFn, beta: float,
                             keys: Sequence[Hashable] | None = None, ties: bool = True
                             ) -> list[tuple[list[int], np.ndarray, np.ndarray]]:
    """log P(answer | hypothesis, beta) of the queries, in groups of one choice-set size.

    Returns, per group, (indices of its queries, the row of each of them in the
    log-probabilities, log-probabilities of shape (R, M, n_alternatives)). Queries with equal
    ``keys`` (e.g. the same format on the same feature rows, so the same utilities) share a row.
    """
    keys = keys if keys is not None else range(len(queries))
    groups: dict[tuple[str, int], tuple[list[int], dict[Hashable, int]]] = {}
    rows = []
    for i, (query, key) in enumerate(zip(queries, keys, strict=True)):
        index, first = groups.setdefault((query.format, n_alternatives(query, ties)), ([], {}))
        index.append(i)
        rows.append(first.setdefault(key, i))
    out = []
    for index, first in groups.values():
        unique = list(first.values())
        position = {q: r for r, q in enumerate(unique)}
        logits = beta * stacked_utilities([queries[i] for i in unique], penalty, ties)
        out.append((index, np.array([position[rows[i]] for i in index]),
                    logits - fast_logsumexp(logits, axis=2)))  # Boltzmann choice
    return out


def log_choice_probs(queries: Sequence[Query], penalty: PenaltyFn, beta: float,
                     keys: Sequence[Hashable] | None = None, ties: bool = True
                     ) -> list[np.ndarray]:
    """log P(answer | hypothesis, beta) of each query, shape (M, n_alternatives) each."""
    out: list[np.ndarray] = [np.empty(0)] * len(queries)
    for index, row, log_probs in grouped_log_choice_probs(queries, penalty, beta, keys, ties):
        for i, r in zip(index, row, strict=True):
            out[i] = log_probs[r]
    return out


def fit_rationality(mdp: TabularMDP, calibration: Sequence[tuple[Query, Mapping[str, Any]]],
                    formats: Sequence[str] = (), default: float = BETA_PRIOR_MEDIAN,
                    ties: bool = True, prior_median: float = BETA_PRIOR_MEDIAN,
                    prior_log_sd: float = BETA_PRIOR_LOG_SD,
                    bounds: tuple[float, float] = BETA_BOUNDS) -> dict[str, float]:
    """beta_f per format: the posterior mode given calibration answers with known penalties.

    Parameters
    ----------
    mdp : TabularMDP
        The domain; its true labels give the penalties the answers are judged by.
    calibration : sequence of (query, raw or typed answer)
        E.g. a participant's training-phase answers.
    formats : sequence of str
        Formats to report; those without calibration data get ``default``.
    default : float
        beta of a format without data (the prior's median by default).
    ties : bool
        Whether Ranking's choice set holds "about the same" (as the study offers it).
    prior_median, prior_log_sd : float
        The log-normal prior: log beta ~ Normal(log prior_median, prior_log_sd).
    bounds : (float, float)
        The range searched.

    Returns
    -------
    dict of str to float
    """
    truth: PenaltyFn = lambda s, a: PENALTY[mdp.true_labels[s, a]][None]  # noqa: E731
    by_format: dict[str, list[tuple[Query, int]]] = {}
    for query, answer in calibration:
        index = answer_index(query, answer, mdp, ties)
        if index is not None:
            by_format.setdefault(query.format, []).append((query, index))
    betas = {f: float(default) for f in formats}
    for fmt, items in by_format.items():
        queries = [q for q, _ in items]

        def neg_log_posterior(log_beta: float, items=items, queries=queries) -> float:
            log_probs = log_choice_probs(queries, truth, float(np.exp(log_beta)), ties=ties)
            log_lik = sum(float(lp[0, i]) for lp, (_, i) in zip(log_probs, items, strict=True))
            log_prior = -0.5 * ((log_beta - np.log(prior_median)) / prior_log_sd) ** 2
            return -(log_lik + log_prior)

        result = minimize_scalar(neg_log_posterior, bounds=tuple(np.log(bounds)),
                                 method="bounded")
        betas[fmt] = float(np.exp(result.x))  # argmax_beta log P(answers | R_N, beta) P(beta)
    return betas


def fast_logsumexp(a: np.ndarray, axis: int = -1) -> np.ndarray:
    """log(sum(exp(a))) along ``axis``, kept as a length-1 axis.

    For finite input this computes what ``scipy.special.logsumexp(a, axis, keepdims=True)``
    (SciPy >= 1.15) computes, in the same operations: the largest terms are taken out of the
    sum, log1p(rest / count) + log(count) + max. It skips SciPy's dispatch, which dominated
    the RI selector's time on its many small arrays.
    """
    if not np.all(np.isfinite(a)):
        return logsumexp(a, axis=axis, keepdims=True)
    a_max = np.max(a, axis=axis, keepdims=True)
    is_max = a == a_max
    count = np.sum(is_max, axis=axis, keepdims=True, dtype=a.dtype)
    rest = np.sum(np.exp(np.where(is_max, -np.inf, a) - a_max), axis=axis, keepdims=True)
    rest = np.where(rest == 0, rest, rest / count)
    return np.log1p(rest) + np.log(count) + a_max
