"""How far a participant is through the session: steps done and an honest estimate of the whole.

Every stage but a learning one is one step (two with practice feedback: its own stage). A
learning stage lasts as many rounds as its budget allows: each round asks up to ``n_critical``
queries and costs C(f) of the format the strategy asks in (Alg. 2 l.13), so a condition with
budget B and rounds of cost c asks about ceil(B / c) rounds. Before the participant's own
preference model is known (during training) the costs are the protocol's fixed ones, or the
middle of the effort scale; the current round and budget come from the learner itself.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from app.afs.strategies import format_selector
from app.study.context import SessionContext
from app.study.protocol import ConditionSpec
from app.study.stages.learning import saved_learner

#: The effort rating C(f) assumed before a participant has given theirs: the harmonic mean of
#: the 1-7 scale, so that B / C is the expected number of rounds when any rating is as likely.
PRIOR_COST = 7 / sum(1 / c for c in range(1, 8))


def total_steps(ctx: SessionContext, state: Mapping[str, Any]) -> int:
    """Steps done plus an estimate of those ahead."""
    outline = ctx.outline(state["order"])
    ahead = 0
    for i, stage in enumerate(outline[state["stage"]:], start=state["stage"]):
        if stage.kind == "done":
            continue
        if stage.kind != "learning":
            ahead += 1
            continue
        condition = ctx.protocol.condition(stage.condition)
        costs = _costs(ctx, state)
        per_round = _queries_per_round(ctx, condition)
        saved = state["learners"].get(stage.condition)
        if i == state["stage"] and saved is not None:
            learner = saved_learner(saved)
            pending = len(learner.pending.queries) if learner.pending else 0
            left = pending - len(state["batch_answers"])
            budget = learner.remaining_budget - (costs[learner.pending.format]
                                                 if learner.pending else 0.0)
            ahead += left + _rounds(budget, _round_cost(condition, costs, state)) * per_round
        else:
            ahead += _rounds(condition.budget, _round_cost(condition, costs, state)) * per_round
    return state["step_id"] - 1 + ahead


def _costs(ctx: SessionContext, state: Mapping[str, Any]) -> dict[str, float]:
    """C(f) per format: the participant's model, else the protocol's fixed costs, else the
    effort ratings given so far in training (the prior for formats not rated yet)."""
    if state.get("preferences"):
        return {f: float(c) for f, c in state["preferences"]["cost"].items()}
    spec = ctx.protocol.preferences
    if spec.source == "fixed" and spec.cost:
        return {f: float(spec.cost[f]) for f in ctx.protocol.formats}
    ratings = state.get("ratings", {})
    return {f: float(ratings.get(f, {}).get("effort", PRIOR_COST)) for f in ctx.protocol.formats}


def _round_cost(condition: ConditionSpec, costs: Mapping[str, float],
                state: Mapping[str, Any]) -> float:
    """What a round of this condition's strategy is expected to cost (its format selector
    says: the fixed format's C, the cheapest, the most probable's, or the mean)."""
    psi = state["preferences"]["psi"] if state.get("preferences") else None
    selector = format_selector(condition.strategy, condition.strategy_options())
    return selector.expected_cost(costs, psi)


def _queries_per_round(ctx: SessionContext, condition: ConditionSpec) -> int:
    eligible = int((~ctx.mdp.goal).sum())
    return min(eligible, condition.n_critical or max(1, round(0.05 * ctx.mdp.n_states)))


def _rounds(budget: float, cost: float) -> int:
    """Rounds until the budget is spent: each takes ``cost`` from it (Alg. 2 l.13)."""
    return math.ceil(max(budget, 0.0) / max(cost, 1e-9))
