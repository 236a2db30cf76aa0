"""The participant's session as a step machine: a pure function of (state, answer).

``answer_step`` takes the saved session state and one posted body and returns the new state,
the typed records to store and the next step; it never touches a database or a disk. The API
layer loads the state, calls it and commits state and records in one transaction, so every
acknowledged answer is durable together with the learner state it changed.

This module keeps the cursor (which stage, which step); what each kind of stage shows and does
with its answer is in ``app.study.stages``. The state is JSON:

================  ===============================================================================
key               value
================  ===============================================================================
version, seed     the state's format; the participant's seed (all their randomness comes from it)
order             the participant's condition order
stage, step_id    the cursor: index into the session outline, and the current step's id
served_at         when the current step was first sent
last              step id and digest of the answer that led to the current step (re-posts)
practice          per format, the training queries (``Query.to_dict()``)
practice_answers  per format, the canonical answers given (None: skipped)
ratings           per format, the ``format_ratings`` answers
preferences       the participant's preference model D, once training is over
betas             RI's rationality per format, fitted from the training answers
learners          per condition, the learner's ``to_state()``
batch_answers     the answers to the current learning round so far
results           per condition, its evaluated policy and rollout
started_at        when the session's first step was served (``recruitment.time_limit_minutes``)
outcome           how the session ended: None until the done step, then completed, no_consent,
                  screened_out or timed_out (:data:`OUTCOMES`)
attention_failures  how many attention checks the participant failed
================  ===============================================================================
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from datetime import datetime
from typing import Any

import numpy as np

from app.afs.domains.base import TabularMDP
from app.afs.formats import Query, get_format
from app.afs.planning import primary_plan
from app.afs.streams import practice_stream
from app.study.bodies import CLIENT_TIMING, ClientTiming, validate
from app.study.context import SessionContext
from app.study.errors import InvalidError, StaleStepError
from app.study.plan import Stage
from app.study.progress import total_steps
from app.study.records import Record, StepRecord
from app.study.stages import STAGES, Step
from app.study.steps import Progress
from app.study.training import finish_training

SESSION_VERSION = 1
#: Every way a session ends (the done step's ``outcome``, the exports' ``outcome`` column).
OUTCOMES = ("completed", "no_consent", "screened_out", "timed_out")


@dataclass
class Outcome:
    """What answering a step produced."""

    state: dict[str, Any]
    step: Step
    records: list[Record] = field(default_factory=list)
    duplicate: bool = False


# -- starting ---------------------------------------------------------------------------------


def new_session(ctx: SessionContext, order: list[str], seed: int, now: str) -> dict[str, Any]:
    """The state of a participant who has not answered anything yet."""
    protocol, mdp = ctx.protocol, ctx.mdp
    rng = practice_stream(seed)
    practice = {fmt: [q.to_dict() for q in _practice_queries(mdp, fmt,
                                                              protocol.training.practice_queries,
                                                              rng)]
                for fmt in protocol.formats}
    return {"version": SESSION_VERSION, "seed": seed, "order": list(order), "stage": 0,
            "step_id": 1, "served_at": now, "last": None, "practice": practice,
            "practice_answers": {fmt: [] for fmt in protocol.formats}, "ratings": {},
            "preferences": None, "betas": None, "learners": {}, "batch_answers": [],
            "results": {}, "started_at": now, "outcome": None, "attention_failures": 0}


def _practice_queries(mdp: TabularMDP, fmt: str, n: int, rng: np.random.Generator) -> list[Query]:
    """Practice states: half where some action causes an NSE (so practice shows both kinds)."""
    states = np.flatnonzero(~mdp.goal)
    risky = np.flatnonzero((mdp.true_labels > 0).any(axis=1) & ~mdp.goal)
    n_risky = min(len(risky), (n + 1) // 2)
    chosen = list(rng.choice(risky, size=n_risky, replace=False)) if n_risky else []
    rest = np.setdiff1d(states, chosen)
    chosen += list(rng.choice(rest, size=min(n - n_risky, len(rest)), replace=False))
    return get_format(fmt).make_queries(rng.permutation(chosen), mdp, primary_plan(mdp).policy, rng)


# -- reading ----------------------------------------------------------------------------------


def current_step(ctx: SessionContext, state: Mapping[str, Any]) -> Step:
    """The step the participant is on, as the API returns it."""
    stage = ctx.outline(state["order"])[state["stage"]]
    common = {"step_id": state["step_id"], "phase": stage.phase, "condition": stage.condition,
              "progress": Progress(done=state["step_id"] - 1, total=total_steps(ctx, state)),
              "served_at": state["served_at"]}
    return STAGES[stage.kind].view(ctx, state, stage, common)


def current_stage(ctx: SessionContext, state: Mapping[str, Any]) -> Stage:
    return ctx.outline(state["order"])[state["stage"]]


# -- answering --------------------------------------------------------------------------------


def answer_step(ctx: SessionContext, state: Mapping[str, Any], step_id: int, body: Any,
                now: str, sent_at: Callable[[], str] | None = None) -> Outcome:
    """Apply one posted answer that arrived at ``now``. Raises StaleStepError (409) or
    InvalidError (422).

    ``sent_at`` is the clock read once the next step is ready to be sent (after any retraining),
    which is when the next step counts as served; by default ``now``. Re-posting the answer
    that moved the session to its current step returns the current step with
    ``duplicate=True`` and no records (double clicks, retries). A session past its time limit
    ends as timed out instead, whatever was posted (:func:`time_out`).
    """
    ended = time_out(ctx, state, datetime.fromisoformat(now))
    if ended is not None:
        return Outcome(ended, current_step(ctx, ended))
    if not isinstance(body, Mapping):
        raise InvalidError.at("body", "must be a JSON object", "model_type")
    # A re-post is recognised by what it says, whatever its clocks.
    canonical = {k: v for k, v in body.items() if k not in CLIENT_TIMING}
    digest = hashlib.sha256(json.dumps(canonical, sort_keys=True).encode()).hexdigest()[:32]
    last = state.get("last")
    if last and step_id == last["step_id"] and digest == last["digest"]:
        validate(ClientTiming, body)  # a retry's clocks may differ: check them
        return Outcome(dict(state), current_step(ctx, state), duplicate=True)
    if step_id != state["step_id"]:
        raise StaleStepError(state["step_id"])
    stage = current_stage(ctx, state)
    handler = STAGES[stage.kind]
    answer = validate(handler.body_model(ctx, state, stage, body), body)  # the one validation
    new = _copy_state(state)
    turn = handler.answer(ctx, new, stage, answer)
    records: list[Record] = [StepRecord(
        phase=stage.phase, condition=stage.condition,
        order_position=stage.context.get("position"), step_id=step_id,
        kind=handler.step_kind, served_at=new["served_at"], answered_at=now,
        **answer.clocks()), *turn.records]
    if turn.end is not None:
        _end(ctx, new, turn.end)
    elif turn.advance:
        new["stage"] += 1
        records += _enter_stage(ctx, new)
        if current_stage(ctx, new).kind == "done":
            new["outcome"] = "completed"
    new["last"] = {"step_id": step_id, "digest": digest}
    new["step_id"] = step_id + 1
    new["served_at"] = sent_at() if sent_at else now
    return Outcome(new, current_step(ctx, new), records)


def _end(ctx: SessionContext, state: dict[str, Any], outcome: str) -> None:
    """Move the cursor to the done stage with ``outcome``."""
    state["outcome"] = outcome
    state["stage"] = len(ctx.outline(state["order"])) - 1


def time_out(ctx: SessionContext, state: Mapping[str, Any], now: datetime) -> dict[str, Any] | None:
    """The state of a session past ``recruitment.time_limit_minutes`` (ended as timed out,
    the data so far kept), or None while it has time left or has ended already."""
    left = seconds_left(ctx, state, now)
    if left is None or left > 0:
        return None
    new = _copy_state(state)
    _end(ctx, new, "timed_out")
    new["last"] = None
    new["step_id"] = state["step_id"] + 1
    new["served_at"] = now.isoformat()
    return new


def seconds_left(ctx: SessionContext, state: Mapping[str, Any], now: datetime) -> float | None:
    """How long the session has left (None: no time limit, or it has ended)."""
    limit = ctx.protocol.recruitment.time_limit_minutes
    if limit is None or state.get("outcome") or not state.get("started_at"):
        return None
    started = datetime.fromisoformat(state["started_at"])
    return limit * 60 - (now - started).total_seconds()


def _copy_state(state: Mapping[str, Any]) -> dict[str, Any]:
    """A copy the handlers may change: every container they write into is copied, the rest
    (learner states are replaced whole, never edited) is shared. Much cheaper than deepcopy."""
    new = dict(state)
    new["practice_answers"] = {f: list(a) for f, a in state["practice_answers"].items()}
    new["ratings"] = dict(state["ratings"])
    new["learners"] = dict(state["learners"])
    new["batch_answers"] = list(state["batch_answers"])
    new["results"] = dict(state["results"])
    return new


def _enter_stage(ctx: SessionContext, state: dict[str, Any]) -> list[Record]:
    """Set up the stage the cursor just moved to (preference model, a condition's learner)."""
    stage = current_stage(ctx, state)
    records: list[Record] = []
    if stage.phase != "training" and state["preferences"] is None:
        records += finish_training(ctx, state)
    return records + STAGES[stage.kind].enter(ctx, state, stage)
