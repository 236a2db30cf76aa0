"""What the delivery scene offers the checks that draw whole frames (``app.render.visibility``,
the render tests): its physics clients, a frame arranged in full, and what stands on the table.

The scene (``app.render.delivery.DeliveryScene``) draws a clip in layers and never arranges a
whole frame; these methods do, so they live apart from the drawing code.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from app.render.base import Step
from app.render.motion import Pose
from app.render.props import Prop

if TYPE_CHECKING:
    from app.render.delivery import DeliveryScene


class FrameChecks:
    """Mixed into ``DeliveryScene``: whole frames for checks (never used to draw a clip)."""

    @property
    def clients(self: DeliveryScene) -> tuple[int, int]:
        """The physics clients of the table (and what stands on it) and of the arm."""
        return self._client, self._arm_client

    def arrange(self: DeliveryScene, step: Step, t: float) -> Pose:
        """Put everything where it is at time ``t`` of ``step`` and show it, in both clients
        (nothing else is visible); the pose of what moves."""
        key, _, _ = self._arrangement(step)
        statics = self._place_still(key)
        pose = self.motion.pose(step, t)
        show(self._table_props, statics + self._pose_struck(step, pose))
        show(self._arm_props, self._pose_arm(pose))
        self.arm.unpark()
        return pose

    def things(self: DeliveryScene, step: Step,
               pose: Pose) -> list[tuple[str, Prop, tuple[int, int]]]:
        """What stands on the table in a frame arranged by :meth:`arrange`, with its cell:
        obstacles, bins, and objects not in the gripper that are not in their bin."""
        struck = self.motion.struck(step)
        found = []
        for cell, prop in self._obstacles.items():
            if cell == struck and self.settings.highlight_side_effects and pose.struck > 0:
                prop = self._red[cell]
            found.append((f"{prop.name} {cell}", prop, cell))
        for name, cell in self.mdp.meta["bins"].items():
            found.append((f"{name} bin", self._bins[name], tuple(cell)))
        info = self.mdp.state_info[step.state]
        loose = dict(pose.loose)
        for kind, spec in self.mdp.meta["objects"].items():
            waiting = not info[f"delivered_{kind}"] and info["carrying"] != kind
            cell = tuple(spec["cell"])
            if kind in loose and loose[kind][2] <= self.table.rest_z(kind) + 1e-9:
                found.append((kind, self._carried[kind], cell))  # waiting to be picked
            elif waiting and kind not in loose and kind != pose.held:
                found.append((kind, self._objects[kind], cell))
        return found


def show(props: list[Prop], visible: list[Prop]) -> None:
    """Of ``props``, make exactly ``visible`` visible; park the rest."""
    chosen = {id(q) for q in visible}
    for prop in props:
        if id(prop) in chosen:
            prop.unpark()
        else:
            prop.park()
