"""The paper's selection strategies (conditions and baselines) as parts plugged into one learner.

==================  ==========================  =======================================
strategy            where to ask                how to ask
==================  ==========================  =======================================
afs                 clusters + IG (Alg. 1)      feedback utility (Eq. 4)
afs_random_states   uniformly at random         feedback utility (Eq. 4)
afs_fixed_dam       clusters + IG (Alg. 1)      always one format (DAM by default)
cost_sensitive      clusters + IG (Alg. 1)      cheapest format
most_probable       clusters + IG (Alg. 1)      highest psi
correction_only     clusters + IG (Alg. 1)      always Correction
random_format       clusters + IG (Alg. 1)      a format uniformly at random each round
ri                  uniformly at random         max expected information gain, beta-model
==================  ==========================  =======================================

RI (Ghosal et al. 2023) has no notion of critical states, so it asks in random states; it learns
a posterior over linear reward hypotheses and plans with it (``app.afs.ri``). The reference
agents ``naive`` (no learning) and ``oracle`` (true R_N) need no learner at all. The parts'
seeds come from the run's seed through their own streams (``app.afs.streams``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.afs.domains.base import TabularMDP
from app.afs.learner import Learner, LearnerConfig
from app.afs.nse_model import ModelCache
from app.afs.preferences import PreferenceModel
from app.afs.ri import RIFormatSelector
from app.afs.selection import (
    AFSFormatSelector,
    CheapestFormatSelector,
    ClusterStateSelector,
    FixedFormatSelector,
    FormatSelector,
    MostProbableFormatSelector,
    RandomFormatSelector,
    RandomStateSelector,
    StateSelector,
)
from app.afs.streams import derived_seed

STRATEGY_NAMES = ("afs", "afs_random_states", "afs_fixed_dam", "cost_sensitive", "most_probable",
                  "ri", "correction_only", "random_format")
REFERENCE_AGENTS = ("naive", "oracle")

_STATE_SELECTORS: dict[str, type] = {c.kind: c for c in (ClusterStateSelector,
                                                        RandomStateSelector)}
_FORMAT_SELECTORS: dict[str, type] = {c.kind: c for c in (
    AFSFormatSelector, FixedFormatSelector, CheapestFormatSelector, MostProbableFormatSelector,
    RIFormatSelector, RandomFormatSelector)}


@dataclass(frozen=True)
class StrategyOptions:
    """Knobs of the strategies' parts; each strategy reads the ones that concern it.

    Attributes
    ----------
    n_clusters, clustering : int, str
        K and the algorithm of Alg. 1 l.2.
    utility : {"paper", "numerator", "normalized"}
        Eq. 4 as printed, the ablation with V_f in the numerator, or the printed ratio on the
        scale of the exploration term with the V_f = 0 guard ``value_floor``
        (``app.afs.selection.AFSFormatSelector``).
    ucb_epsilon, value_floor : float
        Eq. 4's epsilon; the floor of V_f in the normalised variant.
    fixed_format : str
        The format of ``afs_fixed_dam``.
    betas : mapping of str to float
        RI's rationality per format (``fit_rationality``).
    ri_estimate : {"mean", "map"}
        RI plans with the posterior mean penalty or the most probable hypothesis.
    ri_hypotheses : int
        RI's number of sampled reward hypotheses.
    ranking_ties : bool
        Whether a Ranking query offers "about the same" (RI's choice model must know).
    """

    n_clusters: int = 3
    clustering: str = "kmeans"
    utility: str = "paper"
    ucb_epsilon: float = 1e-3
    value_floor: float = 0.05
    fixed_format: str = "dam"
    betas: Mapping[str, float] = field(default_factory=dict)
    ri_estimate: str = "mean"
    ri_hypotheses: int = 128
    ranking_ties: bool = True


def make_selectors(name: str, options: StrategyOptions = StrategyOptions(),
                   seed: int = 0) -> tuple[StateSelector, FormatSelector]:
    """The (state selector, format selector) pair of strategy ``name`` for the run ``seed``."""
    if name not in STRATEGY_NAMES:
        raise ValueError(f"unknown strategy {name!r}; expected one of {list(STRATEGY_NAMES)}")
    states = (RandomStateSelector() if name in ("afs_random_states", "ri") else
              ClusterStateSelector(options.n_clusters, options.clustering,
                                   random_state=derived_seed(seed, "clustering")))
    return states, format_selector(name, options, seed)


def format_selector(name: str, options: StrategyOptions = StrategyOptions(),
                    seed: int = 0) -> FormatSelector:
    """The format selector of strategy ``name`` for the run ``seed`` (its
    ``expected_cost`` says what a round of the strategy costs)."""
    if name not in STRATEGY_NAMES:
        raise ValueError(f"unknown strategy {name!r}; expected one of {list(STRATEGY_NAMES)}")
    if name == "ri":
        return RIFormatSelector(options.betas, n_hypotheses=options.ri_hypotheses,
                                random_state=derived_seed(seed, "hypotheses"),
                                estimate=options.ri_estimate, ties=options.ranking_ties)
    if name in ("afs", "afs_random_states"):
        return AFSFormatSelector(options.utility, options.ucb_epsilon, options.value_floor)
    return {"afs_fixed_dam": lambda: FixedFormatSelector(options.fixed_format),
            "cost_sensitive": CheapestFormatSelector,
            "most_probable": MostProbableFormatSelector,
            "correction_only": lambda: FixedFormatSelector("correction"),
            "random_format": RandomFormatSelector}[name]()


def make_learner(name: str, mdp: TabularMDP, preferences: PreferenceModel,
                 config: LearnerConfig = LearnerConfig(),
                 options: StrategyOptions = StrategyOptions(),
                 model_cache: ModelCache | None = None) -> Learner:
    """A fresh learner running strategy ``name``."""
    state_selector, format_selector = make_selectors(name, options, seed=config.seed)
    return Learner(mdp, preferences, state_selector, format_selector, config, strategy=name,
                   model_cache=model_cache)


def restore_learner(mdp: TabularMDP, state: Mapping[str, Any],
                    model_cache: ModelCache | None = None) -> Learner:
    """Rebuild a learner from ``Learner.to_state()`` output; it continues exactly as it was."""
    try:
        ss, fs = state["state_selector"], state["format_selector"]
        state_selector = _STATE_SELECTORS[ss["kind"]](**ss["params"])
        format_selector = _FORMAT_SELECTORS[fs["kind"]](**fs["params"])
        # A config saved while the learner resolved ties also says its ``tie_rule``: no longer
        # a setting of the learner (ties are resolved where the answer is given).
        config = LearnerConfig(**{k: v for k, v in state["config"].items() if k != "tie_rule"})
        preferences = PreferenceModel.from_dict(state["preferences"])
    except KeyError as exc:
        raise ValueError(f"learner state is missing or has an unknown entry: {exc}") from None
    # The parts resume from the saved state: no clustering is refitted, no prior drawn again.
    return Learner(mdp, preferences, state_selector, format_selector, config,
                   strategy=state.get("strategy", "custom"), model_cache=model_cache,
                   state=state)


def reference_labels(name: str, mdp: TabularMDP) -> np.ndarray:
    """NSE labels assumed by a reference agent: none for ``naive``, the truth for ``oracle``."""
    if name == "naive":
        return np.zeros((mdp.n_states, mdp.n_actions), dtype=np.int8)
    if name == "oracle":
        return mdp.true_labels.astype(np.int8)
    raise ValueError(f"unknown reference agent {name!r}; expected one of {list(REFERENCE_AGENTS)}")
