"""Reward inference with rationality (beta) modelling, the RI baseline (Ghosal et al. 2023).

The human is modelled as Boltzmann-rational in each format f with rationality beta_f: among the
answers a query admits, one with utility u is given with probability proportional to
exp(beta_f * u), where utilities come from the NSE reward r = -R_N. beta_f is fitted by maximum
likelihood on calibration answers whose true labels are known. The robot keeps a posterior over a
finite set of reward hypotheses (a label for every distinct (state features, action) row) and asks
in the format with the highest expected information gain (entropy reduction) about them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, ClassVar

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.special import logsumexp

from app.afs.domains.base import TabularMDP
from app.afs.formats import Query, get_format
from app.afs.labels import N_LABELS, PENALTY
from app.afs.preferences import PreferenceModel
from app.afs.selection import FormatContext, _argmax_format

#: Utility of "disapprove" in an Approval query: halfway between no NSE and a mild one.
APPROVAL_REFERENCE = -PENALTY[1] / 2
BETA_BOUNDS = (1e-2, 1e2)

PenaltyFn = Callable[[int, int], np.ndarray]  # (state, action) -> penalty per hypothesis, (M,)


def _alternatives(query: Query) -> list[Any]:
    """Every answer a query admits, in a fixed order (the Boltzmann choice set)."""
    if query.format == "approval":
        return [True, False]
    if query.format == "annotated_approval":
        return list(range(N_LABELS))
    if query.format == "annotated_correction":
        others = [a for a in query.options if a != query.action]
        return [(query.action, None)] + [(a, sev) for a in others for sev in (1, 2)]
    return list(query.options)  # ranking, correction (robot's own action = accept), dam


def _utilities(query: Query, penalty: PenaltyFn) -> np.ndarray:
    """Utility of each alternative under each hypothesis, shape (M, n_alternatives)."""
    s, fmt = query.state, query.format
    if fmt == "approval":
        reward = -penalty(s, query.action)
        return np.stack([reward, np.full_like(reward, APPROVAL_REFERENCE)], axis=1)
    if fmt == "annotated_approval":
        pen = penalty(s, query.action)
        return -np.abs(PENALTY[None, :] - pen[:, None])  # closer severity = likelier label
    if fmt == "annotated_correction":
        robot_pen = penalty(s, query.action)
        cols = [-robot_pen]
        for a, sev in _alternatives(query)[1:]:
            cols.append(-penalty(s, a) - np.abs(PENALTY[sev] - robot_pen))
        return np.stack(cols, axis=1)
    return np.stack([-penalty(s, a) for a in query.options], axis=1)


def _answer_index(query: Query, answer: Mapping[str, Any], mdp: TabularMDP) -> int:
    """Which alternative a raw answer is."""
    parsed = get_format(query.format).parse_answer(query, answer, mdp)
    fmt = query.format
    if fmt == "approval":
        return 0 if parsed["approve"] else 1
    if fmt == "annotated_approval":
        return int(parsed["label"])
    if fmt == "ranking":
        return query.options.index(parsed["preferred"])
    if fmt == "dam":
        return query.options.index(parsed["demonstration"])
    chosen = parsed["correction"]
    if fmt == "correction":
        return query.options.index(query.action if chosen is None else chosen)
    key = (query.action, None) if chosen is None else (chosen, int(parsed["severity"]))
    return _alternatives(query).index(key)


def _log_choice_probs(query: Query, penalty: PenaltyFn, beta: float) -> np.ndarray:
    """log P(answer | hypothesis) for every alternative, shape (M, n_alternatives)."""
    logits = beta * _utilities(query, penalty)
    return logits - logsumexp(logits, axis=1, keepdims=True)


def fit_rationality(mdp: TabularMDP, calibration: Sequence[tuple[Query, Mapping[str, Any]]],
                    formats: Sequence[str] = (), default: float = 1.0) -> dict[str, float]:
    """Maximum-likelihood beta_f per format from answers whose true labels the domain knows.

    Parameters
    ----------
    calibration : sequence of (query, raw answer)
        E.g. a participant's training-phase answers.
    formats : sequence of str
        Formats to report; those without calibration data get ``default``.
    """
    truth: PenaltyFn = lambda s, a: PENALTY[mdp.true_labels[s, a]][None]  # noqa: E731
    by_format: dict[str, list[tuple[Query, int]]] = {}
    for query, answer in calibration:
        by_format.setdefault(query.format, []).append((query, _answer_index(query, answer, mdp)))
    betas = {f: default for f in formats}
    for fmt, items in by_format.items():
        def neg_log_lik(log_beta: float, items=items) -> float:
            beta = float(np.exp(log_beta))
            return -sum(float(_log_choice_probs(q, truth, beta)[0, i]) for q, i in items)

        result = minimize_scalar(neg_log_lik, bounds=tuple(np.log(BETA_BOUNDS)), method="bounded")
        betas[fmt] = float(np.exp(result.x))  # argmax_beta sum log P(answer | R_N, beta)
    return betas


def _entropy(log_w: np.ndarray) -> float:
    w = np.exp(log_w - logsumexp(log_w))
    return float(-(w * np.log(np.clip(w, 1e-300, None))).sum())


class RIFormatSelector:
    """Chooses the format of highest expected information gain about the reward hypotheses.

    Parameters
    ----------
    betas : mapping of format -> rationality, optional
        Fitted with ``fit_rationality``; missing formats use 1.0.
    n_hypotheses : int
        Size of the hypothesis set (the first hypothesis is "everything is safe").
    n_samples : int
        Monte Carlo samples of the answers for the expected posterior entropy.
    random_state : int
        Seeds the hypothesis set.
    """

    kind: ClassVar[str] = "ri"

    def __init__(self, betas: Mapping[str, float] | None = None, n_hypotheses: int = 128,
                 n_samples: int = 16, random_state: int = 0) -> None:
        self.betas = dict(betas or {})
        self.n_hypotheses = n_hypotheses
        self.n_samples = n_samples
        self.random_state = random_state

    def setup(self, mdp: TabularMDP, preferences: PreferenceModel) -> None:
        flat = mdp.sa_features.reshape(mdp.n_states * mdp.n_actions, -1)
        rows, inverse = np.unique(flat, axis=0, return_inverse=True)
        self.row_of_ = inverse.reshape(mdp.n_states, mdp.n_actions)
        rng = np.random.default_rng(self.random_state)
        self.hypotheses_ = rng.integers(0, N_LABELS, size=(self.n_hypotheses, len(rows)))
        self.hypotheses_[0] = 0
        self.log_weights_ = np.zeros(self.n_hypotheses)

    def _penalty(self, s: int, a: int) -> np.ndarray:
        return PENALTY[self.hypotheses_[:, self.row_of_[s, a]]]

    def _beta(self, fmt: str) -> float:
        return float(self.betas.get(fmt, 1.0))

    def expected_information_gain(self, queries: Sequence[Query],
                                  rng: np.random.Generator) -> float:
        """H(w) - E_answers[H(w | answers)], answers simulated from the current posterior."""
        if not queries:
            return 0.0
        beta = self._beta(queries[0].format)
        log_probs = [_log_choice_probs(q, self._penalty, beta) for q in queries]
        weights = np.exp(self.log_weights_ - logsumexp(self.log_weights_))
        prior_entropy = _entropy(self.log_weights_)
        posterior_entropy = 0.0
        for h in rng.choice(self.n_hypotheses, size=self.n_samples, p=weights):
            log_w = self.log_weights_.copy()
            for lp in log_probs:
                answer = rng.choice(lp.shape[1], p=np.exp(lp[h]))
                log_w += lp[:, answer]
            posterior_entropy += _entropy(log_w) / self.n_samples
        return prior_entropy - posterior_entropy

    def select(self, ctx: FormatContext) -> tuple[str, dict[str, float]]:
        gains = {}
        for f in ctx.preferences.formats:
            queries = get_format(f).make_queries(ctx.states, ctx.mdp, ctx.policy, ctx.rng)
            gains[f] = self.expected_information_gain(queries, ctx.rng)
        return _argmax_format(gains, ctx.rng), gains

    def update(self, queries: Sequence[Query], answers: Sequence[Mapping[str, Any] | None],
               mdp: TabularMDP) -> None:
        """Bayes' rule: w(h) <- w(h) * prod_i P(answer_i | h, beta_f)."""
        for query, answer in zip(queries, answers, strict=True):
            if answer is None:
                continue
            lp = _log_choice_probs(query, self._penalty, self._beta(query.format))
            self.log_weights_ += lp[:, _answer_index(query, answer, mdp)]
        self.log_weights_ -= logsumexp(self.log_weights_)

    def params(self) -> dict[str, Any]:
        return {"betas": self.betas, "n_hypotheses": self.n_hypotheses,
                "n_samples": self.n_samples, "random_state": self.random_state}

    def get_state(self) -> dict[str, Any]:
        return {"log_weights": self.log_weights_.tolist()}

    def set_state(self, state: Mapping[str, Any]) -> None:
        self.log_weights_ = np.asarray(state["log_weights"], dtype=float)
