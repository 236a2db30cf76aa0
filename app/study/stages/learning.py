"""A condition's learning stage: the condition's learner asks its rounds of queries.

The learner's saved state holds the pending round. Each answer is stored in the session state;
when a round is complete the learner is rebuilt from its state (nothing refitted), observes the
round (Alg. 2 l.6-13), retrains and proposes the next one. When it stops, its learned policy is
evaluated on the true NSEs (the paper's H1 measure) and the session moves on.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from typing import Any

from app.afs.learner import SavedLearner
from app.afs.planning import evaluate_policy
from app.afs.preferences import PreferenceModel
from app.afs.strategies import make_learner, restore_learner
from app.afs.streams import condition_seed, result_stream
from app.study.records import ConditionResultRecord, IterationRecord
from app.study.stages.base import Turn
from app.study.stages.query import (
    QueryStage,
    QueryStep,
    answer_query,
    query_view,
    stored_answer,
)
from app.study.stages.rollout import rollout_of


def learner_seed(state, stage) -> int:
    """The learner's seed: from the participant's seed and the condition's place in the order."""
    return condition_seed(state["seed"], stage.context["position"])


_last_read = threading.local()


def saved_learner(saved: Mapping[str, Any]) -> SavedLearner:
    """``SavedLearner.from_state(saved)``, read once per saved state a request handles.

    A request reads the same learner state to validate the answer, to record it, to show the
    next step and to estimate the progress; the state is never changed in place (a learner's
    state is replaced whole), so the last one read in this thread is kept with its reading.
    """
    last = getattr(_last_read, "entry", None)
    if last is not None and last[0] is saved:
        return last[1]
    reading = SavedLearner.from_state(saved)
    _last_read.entry = (saved, reading)
    return reading


def pending_query(state: Mapping[str, Any], stage) -> tuple[Any, Any]:
    """The learner's pending round and the query of it the participant is on."""
    batch = saved_learner(state["learners"][stage.condition]).pending
    return batch, batch.queries[len(state["batch_answers"])]


class LearningStage(QueryStage):
    name = "learning"

    def enter(self, ctx, state, stage):
        condition, queries = ctx.protocol.condition(stage.condition), ctx.protocol.queries
        prefs = PreferenceModel.from_dict(state["preferences"])
        learner = make_learner(
            condition.strategy, ctx.mdp, prefs,
            condition.learner_config(learner_seed(state, stage)),
            condition.strategy_options(state["betas"], queries.about_the_same), ctx.model_cache)
        learner.propose()
        state["learners"][stage.condition] = learner.to_state()
        state["batch_answers"] = []
        return []

    def view(self, ctx, state, stage, common):
        batch, query = pending_query(state, stage)
        return QueryStep(**common, query=query_view(ctx, query, skippable=True,
                                                    iteration=batch.iteration))

    def query_of(self, ctx, state, stage):
        return pending_query(state, stage)[1]

    def answer(self, ctx, state, stage, body):
        saved = state["learners"][stage.condition]
        batch, query = pending_query(state, stage)
        _, record = answer_query(ctx, query, body, stage, state, iteration=batch.iteration,
                                 position=stage.context["position"])
        state["batch_answers"].append(record.answer)
        turn = Turn([record], advance=False)
        if len(state["batch_answers"]) < len(batch.queries):
            return turn
        learner = restore_learner(ctx.mdp, saved, ctx.model_cache)
        learner.observe([stored_answer(ctx, q, a) for q, a in
                         zip(batch.queries, state["batch_answers"], strict=True)])
        state["batch_answers"] = []
        if not learner.done:
            learner.propose()
        state["learners"][stage.condition] = learner.to_state()
        turn.records.append(_iteration_record(learner.history[-1], stage))
        if learner.done:
            result = _condition_result(ctx, learner, stage, state["seed"])
            state["results"][stage.condition] = result
            turn.records.append(_result_record(result, stage))
            turn.advance = True
        return turn


def _iteration_record(entry: dict[str, Any], stage) -> IterationRecord:
    detail = {k: v for k, v in entry.items() if k not in ("t", "format", "received", "budget")}
    return IterationRecord(condition=stage.condition, order_position=stage.context["position"],
                           t=entry["t"], format=entry["format"], received=entry["received"],
                           budget=entry["budget"], detail=detail)


def _condition_result(ctx, learner, stage, seed: int) -> dict[str, Any]:
    """The learned policy on the true NSE penalty and one run of it (kept in the state)."""
    policy = learner.policy()  # planned once on theta1 R_T + theta2 R_hat_N, and cached
    evaluation = evaluate_policy(ctx.mdp, policy, result_stream(seed), n_episodes=100)
    return {"strategy": learner.strategy, **evaluation.to_dict(),
            "budget_used": learner.budget_used, "iterations": len(learner.history),
            "queries": sum(len(r["states"]) for r in learner.history),
            "rollout": rollout_of(ctx, policy, result_stream(seed)).model_dump()}


_RESULT_COLUMNS = ("strategy", "mean_penalty", "mean_mild", "mean_severe", "mean_cost",
                   "budget_used", "iterations", "queries")


def _result_record(result: dict[str, Any], stage) -> ConditionResultRecord:
    return ConditionResultRecord(
        condition=stage.condition, order_position=stage.context["position"],
        **{k: result[k] for k in _RESULT_COLUMNS},
        detail={k: v for k, v in result.items() if k not in (*_RESULT_COLUMNS, "rollout")})
