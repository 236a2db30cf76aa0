"""The AFS learner (Algorithm 2) as a resumable state machine.

``propose()`` returns the next batch of queries (critical states from the state selector, the
format from the format selector); ``observe(answers)`` consumes the answers, updates p, retrains
the NSE model, updates V_f, n_f, the cluster weights, the budget and t. The whole state
serialises to versioned JSON (``to_state``) so that a web server can persist it after every
answer and continue after a restart with identical future behaviour.

Every random component draws from its own stream of ``config.seed`` (``app.afs.streams``): the
learner's draws (critical states, approval and ranking actions), p's prior and the NSE model's
seed. A tie is resolved where the answer is given, never here. A strategy whose format
selector models the reward itself (RI) plans with that selector's posterior instead of the
NSE forest.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict
from typing import Any

import numpy as np

from app.afs.divergence import kl_divergence, label_pmf
from app.afs.domains.base import TabularMDP
from app.afs.formats import Answer, AnswerError, RankingAnswer, get_format
from app.afs.labels import N_LABELS, PENALTY, Label
from app.afs.learner_config import (
    LearnerConfig,
    QueryBatch,
    SavedLearner,
    decode_labels,
    encode_labels,
)
from app.afs.nse_model import ModelCache, NSEClassifier, predict_table
from app.afs.planning import Plan, plan, primary_plan
from app.afs.preferences import PreferenceModel
from app.afs.ri import labels_of_penalty
from app.afs.rng import generator_from_state, generator_state
from app.afs.selection import FormatContext, FormatSelector, StateSelector
from app.afs.streams import derived_seed, stream

__all__ = ["STATE_VERSION", "Learner", "LearnerConfig", "QueryBatch", "SavedLearner"]

#: Version 2: independent streams, configs with features, query policy, query actions and p-hat
#: source. Version 1 states are refused. (Version 2 states saved while the learner resolved
#: ties also hold a ``tie_rng`` and a config ``tie_rule``; both are ignored.) Version 3 adds the
#: NSE model's kept setting (``model_search``).
STATE_VERSION = 3
#: Version 2 has no ``model_search``: its next fit searches, as version 2's always did.
READABLE_VERSIONS = (2, 3)


class Learner:
    """Adaptive feedback selection over a tabular domain (Algorithm 2).

    Parameters
    ----------
    mdp : TabularMDP
        The domain the robot acts in (the learner never reads ``true_labels``).
    preferences : PreferenceModel
        D = <F, psi, C>.
    state_selector, format_selector
        The strategy's parts (see ``app.afs.strategies``).
    config : LearnerConfig, optional
        ``LearnerConfig()`` when omitted.
    strategy : str
        Name of the strategy, recorded in the saved state.
    model_cache : ModelCache, optional
        Memo of fitted NSE models, shareable between learners on the same domain.
    state : mapping, optional
        A saved ``to_state()``: the learner continues from it (nothing is fitted or drawn).
    """

    def __init__(self, mdp: TabularMDP, preferences: PreferenceModel,
                 state_selector: StateSelector, format_selector: FormatSelector,
                 config: LearnerConfig | None = None, strategy: str = "custom",
                 model_cache: ModelCache | None = None,
                 state: Mapping[str, Any] | None = None) -> None:
        config = config if config is not None else LearnerConfig()
        self.mdp = mdp
        self.preferences = preferences
        self.state_selector = state_selector
        self.format_selector = format_selector
        self.config = config
        self.strategy = strategy
        self.eligible = ~mdp.goal  # absorbing goal states are never queried
        self.n_critical = config.n_critical or max(1, round(0.05 * mdp.n_states))
        self.features = mdp.learning_features(config.features)
        model_seed = (config.model_seed if config.model_seed is not None
                      else derived_seed(config.seed, "model"))
        self.model = NSEClassifier(n_iter=config.search_iter, random_state=model_seed,
                                   cache=model_cache, search_growth=config.search_growth)
        #: Whether the format selector's posterior is the reward (RI), not the NSE forest.
        self.models_reward = bool(getattr(format_selector, "models_reward", False))
        # The distinct feature rows of the valid (s, a): q is predicted on these only.
        self._rows, self._row_of_valid = mdp.feature_rows(config.features, valid_only=True)
        self._plan: Plan | None = None
        self._model_fitted = False
        if state is None:
            self._start()
        else:
            self._load(state)

    def _start(self) -> None:
        """A fresh run: set the parts up and initialise Alg. 2's variables."""
        mdp, config = self.mdp, self.config
        self.rng = stream(config.seed, "learner")
        self.state_selector.setup(mdp, self.eligible)
        self.format_selector.setup(mdp, self.preferences)
        # Alg. 2 l.1: t = 1, V_f = 0, n_f = 0.
        self.t = 1
        self.budget = float(config.budget)
        self.values = {f: 0.0 for f in self.preferences.formats}
        self.counts = {f: 0 for f in self.preferences.formats}
        # Alg. 2 l.2: p from a uniform prior over {l_a, l_m, l_h} (or, with phat="feedback",
        # l_a as in the worked example); q all safe. Only labels from feedback (``observed``)
        # train the classifier; the prior only enters the PMFs p_hat.
        shape = (mdp.n_states, mdp.n_actions)
        self.p = (stream(config.seed, "prior").integers(0, N_LABELS, size=shape, dtype=np.int8)
                  if config.phat == "prior" else np.full(shape, Label.SAFE, dtype=np.int8))
        self.observed = np.zeros(shape, dtype=bool)
        self.q = np.full(shape, Label.SAFE, dtype=np.int8)
        if self.models_reward:
            self.q = labels_of_penalty(self.format_selector.penalty_table(mdp))
        self.pending: QueryBatch | None = None
        self.history: list[dict[str, Any]] = []
        self.stop_reason: str | None = None

    # -- the loop ---------------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self.stop_reason is not None

    @property
    def remaining_budget(self) -> float:
        """B of Alg. 2 as it stands (each round has taken C(f*) from it)."""
        return self.budget

    def query_plan(self) -> Plan:
        """The plan whose actions Correction and DAM show (``config.query_policy``)."""
        return primary_plan(self.mdp) if self.config.query_policy == "primary" else self.plan()

    def propose(self) -> QueryBatch:
        """The next batch of queries; the same batch again until it is observed."""
        if self.done:
            raise RuntimeError(f"learning has stopped ({self.stop_reason}); nothing to propose")
        if self.pending is not None:
            return self.pending
        omega = self.state_selector.select(self.n_critical, self.rng)  # Alg. 2 l.4 (Alg. 1)
        policy = self.query_plan()
        actions = self.config.query_actions
        ctx = FormatContext(t=self.t, values=self.values, counts=self.counts,
                            preferences=self.preferences, states=omega, mdp=self.mdp,
                            policy=policy, rng=self.rng, query_actions=actions)
        fmt, utilities = self.format_selector.select(ctx)  # Alg. 2 l.5 (Eq. 4)
        queries = get_format(fmt).make_queries(omega, self.mdp, policy, self.rng, actions)
        self.pending = QueryBatch(self.t, fmt, tuple(queries), utilities)
        return self.pending

    def observe(self, answers: Sequence[Answer | None] | None) -> dict[str, Any]:
        """Consume the typed answers to the pending batch (None, or None entries: no feedback).

        The answers are taken as given (``FeedbackFormat.answer`` made them, where they were
        given): a Ranking tie still unresolved writes no labels, as it was answered. Only their
        number is checked before anything changes (``AnswerError`` otherwise).
        """
        batch = self.pending
        if batch is None:
            raise RuntimeError("observe() called without a pending batch; call propose() first")
        fmt = get_format(batch.format)
        typed = list(answers) if answers is not None else [None] * len(batch.queries)
        if len(typed) != len(batch.queries):
            raise AnswerError("answers", f"expected {len(batch.queries)} answers, "
                                         f"got {len(typed)}")
        ties = sum(isinstance(a, RankingAnswer) and a.tie for a in typed)
        triples = [t for q, a in zip(batch.queries, typed, strict=True) if a is not None
                   for t in fmt.labels(q, a, self.mdp)]
        n_answered = sum(a is not None for a in typed)
        # Alg. 2 l.6: feedback received in f*: labels for the label learner; for RI any answer
        # (an unresolved tie is evidence about its reward).
        received = n_answered > 0 if self.models_reward else bool(triples)
        record: dict[str, Any] = {"t": self.t, "format": batch.format,
                                  "states": [q.state for q in batch.queries],
                                  "received": received, "n_answered": n_answered,
                                  "ties": ties}
        if received:
            self.format_selector.update(batch.queries, typed, self.mdp)
            record.update(self._learn(batch, triples))
        self.budget -= float(self.preferences.cost[batch.format])  # Alg. 2 l.13: B -= C(f*)
        self.t += 1  # Alg. 2 l.13: t += 1
        self.pending = None
        record.update(budget=self.budget, values=dict(self.values), counts=dict(self.counts),
                      utilities=dict(batch.utilities))
        self.history.append(record)
        self._check_stopping(record)
        return record

    def _learn(self, batch: QueryBatch, triples: list[tuple[int, int, Label]]) -> dict[str, Any]:
        omega = np.array(sorted({q.state for q in batch.queries}))
        row_of = {s: i for i, s in enumerate(omega)}
        valid = self.mdp.valid_actions[omega]
        q_before = self.q[omega]  # q^{t-1} on Omega
        answered = np.zeros_like(valid)  # the (s, a) this round's feedback labelled
        for s, a, label in triples:  # Alg. 2 l.7: update p^t with the mapped labels
            self.p[s, a] = label
            self.observed[s, a] = True
            answered[row_of[s], a] = True
        if self.models_reward:  # RI: q from the posterior the selector just updated
            q = labels_of_penalty(self.format_selector.penalty_table(self.mdp))
            self._plan = None
        else:
            # Alg. 2 l.8: TrainClassifier(p^t), one example per labelled (s, a).
            self.model.fit(self.features[self.observed], self.p[self.observed])
            self._model_fitted = True
            # Alg. 2 l.9 restricts q^t to Omega for V_f; we predict every (s, a) because the
            # robot's policy needs the whole penalty function.
            q = np.zeros_like(self.q)
            q[self.mdp.valid_actions] = self.model.predict(self._rows)[self._row_of_valid]
        if not np.array_equal(q, self.q):
            self.q, self._plan = q, None
        p_hat = label_pmf(self.p[omega], valid)
        gap = kl_divergence(p_hat, label_pmf(q_before, valid))  # D_KL(p^t || q^{t-1}) on Omega
        self.state_selector.update(omega, gap)  # Eq. 1-2 -> new cluster weights
        kl_now = kl_divergence(p_hat, label_pmf(self.q[omega], valid))
        self.values[batch.format] = float(np.mean(kl_now))  # Eq. 3: V_f* = mean over Omega
        self.counts[batch.format] += 1  # Alg. 2 l.11: n_f* += 1
        # Stopping statistic: how wrong q^{t-1} was about the labels just received, on those
        # (s, a) only (see ``stopping_divergence``).
        labelled = answered.any(axis=1)
        fresh = None
        if labelled.any():
            fresh = float(np.mean(kl_divergence(
                label_pmf(self.p[omega][labelled], answered[labelled]),
                label_pmf(q_before[labelled], answered[labelled]))))
        return {"kl_omega": self.values[batch.format], "learning_gap": float(np.mean(gap)),
                "prediction_gap": fresh, "n_labels": int(self.observed.sum())}

    def stopping_divergence(self) -> float:
        """The divergence the KLD stopping rule compares with delta (Sec. "Stopping Criteria").

        The paper stops when D_KL(p_hat || q_hat) <= delta. With p initialised from a uniform
        prior (Alg. 2 l.2), p_hat of a partly queried state is dominated by that prior and the
        literal divergence never approaches 0. We therefore measure it where p holds feedback:
        for each round, D_KL between the PMF of the labels just received and the PMF of what the
        model predicted for the same (s, a) before training on them, averaged over the states
        of the round and over the last ``config.kld_window`` rounds with labels. It is small
        once the model predicts new feedback correctly.
        """
        gaps = [r["prediction_gap"] for r in self.history
                if r["received"] and r.get("prediction_gap") is not None]
        if len(gaps) < self.config.kld_window:
            return float("inf")
        return float(np.mean(gaps[-self.config.kld_window:]))

    def _check_stopping(self, record: Mapping[str, Any]) -> None:
        if self.budget <= 0:  # Alg. 2 l.3: stop when the budget is spent ...
            self.stop_reason = "budget"
        elif (self.config.stopping == "kld" and record["received"]
              and self.stopping_divergence() <= self.config.delta):  # ... or D_KL <= delta
            self.stop_reason = "kld"
        elif len(self.history) >= self.config.max_iterations:
            self.stop_reason = "max_iterations"

    # -- what was learned -------------------------------------------------------------------
    def penalty(self) -> np.ndarray:
        """The learned penalty R_hat_N(s, a) as a cost, shape (S, A).

        0 / 5 / 10 by the learned label; RI's posterior estimate (any value >= 0) for RI.
        """
        return self.predicted_penalty()

    def predicted_penalty(self, mdp: TabularMDP | None = None) -> np.ndarray:
        """R_hat_N of every (s, a) of ``mdp`` (default: the training domain), shape (S, A)."""
        if self.models_reward:
            return self.format_selector.penalty_table(mdp or self.mdp)
        return PENALTY[self.predict_labels(mdp)]

    def predict_labels(self, mdp: TabularMDP | None = None) -> np.ndarray:
        """The learned NSE labels of every (s, a) of ``mdp`` (default: the training domain).

        A test map shares the feature space, so the same model generalises to it.
        """
        if mdp is None or mdp is self.mdp:
            return self.q
        if self.models_reward:
            return labels_of_penalty(self.format_selector.penalty_table(mdp))
        if not self.observed.any():
            return np.full((mdp.n_states, mdp.n_actions), Label.SAFE, dtype=np.int8)
        return predict_table(self.trained_model(), mdp.learning_features(self.config.features),
                             mdp.valid_actions).astype(np.int8)

    def trained_model(self) -> NSEClassifier:
        """The NSE model fitted on p's labelled examples (a restored learner refits it, which
        gives the same model: the fit is deterministic)."""
        if not self.observed.any():
            raise RuntimeError("no feedback yet: the NSE model has nothing to learn from")
        if not self._model_fitted:
            self.model.fit(self.features[self.observed], self.p[self.observed])
            self._model_fitted = True
        return self.model

    def plan(self) -> Plan:
        """The robot's current plan for theta1 R_T + theta2 R_hat_N."""
        if self._plan is None:
            self._plan = plan(self.mdp, self.penalty(), theta1=self.config.theta1,
                              theta2=self.config.theta2)
        return self._plan

    def policy(self) -> np.ndarray:
        return self.plan().policy

    @property
    def budget_used(self) -> float:
        return float(self.config.budget - self.budget)

    # -- persistence ------------------------------------------------------------------------
    def to_state(self) -> dict[str, Any]:
        """The whole learner as JSON-compatible data (versioned)."""
        return {
            "version": STATE_VERSION,
            "strategy": self.strategy,
            "domain": {"name": self.mdp.name, "instance": self.mdp.instance,
                       "n_states": self.mdp.n_states, "n_actions": self.mdp.n_actions},
            "config": asdict(self.config),
            "preferences": self.preferences.to_dict(),
            "state_selector": {"kind": self.state_selector.kind,
                               "params": self.state_selector.params(),
                               "state": self.state_selector.get_state()},
            "format_selector": {"kind": self.format_selector.kind,
                                "params": self.format_selector.params(),
                                "state": self.format_selector.get_state()},
            "t": self.t,
            "budget": self.budget,
            "values": dict(self.values),
            "counts": dict(self.counts),
            "p": encode_labels(self.p),
            "observed": encode_labels(self.observed),
            "q": encode_labels(self.q),
            "rng": generator_state(self.rng),
            "pending": None if self.pending is None else self.pending.to_dict(),
            "history": self.history,
            "stop_reason": self.stop_reason,
            # the NSE model's kept setting: a restored learner refits the same model with it
            "model_search": self.model.__dict__.get("search_state_"),
        }

    def _load(self, state: Mapping[str, Any]) -> None:
        """Continue from ``state`` (from ``to_state``): the parts resume from what they saved,
        nothing is fitted or drawn again."""
        if state.get("version") not in READABLE_VERSIONS:
            raise ValueError(f"unsupported learner state version {state.get('version')!r} "
                             f"(this engine reads versions {READABLE_VERSIONS})")
        domain = state["domain"]
        if (domain["name"], domain["n_states"], domain["n_actions"]) != (
                self.mdp.name, self.mdp.n_states, self.mdp.n_actions):
            raise ValueError(f"state is for domain {domain['name']!r} with {domain['n_states']} "
                             f"states, not {self.mdp.name!r} with {self.mdp.n_states}")
        shape = (self.mdp.n_states, self.mdp.n_actions)
        self.state_selector.resume(self.mdp, self.eligible, state["state_selector"]["state"])
        self.format_selector.resume(self.mdp, self.preferences,
                                    state["format_selector"]["state"])
        self.t = int(state["t"])
        self.budget = float(state["budget"])
        self.values = {f: float(v) for f, v in state["values"].items()}
        self.counts = {f: int(n) for f, n in state["counts"].items()}
        self.p = decode_labels(state["p"], shape).astype(np.int8)
        self.observed = decode_labels(state["observed"], shape).astype(bool)
        self.q = decode_labels(state["q"], shape).astype(np.int8)
        self.rng = generator_from_state(state["rng"])
        self.pending = None if state["pending"] is None else QueryBatch.from_dict(state["pending"])
        self.history = list(state["history"])
        self.stop_reason = state["stop_reason"]
        self.model.search_state_ = state.get("model_search")  # version 2: none kept
