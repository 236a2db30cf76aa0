"""The learner's settings (one place), the batch of queries of one round, a saved round.

All are plain frozen data that serialise to JSON; ``app.afs.learner`` re-exports them.
:class:`LearnerConfig` names every setting of a learning run with its default and allowed
values; a study's condition and a simulated experiment's setting both build one (the latter
from :data:`SIMULATION_CONFIG`, varying the :data:`SETTING_FIELDS`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.afs.domains.base import FEATURE_SETS
from app.afs.formats import QUERY_ACTIONS, Query
from app.afs.nse_model import DEFAULT_N_ITER, check_search_growth

QUERY_POLICIES = ("primary", "learned")
PHAT_SOURCES = ("prior", "feedback")


@dataclass(frozen=True)
class LearnerConfig:
    """Parameters of one learning run (Alg. 2 inputs and the paper's experiment settings).

    Attributes
    ----------
    budget : float
        B of Alg. 2; each round takes C(f*) from it.
    n_critical : int or None
        N of Alg. 1 per round; None means 5% of the domain's states (the paper's), at least 1.
    stopping : {"budget", "kld"}
        ``"kld"`` also stops once ``Learner.stopping_divergence`` is at most ``delta`` (Sec.
        "Stopping Criteria"); ``kld_window`` rounds enter it.
    theta1, theta2 : float
        Weights of R_T and R_hat_N in planning.
    search_iter : int
        Candidates of the NSE model's randomized search (the size of its default space).
    search_growth : float or None
        The NSE model searches its setting again once the labelled examples have grown by this
        factor since the last search (or the kept setting stops reproducing a training row);
        None searches at every fit (``NSEClassifier.search_growth``).
    model_seed : int or None
        The NSE classifier's seed; None (the default) draws it from the run's ``"model"``
        stream, so each run (trial, participant) has its own classifier seed.
    seed : int
        The run's seed; every random component draws from its own stream of it
        (``app.afs.streams``).
    features : {"paper", "action"}
        The NSE model's features: the paper's list, or with the action index (ablation).
    query_policy : {"primary", "learned"}
        The robot's action shown in Correction and compared in DAM: the primary policy
        pi^M (the paper: "The robot performs a trajectory of its primary policy"; DAM "compares
        with its policy", read as the same policy), or the currently learned one.
    query_actions : {"moving", "all"}
        Actions a query may offer: ``"moving"`` leaves out those whose intended successor is
        the state itself (a move into a wall); ``"all"`` every valid action.
    phat : {"prior", "feedback"}
        Entries of p that no feedback labelled: drawn from the uniform prior (Alg. 2 l.2), or
        l_a, as in the worked example of Sec. "Critical States Selection" (p-hat from the
        feedback only).
    """

    budget: float = 400.0
    n_critical: int | None = None
    stopping: str = "budget"
    delta: float = 0.1
    kld_window: int = 3
    theta1: float = 1.0
    theta2: float = 1.0
    search_iter: int = DEFAULT_N_ITER
    search_growth: float | None = 2.0
    model_seed: int | None = None
    max_iterations: int = 10_000
    seed: int = 0
    features: str = "paper"
    query_policy: str = "primary"
    query_actions: str = "moving"
    phat: str = "prior"

    def __post_init__(self) -> None:
        if self.budget <= 0:
            raise ValueError(f"budget must be positive, got {self.budget}")
        if self.n_critical is not None and self.n_critical < 1:
            raise ValueError(f"n_critical must be at least 1, got {self.n_critical}")
        if self.stopping not in ("budget", "kld"):
            raise ValueError(f"stopping must be 'budget' or 'kld', got {self.stopping!r}")
        if self.delta < 0:
            raise ValueError(f"delta must be non-negative, got {self.delta}")
        check_search_growth(self.search_growth)
        if self.kld_window < 1:
            raise ValueError(f"kld_window must be at least 1, got {self.kld_window}")
        for name, allowed in (("features", FEATURE_SETS), ("query_policy", QUERY_POLICIES),
                              ("query_actions", QUERY_ACTIONS), ("phat", PHAT_SOURCES)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, got "
                                 f"{getattr(self, name)!r}")


#: The paper's simulated experiments: the defaults, except that a query offers every valid
#: action of the published MDP (a study offers only the moving ones).
SIMULATION_CONFIG = LearnerConfig(query_actions="all")
#: The LearnerConfig fields a simulated experiment varies as setting options.
SETTING_FIELDS = ("stopping", "features", "query_policy", "query_actions", "phat")


@dataclass(frozen=True)
class QueryBatch:
    """The queries of one iteration, all in one format."""

    iteration: int
    format: str
    queries: tuple[Query, ...]
    utilities: Mapping[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"iteration": self.iteration, "format": self.format,
                "queries": [q.to_dict() for q in self.queries],
                "utilities": {f: float(u) for f, u in self.utilities.items()}}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> QueryBatch:
        return cls(iteration=int(data["iteration"]), format=data["format"],
                   queries=tuple(Query.from_dict(q) for q in data["queries"]),
                   utilities=dict(data.get("utilities", {})))


@dataclass(frozen=True)
class SavedLearner:
    """What a saved learner state (``Learner.to_state()``) says, read without rebuilding the
    learner: a web server shows the pending queries of a round from this between answers."""

    strategy: str
    pending: QueryBatch | None
    remaining_budget: float
    budget: float
    n_rounds: int
    stop_reason: str | None

    @property
    def done(self) -> bool:
        return self.stop_reason is not None

    @classmethod
    def from_state(cls, state: Mapping[str, Any]) -> SavedLearner:
        pending = state["pending"]
        return cls(strategy=state["strategy"],
                   pending=None if pending is None else QueryBatch.from_dict(pending),
                   remaining_budget=float(state["budget"]),
                   budget=float(state["config"]["budget"]), n_rounds=len(state["history"]),
                   stop_reason=state["stop_reason"])


def encode_labels(array: np.ndarray) -> str:
    """A small-integer (S, A) array as one digit per entry, row-major: compact in JSON."""
    return (array.astype(np.uint8).ravel() + ord("0")).tobytes().decode("ascii")


def decode_labels(text: str, shape: tuple[int, int]) -> np.ndarray:
    flat = np.frombuffer(text.encode("ascii"), dtype=np.uint8) - ord("0")
    if flat.size != shape[0] * shape[1]:
        raise ValueError(f"label table has {flat.size} entries, expected {shape[0] * shape[1]}")
    return flat.reshape(shape)
