"""The plug-in parts of the AFS loop: where to ask (state selectors) and how (format selectors).

A strategy is one state selector plus one format selector; the learner runs them in order. Every
selector can describe itself (``kind`` + ``params()``) and save/restore its mutable state as JSON,
so a learner built from them is resumable.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import numpy as np

from app.afs.clustering import make_clusterer
from app.afs.domains.base import TabularMDP
from app.afs.planning import Plan
from app.afs.preferences import PreferenceModel

# ---------------------------------------------------------------------------------------------
# State selectors
# ---------------------------------------------------------------------------------------------


class StateSelector(Protocol):
    kind: ClassVar[str]

    def setup(self, mdp: TabularMDP, eligible: np.ndarray) -> None: ...
    def resume(self, mdp: TabularMDP, eligible: np.ndarray,
               state: Mapping[str, Any]) -> None: ...
    def select(self, n: int, rng: np.random.Generator) -> list[int]: ...
    def update(self, states: Sequence[int], divergence: np.ndarray) -> None: ...
    def params(self) -> dict[str, Any]: ...
    def get_state(self) -> dict[str, Any]: ...
    def set_state(self, state: Mapping[str, Any]) -> None: ...


class ClusterStateSelector:
    """Critical states by clustering and information gain (Algorithm 1).

    After each round with feedback, ``update`` receives D_KL(p_hat^t || q_hat^{t-1}) for the states
    just queried; the information gain of a cluster is their mean (Eq. 1-2) and the cluster weights
    are IG(k) / sum_k IG(k) (Alg. 1 l.4). A cluster that was not queried in the last round keeps
    its previous IG; when every IG is zero the weights fall back to uniform.
    """

    kind: ClassVar[str] = "clusters"

    def __init__(self, n_clusters: int = 3, algorithm: str = "kmeans",
                 random_state: int = 0) -> None:
        self.n_clusters = n_clusters
        self.algorithm = algorithm
        self.random_state = random_state

    def setup(self, mdp: TabularMDP, eligible: np.ndarray) -> None:
        # Alg. 1 l.2: cluster the states on their features (done once; the states do not change).
        clusterer = make_clusterer(self.algorithm, self.n_clusters, self.random_state)
        clusterer.fit(mdp.state_features[eligible])
        self.labels_ = np.full(mdp.n_states, -1, dtype=int)
        self.labels_[eligible] = clusterer.labels_
        self.ig_ = np.zeros(self.n_clusters)
        self.feedback_seen_ = False

    @property
    def weights(self) -> np.ndarray:
        """W_k (Alg. 1 l.4); empty clusters get weight 0."""
        sizes = np.bincount(self.labels_[self.labels_ >= 0], minlength=self.n_clusters)
        nonempty = sizes > 0
        ig = np.where(nonempty, self.ig_, 0.0)
        if not self.feedback_seen_ or ig.sum() <= 0:
            return nonempty / nonempty.sum()  # 1/K when no feedback has been received
        return ig / ig.sum()  # IG(k) / sum_k IG(k)

    def select(self, n: int, rng: np.random.Generator) -> list[int]:
        """Omega: exactly ``min(n, #eligible states)`` distinct states (Alg. 1)."""
        weights = self.weights
        sizes = np.bincount(self.labels_[self.labels_ >= 0], minlength=self.n_clusters)
        counts = allocate(weights, sizes, n)  # Alg. 1 l.5 and l.9-12, summing to N
        omega: list[int] = []
        for k in np.flatnonzero(counts):
            members = np.flatnonzero(self.labels_ == k)
            omega.extend(int(s) for s in rng.choice(members, size=int(counts[k]),
                                                    replace=False))  # Alg. 1 l.6-7
        return omega

    def update(self, states: Sequence[int], divergence: np.ndarray) -> None:
        clusters = self.labels_[np.asarray(states, dtype=int)]
        for k in np.unique(clusters):
            self.ig_[k] = float(np.mean(divergence[clusters == k]))  # Eq. 1-2: IG(k)^t
        self.feedback_seen_ = True

    def params(self) -> dict[str, Any]:
        return {"n_clusters": self.n_clusters, "algorithm": self.algorithm,
                "random_state": self.random_state}

    def get_state(self) -> dict[str, Any]:
        return {"labels": self.labels_.tolist(), "ig": self.ig_.tolist(),
                "feedback_seen": self.feedback_seen_}

    def resume(self, mdp: TabularMDP, eligible: np.ndarray, state: Mapping[str, Any]) -> None:
        """The clustering was saved with the state: nothing is refitted."""
        self.set_state(state)

    def set_state(self, state: Mapping[str, Any]) -> None:
        self.labels_ = np.asarray(state["labels"], dtype=int)
        self.ig_ = np.asarray(state["ig"], dtype=float)
        self.feedback_seen_ = bool(state["feedback_seen"])


class RandomStateSelector:
    """Critical states drawn uniformly from the whole state space ("AFS with random Omega")."""

    kind: ClassVar[str] = "random"

    def setup(self, mdp: TabularMDP, eligible: np.ndarray) -> None:
        self.eligible_ = np.flatnonzero(eligible)

    def resume(self, mdp: TabularMDP, eligible: np.ndarray, state: Mapping[str, Any]) -> None:
        self.setup(mdp, eligible)  # derived from the domain alone; nothing was saved

    def select(self, n: int, rng: np.random.Generator) -> list[int]:
        take = min(n, len(self.eligible_))
        return [int(s) for s in rng.choice(self.eligible_, size=take, replace=False)]

    def update(self, states: Sequence[int], divergence: np.ndarray) -> None:
        """Random selection ignores the learning gap."""

    def params(self) -> dict[str, Any]:
        return {}

    def get_state(self) -> dict[str, Any]:
        return {}

    def set_state(self, state: Mapping[str, Any]) -> None:
        """Nothing to restore: ``setup`` derives everything from the domain."""



def allocate(weights: np.ndarray, sizes: np.ndarray, n: int) -> np.ndarray:
    """States per cluster for one round of Alg. 1, summing to exactly ``min(n, sizes.sum())``.

    Alg. 1 as printed takes n_k = max(1, floor(W_k N)) from every cluster (l.5) and the
    remainder N - sum n_k from the heaviest one (l.9-12). When several light clusters are
    raised to one state the n_k add up to more than N (W = (0.8, 0.1, 0.1), N = 4 gives
    3 + 1 + 1), so a round would ask more queries than N. Here:

    1. every non-empty cluster gets max(1, floor(W_k N)) (l.5) when N is at least the number
       of non-empty clusters; with fewer states than clusters, the N heaviest clusters get one
       each (ties: lower index);
    2. while the total exceeds N, one state is taken back from the cluster with the most
       states above one (ties: the lighter cluster, then the higher index), so every cluster
       keeps at least one;
    3. the remainder goes to the heaviest cluster (l.11-12), then, where a cluster has fewer
       states than it is given, the surplus goes to the next heaviest clusters with room.

    When step 2 is not needed this is Alg. 1 exactly.

    Parameters
    ----------
    weights : ndarray of float, shape (K,)
        W_k (empty clusters are ignored whatever their weight).
    sizes : ndarray of int, shape (K,)
        States in each cluster.
    n : int
        N, the states to select.

    Returns
    -------
    ndarray of int, shape (K,)
        n_k, with n_k <= sizes[k] and sum n_k = min(n, sizes.sum()).
    """
    weights = np.asarray(weights, dtype=float)
    sizes = np.asarray(sizes, dtype=int)
    n = min(int(n), int(sizes.sum()))
    counts = np.zeros(len(sizes), dtype=int)
    nonempty = np.flatnonzero(sizes > 0)
    by_weight = nonempty[np.lexsort((nonempty, -weights[nonempty]))]  # heaviest first
    if n < len(nonempty):
        counts[by_weight[:n]] = 1
        return counts
    counts[nonempty] = np.maximum(1, np.floor(weights[nonempty] * n)).astype(int)  # l.5
    while counts.sum() > n:  # the max(1, .) of l.5 overshot N
        spare = np.flatnonzero(counts > 1)
        k = spare[np.lexsort((-spare, weights[spare], -counts[spare]))[0]]
        counts[k] -= 1
    counts = np.minimum(counts, sizes)
    for k in by_weight:  # l.9-12: N_r to the heaviest cluster, then to those with room
        counts[k] += min(n - counts.sum(), sizes[k] - counts[k])
    return counts


# ---------------------------------------------------------------------------------------------
# Format selectors
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FormatContext:
    """What a format selector may look at when choosing f* for the round."""

    t: int
    values: Mapping[str, float]  # V_f (Eq. 3)
    counts: Mapping[str, int]  # n_f: rounds in which feedback in f was received
    preferences: PreferenceModel
    states: Sequence[int]  # Omega for this round
    mdp: TabularMDP
    policy: np.ndarray | Plan  # the robot's policy for Correction and DAM queries
    rng: np.random.Generator
    query_actions: str = "moving"  # which actions a query offers (formats.offered_actions)


class FormatSelector(Protocol):
    kind: ClassVar[str]

    def setup(self, mdp: TabularMDP, preferences: PreferenceModel) -> None: ...
    def resume(self, mdp: TabularMDP, preferences: PreferenceModel,
               state: Mapping[str, Any]) -> None: ...
    def select(self, ctx: FormatContext) -> tuple[str, dict[str, float]]: ...
    def update(self, queries: Sequence[Any], answers: Sequence[Any], mdp: TabularMDP) -> None: ...
    def expected_cost(self, cost: Mapping[str, float],
                      psi: Mapping[str, float] | None = None) -> float: ...
    def params(self) -> dict[str, Any]: ...
    def get_state(self) -> dict[str, Any]: ...
    def set_state(self, state: Mapping[str, Any]) -> None: ...


def mean_cost(cost: Mapping[str, float]) -> float:
    """C(f) averaged over the formats: what a round costs when the format varies."""
    return sum(cost.values()) / len(cost)


class _StatelessFormatSelector:
    """Shared no-op persistence for selectors whose choice depends only on the context."""

    def expected_cost(self, cost: Mapping[str, float],
                      psi: Mapping[str, float] | None = None) -> float:
        """What a round is expected to cost (Alg. 2 l.13's C(f) of the format it will ask in),
        given C and, once known, psi: an adaptive selector spreads over the formats."""
        return mean_cost(cost)

    def setup(self, mdp: TabularMDP, preferences: PreferenceModel) -> None:
        """Nothing to prepare."""

    def resume(self, mdp: TabularMDP, preferences: PreferenceModel,
               state: Mapping[str, Any]) -> None:
        """Nothing was saved; the checks of ``setup`` passed when the run started."""

    def update(self, queries: Sequence[Any], answers: Sequence[Any], mdp: TabularMDP) -> None:
        """Nothing to learn from answers."""

    def params(self) -> dict[str, Any]:
        return {}

    def get_state(self) -> dict[str, Any]:
        return {}

    def set_state(self, state: Mapping[str, Any]) -> None:
        """Nothing to restore."""


def _argmax_format(utilities: Mapping[str, float], rng: np.random.Generator) -> str:
    """The format of highest utility; exact ties are broken at random (seeded)."""
    names = list(utilities)
    scores = np.array([utilities[f] for f in names])
    best = np.flatnonzero(scores == scores.max())
    return names[int(best[0] if len(best) == 1 else rng.choice(best))]


#: Eq. 4 variants of :class:`AFSFormatSelector`.
UTILITY_VARIANTS = ("paper", "numerator", "normalized")


class AFSFormatSelector(_StatelessFormatSelector):
    """Format choice by feedback utility (Eq. 4).

    ``variant="paper"`` is Eq. 4 as printed: psi(f) / (V_f C(f)) + sqrt(log t / (n_f + eps)).
    ``V_f C(f)`` below ``eps`` is clamped to ``eps`` so an untried format (V_f = 0) has a large
    but finite utility (psi / eps, several hundred), which also goes to an answered format whose
    V_f is exactly 0.

    ``variant="numerator"`` is the ablation psi(f) V_f / C(f) + sqrt(log t / (n_f + eps)), which
    rewards informative formats instead of penalising them.

    ``variant="normalized"`` keeps the printed ratio but puts it on the scale of the exploration
    term: over the formats answered so far (n_f > 0), psi / (max(V_f, value_floor) C) is
    divided by its largest value and multiplied by the largest exploration term, so both terms
    span the same range (as printed, the ratio is 0.02-0.07 against an exploration term near 1,
    and the choice is nearly round-robin). ``value_floor`` guards the lock-in of an answered
    format with V_f = 0, which would otherwise get an untried format's utility: its ratio is
    computed with V_f = ``value_floor`` (default 0.05 nats, about half the V_f of a round in
    which one of 11 critical states has one of its four actions mislabelled, 1.17 / 11 nats).
    Untried formats keep psi / eps + sqrt(log t / eps), so each format is still tried once
    before the ratio counts.
    """

    kind: ClassVar[str] = "afs"

    def __init__(self, variant: str = "paper", epsilon: float = 1e-3,
                 value_floor: float = 0.05) -> None:
        if variant not in UTILITY_VARIANTS:
            raise ValueError(f"unknown Eq. 4 variant {variant!r}; expected one of "
                             f"{UTILITY_VARIANTS}")
        self.variant = variant
        self.epsilon = epsilon
        self.value_floor = value_floor

    def utilities(self, ctx: FormatContext) -> dict[str, float]:
        prefs, eps = ctx.preferences, self.epsilon
        explore = {f: math.sqrt(math.log(ctx.t) / (ctx.counts[f] + eps))  # Eq. 4 UCB term
                   for f in prefs.formats}
        if self.variant == "numerator":  # Eq. 4 ablation: psi(f) V_f / C(f)
            return {f: prefs.psi[f] * ctx.values[f] / prefs.cost[f] + explore[f]
                    for f in prefs.formats}
        # Eq. 4: psi(f) / (V_f C(f)), V_f C(f) clamped at eps
        exploit = {f: prefs.psi[f] / max(ctx.values[f] * prefs.cost[f], eps)
                   for f in prefs.formats}
        if self.variant == "normalized":
            answered = [f for f in prefs.formats if ctx.counts[f] > 0]
            ratio = {f: prefs.psi[f] / (max(ctx.values[f], self.value_floor) * prefs.cost[f])
                     for f in answered}
            if answered:
                scale = max(explore[f] for f in answered) / max(ratio.values())
                exploit.update({f: ratio[f] * scale for f in answered})
        return {f: exploit[f] + explore[f] for f in prefs.formats}

    def select(self, ctx: FormatContext) -> tuple[str, dict[str, float]]:
        utilities = self.utilities(ctx)
        return _argmax_format(utilities, ctx.rng), utilities  # Eq. 4: f* = argmax_f utility

    def params(self) -> dict[str, Any]:
        return {"variant": self.variant, "epsilon": self.epsilon,
                "value_floor": self.value_floor}


class FixedFormatSelector(_StatelessFormatSelector):
    """Always the same format ("AFS with a fixed feedback format", DAM by default)."""

    kind: ClassVar[str] = "fixed"

    def __init__(self, format: str = "dam") -> None:
        self.format = format

    def setup(self, mdp: TabularMDP, preferences: PreferenceModel) -> None:
        if self.format not in preferences.formats:
            raise ValueError(f"fixed format {self.format!r} is not among the offered formats "
                             f"{list(preferences.formats)}")

    def select(self, ctx: FormatContext) -> tuple[str, dict[str, float]]:
        return self.format, {f: float(f == self.format) for f in ctx.preferences.formats}

    def expected_cost(self, cost, psi=None):
        return cost[self.format] if self.format in cost else mean_cost(cost)

    def params(self) -> dict[str, Any]:
        return {"format": self.format}


class CheapestFormatSelector(_StatelessFormatSelector):
    """Cost-sensitive baseline: the format of least C(f) (ties: higher psi)."""

    kind: ClassVar[str] = "cheapest"

    def select(self, ctx: FormatContext) -> tuple[str, dict[str, float]]:
        prefs = ctx.preferences
        utilities = {f: -prefs.cost[f] + 1e-6 * prefs.psi[f] for f in prefs.formats}
        return _argmax_format(utilities, ctx.rng), utilities

    def expected_cost(self, cost, psi=None):
        return min(cost.values())


class MostProbableFormatSelector(_StatelessFormatSelector):
    """Most-probable baseline: the format of highest psi(f) (ties: lower cost)."""

    kind: ClassVar[str] = "most_probable"

    def select(self, ctx: FormatContext) -> tuple[str, dict[str, float]]:
        prefs = ctx.preferences
        utilities = {f: prefs.psi[f] - 1e-6 * prefs.cost[f] for f in prefs.formats}
        return _argmax_format(utilities, ctx.rng), utilities

    def expected_cost(self, cost, psi=None):
        """The cost of the most probable format, once psi is known (before: the mean)."""
        if not psi:
            return mean_cost(cost)
        return cost[max(psi, key=lambda f: (psi[f], -cost[f]))]

class RandomFormatSelector(_StatelessFormatSelector):
    """Random-format baseline: each round's format uniformly at random among the offered ones
    (no information gain, no preferences), from the learner's stream."""

    kind: ClassVar[str] = "random_format"

    def select(self, ctx: FormatContext) -> tuple[str, dict[str, float]]:
        formats = ctx.preferences.formats
        chosen = formats[int(ctx.rng.integers(len(formats)))]
        return chosen, {f: 1.0 / len(formats) for f in formats}
