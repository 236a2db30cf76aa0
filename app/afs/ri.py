"""Reward inference with rationality (beta) modelling, the RI baseline (Ghosal et al. 2023).

RI learns a reward, not labels. As in Ghosal et al., the reward is linear in features: a
hypothesis is a weight vector theta, and its NSE penalty of (s, a) is
R_N(s, a) = max(0, theta . phi(s, a)) over the paper's features phi of the domain (<v, c>,
<f, p>, <b, w, h>; delivery: what the arm carries and what the move runs into). The
hypotheses are ``n_hypotheses`` draws of theta, uniform in [-10, 10]^G, plus theta = 0
("nothing has an NSE"). After each round the posterior weight of every hypothesis is
multiplied by the Boltzmann likelihood of each answer (``app.afs.rationality``, with that
format's fitted beta_f); the format asked next is the one of highest expected information gain
about theta. The robot plans with the **posterior mean** penalty, sum_h w(h) R_N^h(s, a): with
a known MDP, expected return is linear in the reward, so this is the Bayes-optimal plan for the
posterior (``estimate="map"`` plans with the single most probable hypothesis instead).

A linear penalty cannot tell every mild NSE from every severe one (push: moving an unwrapped
box is mild, severe in a hazard cell, and nothing at all when wrapped; delivery: the toy harms
only fragile obstacles), which is the paper's explanation of RI's weakness ("its reward function
does not fully model the penalties for mild and severe NSEs").
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping, Sequence
from typing import Any, ClassVar

import numpy as np

from app.afs.domains.base import TabularMDP
from app.afs.formats import Query, get_format
from app.afs.labels import PENALTY
from app.afs.preferences import PreferenceModel
from app.afs.rationality import (
    answer_index,
    fast_logsumexp,
    fit_rationality,
    grouped_log_choice_probs,
    log_choice_probs,
)
from app.afs.selection import FormatContext, _argmax_format, mean_cost

__all__ = ["ESTIMATES", "RIFormatSelector", "fit_rationality", "labels_of_penalty"]

#: How RI turns its posterior into the penalty it plans with.
ESTIMATES = ("mean", "map")
#: Hypotheses' weights are drawn uniformly from [-WEIGHT_BOUND, WEIGHT_BOUND] per feature.
WEIGHT_BOUND = 10.0


def labels_of_penalty(penalty: np.ndarray) -> np.ndarray:
    """The NSE label nearest to each penalty (0 / 5 / 10), for reports of what RI learned."""
    return np.clip(np.rint(np.asarray(penalty) / PENALTY[1]), 0, 2).astype(np.int8)


class RIFormatSelector:
    """Posterior over linear penalty hypotheses; asks in the format of highest information gain.

    Parameters
    ----------
    betas : mapping of format -> rationality, optional
        Fitted with ``fit_rationality``; missing formats use 1.0.
    n_hypotheses : int
        Hypotheses drawn from the prior (theta = 0 is added as the first one).
    n_samples : int
        Monte Carlo samples of the answers for the expected posterior entropy.
    random_state : int
        Seeds the hypothesis set.
    estimate : {"mean", "map"}
        The penalty planned with: the posterior mean, or the most probable hypothesis.
    ties : bool
        Whether Ranking's choice set holds "about the same" (see ``app.afs.rationality``).
    """

    kind: ClassVar[str] = "ri"
    #: The learner plans with this selector's posterior instead of training the NSE forest.
    models_reward: ClassVar[bool] = True

    def __init__(self, betas: Mapping[str, float] | None = None, n_hypotheses: int = 128,
                 n_samples: int = 16, random_state: int = 0, estimate: str = "mean",
                 ties: bool = True) -> None:
        if estimate not in ESTIMATES:
            raise ValueError(f"estimate must be one of {ESTIMATES}, got {estimate!r}")
        self.betas = dict(betas or {})
        self.n_hypotheses = n_hypotheses
        self.n_samples = n_samples
        self.random_state = random_state
        self.estimate = estimate
        self.ties = ties

    def expected_cost(self, cost: Mapping[str, float],
                      psi: Mapping[str, float] | None = None) -> float:
        """RI picks the format by information gain, so a round costs C(f) on average."""
        return mean_cost(cost)

    def setup(self, mdp: TabularMDP, preferences: PreferenceModel) -> None:
        rows, self.row_of_ = mdp.feature_rows("paper")
        rng = np.random.default_rng(self.random_state)
        self.thetas_ = np.vstack([np.zeros(rows.shape[1]), rng.uniform(
            -WEIGHT_BOUND, WEIGHT_BOUND, size=(self.n_hypotheses, rows.shape[1]))])
        self.penalties_ = _linear_penalty(self.thetas_, rows)  # (M, R)
        self.log_weights_ = np.zeros(len(self.thetas_))

    def resume(self, mdp: TabularMDP, preferences: PreferenceModel,
               state: Mapping[str, Any]) -> None:
        """The hypotheses are a function of ``random_state`` and the domain; the posterior
        weights come from the saved state."""
        self.setup(mdp, preferences)
        self.set_state(state)

    def _penalty(self, s: Any, a: Any) -> np.ndarray:
        return self.penalties_[:, self.row_of_[s, a]]

    def _keys(self, queries: Sequence[Query]) -> list[Hashable]:
        """Queries with equal keys have equal utilities: the same format on the same rows."""
        rows = self.row_of_
        return [(q.format, None if q.action is None else int(rows[q.state, q.action]),
                 tuple(int(rows[q.state, a]) for a in q.options)) for q in queries]

    def _beta(self, fmt: str) -> float:
        return float(self.betas.get(fmt, 1.0))

    @property
    def posterior(self) -> np.ndarray:
        """w(h), normalised."""
        return np.exp(self.log_weights_ - fast_logsumexp(self.log_weights_))

    def penalty_table(self, mdp: TabularMDP) -> np.ndarray:
        """The penalty RI plans with on ``mdp`` (any map with the same features), (S, A)."""
        rows, inverse = mdp.feature_rows("paper")
        if self.estimate == "map":
            theta = self.thetas_[int(np.argmax(self.log_weights_))][None]
            per_row = _linear_penalty(theta, rows)[0]
        else:  # the posterior mean of R_N (Bayes-optimal to plan with)
            per_row = self.posterior @ _linear_penalty(self.thetas_, rows)
        return np.where(mdp.valid_actions, per_row[inverse], 0.0)

    def expected_information_gain(self, queries: Sequence[Query],
                                  rng: np.random.Generator) -> float:
        """H(w) - E_answers[H(w | answers)], answers simulated from the current posterior.

        Monte Carlo over ``n_samples`` hypotheses h ~ w; for each, one answer per query drawn
        from P(answer | h, beta_f), and the entropy of the posterior those answers give. All
        samples are computed at once; the random numbers are drawn in the order of a loop over
        samples, then queries (one ``rng.choice`` each), so the result is the same as the loop's.
        """
        if not queries:
            return 0.0
        groups = grouped_log_choice_probs(queries, self._penalty, self._beta(queries[0].format),
                                          self._keys(queries), self.ties)
        weights = self.posterior
        prior_entropy = _entropies(self.log_weights_[None])[0]
        hypotheses = rng.choice(len(weights), size=self.n_samples, p=weights)
        # rng.choice(n, p=p) draws one uniform u and returns #{cdf <= u}, cdf = cumsum(p) / sum.
        uniforms = rng.random((self.n_samples, len(queries)))
        picked: list[np.ndarray] = [np.empty(0)] * len(queries)
        for index, row, log_probs in groups:  # log_probs: (R, M, n_alternatives)
            cdf = np.cumsum(np.exp(log_probs[:, hypotheses, :]), axis=2)
            cdf /= cdf[:, :, -1:]
            answers = np.sum(cdf[row] <= uniforms[:, index].T[:, :, None], axis=2)  # (Q, S)
            # log P(answer of sample k | h) for every h: (Q, samples, M)
            chosen = log_probs.transpose(0, 2, 1)[row[:, None], answers]
            for j, i in enumerate(index):
                picked[i] = chosen[j]
        log_w = np.repeat(self.log_weights_[None, :], self.n_samples, axis=0)  # (samples, M)
        for log_likelihood in picked:  # Bayes, query by query: log w(h) + log P(answer | h)
            log_w += log_likelihood
        posterior_entropy = 0.0
        for entropy in _entropies(log_w):
            posterior_entropy += entropy / self.n_samples
        return float(prior_entropy - posterior_entropy)

    def select(self, ctx: FormatContext) -> tuple[str, dict[str, float]]:
        gains = {}
        for f in ctx.preferences.formats:
            queries = get_format(f).make_queries(ctx.states, ctx.mdp, ctx.policy, ctx.rng,
                                                 ctx.query_actions)
            gains[f] = self.expected_information_gain(queries, ctx.rng)
        return _argmax_format(gains, ctx.rng), gains

    def update(self, queries: Sequence[Query], answers: Sequence[Any],
               mdp: TabularMDP) -> None:
        """Bayes' rule: w(h) <- w(h) * prod_i P(answer_i | h, beta_f)."""
        items = []
        for query, answer in zip(queries, answers, strict=True):
            index = None if answer is None else answer_index(query, answer, mdp, self.ties)
            if index is not None:  # a tie outside the choice set says nothing
                items.append((query, index))
        for fmt in dict.fromkeys(q.format for q, _ in items):  # a batch has one format
            of_format = [(q, i) for q, i in items if q.format == fmt]
            queries_f = [q for q, _ in of_format]
            log_probs = log_choice_probs(queries_f, self._penalty, self._beta(fmt),
                                         self._keys(queries_f), self.ties)
            for (_, index), lp in zip(of_format, log_probs, strict=True):
                self.log_weights_ += lp[:, index]
        self.log_weights_ -= fast_logsumexp(self.log_weights_)

    def params(self) -> dict[str, Any]:
        return {"betas": self.betas, "n_hypotheses": self.n_hypotheses,
                "n_samples": self.n_samples, "random_state": self.random_state,
                "estimate": self.estimate, "ties": self.ties}

    def get_state(self) -> dict[str, Any]:
        return {"log_weights": self.log_weights_.tolist()}

    def set_state(self, state: Mapping[str, Any]) -> None:
        self.log_weights_ = np.asarray(state["log_weights"], dtype=float)


def _linear_penalty(thetas: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """R_N^h(row) = max(0, theta_h . row), shape (M, R)."""
    return np.maximum(0.0, thetas @ np.asarray(rows, dtype=float).T)


def _entropies(log_w: np.ndarray) -> np.ndarray:
    """The entropy of each row of normalised ``exp(log_w)``, shape (samples,)."""
    w = np.exp(log_w - fast_logsumexp(log_w, axis=1))
    return -(w * np.log(np.clip(w, 1e-300, None))).sum(axis=1)
