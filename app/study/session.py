"""The participant's session as a step machine: a pure function of (state, answer).

``answer_step`` takes the saved session state and one posted answer and returns the new state,
the records to store and the next step; it never touches a database. The API layer loads the
state, calls it and commits state and records in one transaction, so every acknowledged answer
is durable together with the learner state it changed.

The state is JSON: the stage cursor, the step counter, the training answers, the participant's
preference model, and the full ``Learner.to_state()`` of each condition.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.afs.domains.base import TabularMDP
from app.afs.formats import AnswerError, Query, get_format
from app.afs.nse_model import ModelCache
from app.afs.planning import evaluate_policy, plan
from app.afs.preferences import PreferenceModel
from app.afs.ri import fit_rationality
from app.afs.strategies import make_learner, restore_learner
from app.study.plan import Stage, session_outline
from app.study.protocol import Protocol
from app.study.questionnaires import QuestionnaireError, get_questionnaire, validate_answers
from app.study.views import query_view, rollout_view

SESSION_VERSION = 1


class StepConflictError(Exception):
    """The posted step is not the current one (HTTP 409)."""

    def __init__(self, current_step_id: int) -> None:
        super().__init__(f"step is not current; the current step is {current_step_id}")
        self.current_step_id = current_step_id


class StepError(ValueError):
    """A malformed or out-of-range answer (HTTP 422); ``field`` is the path of the problem."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


@dataclass
class Outcome:
    """What answering a step produced."""

    state: dict[str, Any]
    step: dict[str, Any]
    records: list[dict[str, Any]] = field(default_factory=list)
    duplicate: bool = False


@dataclass
class SessionContext:
    """What the step machine needs besides the state: the protocol, its domain, shared caches."""

    protocol: Protocol
    mdp: TabularMDP
    model_cache: ModelCache | None = None
    #: callable (state, action name) -> URL or None (no clip yet); for a rollout it is called
    #: with (its steps [(state, action, next_state), ...], "rollout").
    clip_url: Any = None

    def __post_init__(self) -> None:
        self._outlines: dict[tuple[str, ...], list[Stage]] = {}

    def outline(self, order: list[str]) -> list[Stage]:
        key = tuple(order)
        if key not in self._outlines:
            self._outlines[key] = session_outline(self.protocol, order)
        return self._outlines[key]


# -- starting ---------------------------------------------------------------------------------


def new_session(ctx: SessionContext, order: list[str], seed: int, now: str) -> dict[str, Any]:
    """The state of a participant who has not answered anything yet."""
    protocol, mdp = ctx.protocol, ctx.mdp
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])
    practice = {fmt: [q.to_dict() for q in _practice_queries(mdp, fmt,
                                                              protocol.training.practice_queries,
                                                              rng)]
                for fmt in protocol.formats}
    return {"version": SESSION_VERSION, "seed": seed, "order": list(order), "stage": 0,
            "step_id": 1, "served_at": now, "last": None, "practice": practice,
            "practice_answers": {fmt: [] for fmt in protocol.formats}, "ratings": {},
            "preferences": None, "betas": None, "learners": {}, "batch_answers": [],
            "results": {}}


def _practice_queries(mdp: TabularMDP, fmt: str, n: int, rng: np.random.Generator) -> list[Query]:
    """Practice states: half where some action causes an NSE (so practice shows both kinds)."""
    states = np.flatnonzero(~mdp.goal)
    risky = np.flatnonzero((mdp.true_labels > 0).any(axis=1) & ~mdp.goal)
    n_risky = min(len(risky), (n + 1) // 2)
    chosen = list(rng.choice(risky, size=n_risky, replace=False)) if n_risky else []
    rest = np.setdiff1d(states, chosen)
    chosen += list(rng.choice(rest, size=min(n - n_risky, len(rest)), replace=False))
    policy = plan(mdp, None).policy  # the robot's primary policy: nothing learned yet
    return get_format(fmt).make_queries(rng.permutation(chosen), mdp, policy, rng)


# -- reading ----------------------------------------------------------------------------------


def current_step(ctx: SessionContext, state: Mapping[str, Any]) -> dict[str, Any]:
    """The step the participant is on, as the API returns it."""
    outline = ctx.outline(state["order"])
    stage = outline[state["stage"]]
    step = {"step_id": state["step_id"], "kind": _kind(stage), "phase": stage.phase,
            "condition": stage.condition,
            "progress": {"done": state["step_id"] - 1, "total": _total_steps(ctx, state)},
            "served_at": state["served_at"]}
    protocol = ctx.protocol
    if stage.kind == "consent":
        step.update(title=protocol.title, text=protocol.consent)
    elif stage.kind == "instructions":
        page = protocol.instructions[stage.index]
        step.update(title=page.title, text=page.text)
    elif stage.kind == "tutorial":
        fmt = get_format(stage.format)
        step.update(title=f"Practice: {fmt.title}", format=stage.format,
                    text=protocol.training.tutorial.get(stage.format, ""))
    elif stage.kind == "practice":
        query = Query.from_dict(state["practice"][stage.format][stage.index])
        step["query"] = query_view(ctx, query, skippable=protocol.training.skippable)
    elif stage.kind == "learning":
        learner_state = state["learners"][stage.condition]
        batch = learner_state["pending"]
        query = Query.from_dict(batch["queries"][len(state["batch_answers"])])
        step["query"] = query_view(ctx, query, skippable=True,
                                   iteration=batch["iteration"])
    elif stage.kind == "questionnaire":
        step["questionnaire"] = _questionnaire(ctx, stage).to_dict()
    elif stage.kind == "rollout":
        step["rollout"] = state["results"][stage.condition]["rollout"]
    elif stage.kind == "done":
        step["completion_url"] = protocol.recruitment.completion_url
    return step


def _kind(stage: Stage) -> str:
    return {"tutorial": "instructions", "practice": "query", "learning": "query"}.get(
        stage.kind, stage.kind)


def _questionnaire(ctx: SessionContext, stage: Stage):
    return get_questionnaire(stage.questionnaire, ctx.protocol, stage.context)


def _total_steps(ctx: SessionContext, state: Mapping[str, Any]) -> int:
    """Steps done plus an estimate of those ahead (learning length depends on the answers)."""
    outline = ctx.outline(state["order"])
    ahead = 0
    for i, stage in enumerate(outline[state["stage"]:], start=state["stage"]):
        if stage.kind != "learning":
            ahead += 1 if stage.kind != "done" else 0
            continue
        condition = ctx.protocol.condition(stage.condition)
        learner = state["learners"].get(stage.condition)
        budget = learner["budget"] if learner and i == state["stage"] else condition.budget
        costs = (state["preferences"] or {}).get("cost") or {}
        mean_cost = float(np.mean(list(costs.values()))) if costs else 1.0
        n_critical = condition.n_critical or max(1, round(0.05 * ctx.mdp.n_states))
        ahead += math.ceil(max(budget, 0) / mean_cost) * n_critical
    return state["step_id"] - 1 + ahead


# -- answering --------------------------------------------------------------------------------


def answer_step(ctx: SessionContext, state: Mapping[str, Any], step_id: int,
                body: Mapping[str, Any], now: str) -> Outcome:
    """Apply one posted answer. Raises StepConflictError (stale step) or StepError (bad answer).

    Re-posting the answer that moved the session to its current step returns the current step
    with ``duplicate=True`` and no records (double clicks, retries).
    """
    if not isinstance(body, Mapping):
        raise StepError("body", "must be a JSON object")
    digest = _digest(body)
    last = state.get("last")
    if last and step_id == last["step_id"] and digest == last["digest"]:
        return Outcome(dict(state), current_step(ctx, state), duplicate=True)
    if step_id != state["step_id"]:
        raise StepConflictError(state["step_id"])
    new = _copy_state(state)
    stage = ctx.outline(new["order"])[new["stage"]]
    records = [{"table": "step", "step_id": step_id, "kind": _kind(stage), "phase": stage.phase,
                "condition": stage.condition, "served_at": new["served_at"], "answered_at": now,
                "client_time_ms": _client_time(body)}]
    handler = _HANDLERS[stage.kind]
    advance = handler(ctx, new, stage, body, records)
    if advance:
        new["stage"] += 1
        _enter_stage(ctx, new, records)
    new["last"] = {"step_id": step_id, "digest": digest}
    new["step_id"] = step_id + 1
    new["served_at"] = now
    return Outcome(new, current_step(ctx, new), records)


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


def _digest(body: Mapping[str, Any]) -> str:
    canonical = {k: v for k, v in body.items() if k != "client_time_ms"}
    return hashlib.sha256(json.dumps(canonical, sort_keys=True).encode()).hexdigest()[:32]


def _client_time(body: Mapping[str, Any]) -> float | None:
    value = body.get("client_time_ms")
    if value is None:
        return None
    if not isinstance(value, int | float) or isinstance(value, bool) or value < 0:
        raise StepError("client_time_ms", "must be a non-negative number of milliseconds")
    return float(value)


def _ack(ctx, state, stage, body, records) -> bool:
    if body.get("ack") is not True:
        raise StepError("ack", "must be true")
    return True


def _done(ctx, state, stage, body, records) -> bool:
    raise StepError("step", "the session is complete; there is nothing to answer")


def _parse_query_answer(ctx: SessionContext, query: Query, body: Mapping[str, Any],
                        skippable: bool) -> dict[str, Any] | None:
    """The raw answer, validated, or None for a skip."""
    answer = {k: v for k, v in body.items() if k != "client_time_ms"}
    if answer.get("skip") is True:
        if not skippable:
            raise StepError("skip", "this query cannot be skipped")
        return None
    try:
        get_format(query.format).parse_answer(query, answer, ctx.mdp)
    except AnswerError as exc:
        raise StepError(exc.field, exc.message) from None
    return answer


def _practice(ctx, state, stage, body, records) -> bool:
    query = Query.from_dict(state["practice"][stage.format][stage.index])
    answer = _parse_query_answer(ctx, query, body, ctx.protocol.training.skippable)
    state["practice_answers"][stage.format].append(answer)
    records.append(_response_record(ctx, query, answer, stage, iteration=None, position=None))
    return True


def _learning(ctx, state, stage, body, records) -> bool:
    learner_state = state["learners"][stage.condition]
    batch = learner_state["pending"]
    query = Query.from_dict(batch["queries"][len(state["batch_answers"])])
    answer = _parse_query_answer(ctx, query, body, skippable=True)
    state["batch_answers"].append(answer)
    records.append(_response_record(ctx, query, answer, stage, iteration=batch["iteration"],
                                    position=stage.context["position"]))
    if len(state["batch_answers"]) < len(batch["queries"]):
        return False
    learner = restore_learner(ctx.mdp, learner_state, ctx.model_cache)
    learner.observe(state["batch_answers"])  # Alg. 2 l.6-13 for this round
    state["batch_answers"] = []
    if not learner.done:
        learner.propose()
    state["learners"][stage.condition] = learner.to_state()
    records.append({"table": "iteration", "condition": stage.condition,
                    "order_position": stage.context["position"], **learner.history[-1]})
    if not learner.done:
        return False
    state["results"][stage.condition] = _condition_result(ctx, learner, stage, state["seed"])
    records.append({"table": "condition_result", **{k: v for k, v in
                                                    state["results"][stage.condition].items()
                                                    if k != "rollout"}})
    return True


def _questionnaire_answer(ctx, state, stage, body, records) -> bool:
    questionnaire = _questionnaire(ctx, stage)
    answers = body.get("answers")
    if not isinstance(answers, Mapping):
        raise StepError("answers", "must be an object mapping item ids to numbers")
    try:
        values = validate_answers(questionnaire, answers)
    except QuestionnaireError as exc:
        raise StepError(exc.field, exc.message) from None
    for item, value in values.items():
        records.append({"table": "questionnaire", "phase": stage.phase,
                        "condition": stage.condition,
                        "order_position": stage.context.get("position"),
                        "format": stage.format, "when": stage.context.get("when"),
                        "questionnaire": questionnaire.id, "instrument": questionnaire.instrument,
                        "item": item, "value": float(value)})
    if stage.questionnaire == "format_ratings":
        state["ratings"][stage.format] = dict(values)
    return True


_HANDLERS = {"consent": _ack, "instructions": _ack, "tutorial": _ack, "rollout": _ack,
             "practice": _practice, "learning": _learning,
             "questionnaire": _questionnaire_answer, "done": _done}


# -- entering stages --------------------------------------------------------------------------


def _enter_stage(ctx: SessionContext, state: dict[str, Any], records: list[dict]) -> None:
    """Set up the stage the cursor just moved to (preference model, a condition's learner)."""
    stage = ctx.outline(state["order"])[state["stage"]]
    if stage.phase != "training" and state["preferences"] is None:
        _finish_training(ctx, state, records)
    if stage.kind == "learning":
        condition = ctx.protocol.condition(stage.condition)
        prefs = PreferenceModel.from_dict(state["preferences"])
        seed = int(np.random.SeedSequence([state["seed"], stage.context["position"]])
                   .generate_state(1)[0])
        learner = make_learner(condition.strategy, ctx.mdp, prefs,
                               condition.learner_config(seed),
                               condition.strategy_options(state["betas"]), ctx.model_cache)
        learner.propose()
        state["learners"][stage.condition] = learner.to_state()
        state["batch_answers"] = []


def _finish_training(ctx: SessionContext, state: dict[str, Any], records: list[dict]) -> None:
    """The participant's preference model D and RI's rationality per format, from training."""
    spec, formats = ctx.protocol.preferences, ctx.protocol.formats
    psi, cost = {}, {}
    for fmt in formats:
        rating = state["ratings"].get(fmt, {})
        answers = state["practice_answers"][fmt]
        if spec.source == "fixed":
            psi[fmt], cost[fmt] = spec.psi[fmt], spec.cost[fmt]
        elif spec.source == "response_rate":
            psi[fmt] = sum(a is not None for a in answers) / max(1, len(answers))
            cost[fmt] = float(rating.get("effort", 1.0))
        else:  # self_report
            psi[fmt] = float(rating.get("psi", 100.0)) / 100.0
            cost[fmt] = float(rating.get("effort", 1.0))
    state["preferences"] = PreferenceModel(tuple(formats), psi, cost).to_dict()
    calibration = [(Query.from_dict(q), a) for fmt in formats
                   for q, a in zip(state["practice"][fmt], state["practice_answers"][fmt],
                                   strict=False) if a is not None]
    state["betas"] = fit_rationality(ctx.mdp, calibration, formats)
    for fmt in formats:
        records.append({"table": "preference", "format": fmt, "psi": psi[fmt],
                        "cost": cost[fmt], "beta": state["betas"][fmt], "source": spec.source})


def _condition_result(ctx: SessionContext, learner, stage: Stage, seed: int) -> dict[str, Any]:
    """The learned policy on the true NSE penalty (the paper's H1 measure) and its rollout."""
    policy = learner.policy()  # planned once on theta1 R_T + theta2 R_hat_N, and cached
    evaluation = evaluate_policy(ctx.mdp, policy, np.random.default_rng(seed), n_episodes=100)
    return {"condition": stage.condition, "order_position": stage.context["position"],
            "strategy": learner.strategy, **evaluation.to_dict(),
            "budget_used": learner.budget_used, "iterations": len(learner.history),
            "queries": sum(len(r["states"]) for r in learner.history),
            "rollout": rollout_view(ctx, policy, np.random.default_rng(seed))}


def _response_record(ctx: SessionContext, query: Query, answer: Mapping[str, Any] | None,
                     stage: Stage, iteration: int | None, position: int | None) -> dict:
    names = ctx.mdp.action_names
    labels = [] if answer is None else get_format(query.format).labels(query, answer, ctx.mdp)
    return {"table": "response", "phase": stage.phase, "condition": stage.condition,
            "order_position": position, "iteration": iteration, "format": query.format,
            "state": query.state, "cell": ctx.mdp.state_info[query.state]["cell"],
            "action": None if query.action is None else names[query.action],
            "options": [names[a] for a in query.options], "answer": answer,
            "skipped": answer is None,
            "labels": [[int(s), names[a], int(label)] for s, a, label in labels]}
