"""After a condition's learning: one run of the robot's learned policy, watched and confirmed."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np

from app.study.context import SessionContext
from app.study.stages.base import AcknowledgedStage
from app.study.steps import RolloutView, StepBase


def rollout_of(ctx: SessionContext, policy: np.ndarray, rng: np.random.Generator,
               max_steps: int | None = None) -> RolloutView:
    """One execution of ``policy`` from the start state: the cells visited and actions taken."""
    mdp = ctx.mdp
    max_steps = max_steps or 4 * mdp.n_states
    s, states, actions = mdp.start_state, [mdp.start_state], []
    while not mdp.goal[s] and len(actions) < max_steps:
        a = int(policy[s])
        s = int(rng.choice(mdp.next_states[s, a], p=mdp.probs[s, a]))
        actions.append(a)
        states.append(s)
    links = [ctx.clips.step(*step) for step in zip(states, actions, states[1:], strict=False)]
    return RolloutView(states=[int(x) for x in states],
                       cells=[list(mdp.state_info[x]["cell"]) for x in states],
                       actions=[mdp.action_names[a] for a in actions],
                       clips=[link.url if link else None for link in links],
                       clip_ms=[link.duration_ms if link else None for link in links],
                       stills=[ctx.clips.still(x) for x in states])


class RolloutStep(StepBase):
    kind: Literal["rollout"] = "rollout"
    codebook: ClassVar[str] = "the learned policy shown as a rollout"
    rollout: RolloutView


class RolloutStage(AcknowledgedStage):
    name = "rollout"
    step_model = RolloutStep

    def view(self, ctx, state, stage, common):
        return RolloutStep(**common, rollout=state["results"][stage.condition]["rollout"])
