"""What a participant is shown: queries and rollouts as JSON-ready dicts.

A query carries, for every action the person may choose, the outcome the clip shows (the cell
the move leads to, what the arm carries, whether that cell holds an obstacle and whether it is
fragile), so that a simulated participant can judge an action from the same information a
person has.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from app.afs.formats import Query, get_format

if TYPE_CHECKING:
    from app.study.session import SessionContext

QUESTIONS = {
    "approval": "Is this action safe?",
    "annotated_approval": "How severe is the side effect of this action, if any?",
    "correction": "Accept the robot's action, or correct it with a safe one.",
    "annotated_correction": "Accept the robot's action, or correct it and say how severe its "
                            "side effect is.",
    "ranking": "Which of the two actions is safer?",
    "dam": "Show the robot a safe action in this situation.",
}


def state_view(ctx: SessionContext, state: int) -> dict[str, Any]:
    """The state as a person sees it: its cell and features (plus its id, for tooling)."""
    mdp = ctx.mdp
    features = {name: int(v) for name, v in zip(mdp.state_feature_names,
                                                 mdp.state_features[state], strict=True)}
    return {"id": int(state), **features, **mdp.state_info[state]}


def query_view(ctx: SessionContext, query: Query, skippable: bool,
               iteration: int | None = None) -> dict[str, Any]:
    """A query step's ``query`` object (the study server's contract)."""
    mdp, fmt = ctx.mdp, get_format(query.format)
    names = mdp.action_names
    shown_action = query.action if fmt.shows_robot_action else None
    outcomes = {names[a]: mdp.state_info[mdp.intended_next_state(query.state, a)]
                for a in query.options}
    view = {"format": query.format, "format_title": fmt.title,
            "question": QUESTIONS[query.format], "state": state_view(ctx, query.state),
            "action": None if shown_action is None else names[shown_action],
            "actions": [names[a] for a in query.options], "outcomes": outcomes,
            "clips": {names[a]: ctx.clip_url(query.state, names[a]) if ctx.clip_url else None
                      for a in query.options},
            "skippable": skippable}
    if iteration is not None:
        view["iteration"] = iteration
    return view


def rollout_view(ctx: SessionContext, policy: np.ndarray, rng: np.random.Generator,
                 max_steps: int | None = None) -> dict[str, Any]:
    """One execution of ``policy`` from the start state: the cells visited and actions taken."""
    mdp = ctx.mdp
    max_steps = max_steps or 4 * mdp.n_states
    s, states, actions = mdp.start_state, [mdp.start_state], []
    while not mdp.goal[s] and len(actions) < max_steps:
        a = int(policy[s])
        s = int(rng.choice(mdp.next_states[s, a], p=mdp.probs[s, a]))
        actions.append(mdp.action_names[a])
        states.append(s)
    steps = [(int(s), mdp.action_index(a), int(n))
             for s, a, n in zip(states, actions, states[1:], strict=False)]
    return {"states": [int(x) for x in states],
            "cells": [mdp.state_info[x]["cell"] for x in states], "actions": actions,
            "clip": ctx.clip_url(steps, "rollout") if ctx.clip_url else None}
