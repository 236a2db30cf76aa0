"""The delivery task as a PyBullet scene: a 7-DoF arm on a table, rendered headless.

Everything is built from the domain's layout (``mdp.meta``, the validated delivery YAML): the
grid is taped on the table, the orange plush toy and the white box stand in their cells, the
bins in theirs, and each obstacle looks like its kind (:mod:`app.render.looks`). A new layout
renders without code changes; the cells shrink for layouts larger than the default so the arm
still reaches every cell.

**Seeing what matters.** The camera looks at the table from the front left and the arm stands
behind the grid's far right corner (:mod:`app.render.motion`), so whatever the arm holds up
above the table (its links, its wrist, the gripper's body) is seen *diagonally behind* the cell
it works in, never over the cell it comes from or goes to, which are side by side in a row or a
column. Only the fingers reach down to what they hold. :mod:`app.render.visibility` checks it
on every frame with segmentation masks.

**Collisions.** The empty gripper travels above every obstacle; an object in the gripper hangs
low enough to strike any obstacle in the cell it enters, which is the domain's collision (it
is lifted over bins and waiting objects, which are not obstacles). A struck obstacle tips over
the way it is pushed (turned aside when that is away from the camera, where the arm would hide
it), the same for every collision whatever its NSE label: the participant judges the severity
by the rules. A state in which the arm
holds an object in an obstacle's cell shows that obstacle lying on its side (it can only have
got there by striking it). Only with ``RenderSettings.highlight_side_effects`` does a struck
obstacle also turn red, with its cell outlined in red.

**Frames in layers.** Nothing is simulated: joint angles come from inverse kinematics, so a
frame is a function of the step. What stands still is drawn once per arrangement of the table,
each frame draws only what moves, in the window of the picture it can reach, and glass is
blended over what is behind it (:mod:`app.render.layers`). The arm and what it carries live in
a physics client of their own, so drawing them does not pay for the table's bodies. A move and
its way back, and the same move with other objects already delivered, share the arm's frames.
"""

from __future__ import annotations

import contextlib
import weakref
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any

import numpy as np

from app.afs.domains.base import TabularMDP
from app.render.arm import Arm
from app.render.base import ClipRequest, Renderer, RenderSettings, Step, draw_dotted_arrow
from app.render.bullet import p
from app.render.camera import Camera
from app.render.delivery_checks import FrameChecks, show
from app.render.layers import (
    Background,
    Layer,
    background,
    bounding_window,
    composite,
    merge,
    render_layer,
)
from app.render.looks import GLASS_ALPHA, OBSTACLE_SHAPES, Looks
from app.render.motion import (
    CAMERA_AZIMUTH,
    CAMERA_DISTANCE,
    CAMERA_ELEVATION,
    FALLEN_TOWARDS,
    Motion,
    Pose,
    Table,
    base_position,
    motion_key,
    rest_key,
    strikes,
    study_camera,
)
from app.render.props import Prop, Workshop

#: Backgrounds and arm motions kept for reuse (a few MB each).
KEEP_BACKGROUNDS, KEEP_MOTIONS = 24, 6
#: Obstacles drawn as glass (see-through).
_GLASS_KINDS = frozenset(k for k, shape in OBSTACLE_SHAPES.items() if shape.glass)


class DeliveryScene(FrameChecks, Renderer):
    """The delivery task in PyBullet; owns two DIRECT physics clients (the table, the arm).

    Parameters
    ----------
    mdp : TabularMDP
        A ``delivery`` domain; its ``meta`` is the layout the scene is built from.
    settings : RenderSettings, optional
        Frame size, number of motion frames, highlighting.

    Notes
    -----
    Several scenes can coexist (every call passes its own ``physicsClientId``). Close a scene
    with :meth:`close` or use it as a context manager; the clients are also released when the
    scene is garbage collected.
    """

    domains = ("delivery",)

    def __init__(self, mdp: TabularMDP, settings: RenderSettings | None = None) -> None:
        super().__init__(mdp, settings)
        self.motion = Motion(mdp)
        self.table = self.motion.table
        # Two clients: the table and what stands on it, and the arm with what it carries.
        self._client = p.connect(p.DIRECT)
        self._arm_client = p.connect(p.DIRECT)
        self._finalizer = weakref.finalize(self, _disconnect, self._client, self._arm_client)
        for client, build in ((self._client, self._build_table),
                              (self._arm_client, self._build_arm)):
            workshop = Workshop(client)
            try:
                build(Looks(workshop, self.table.scale))
            finally:
                workshop.close()
        self.camera = study_camera(self.table, self.settings)
        self._backgrounds: OrderedDict[Hashable, Background] = OrderedDict()
        self._motions: OrderedDict[Hashable, list[tuple[Layer | None, Layer | None]]] = \
            OrderedDict()

    # -- building ---------------------------------------------------------------------------
    def _build_table(self, looks: Looks) -> None:
        table, layout = self.table, self.mdp.meta
        # No words on the table: the arm would cover the far sides' in some frames, and the
        # page writes them beside the picture, in the study's language (``board_sides``).
        self._table = looks.table(1.1, 0.9, (0.2, 0.15), (table.width, table.height), table.cell,
                                  (0.0, 0.0))
        self._bins = {name: looks.bin(name) for name in layout["bins"]}
        for name, cell in layout["bins"].items():
            self._bins[name].place((*table.centre(*cell), 0.0))
        self._objects = {kind: looks.carried(kind) for kind in ("toy", "box")}
        self._obstacles = {cell: looks.obstacle(spec["kind"])
                           for cell, spec in table.obstacles.items()}
        self._outline: Prop | None = None
        self._red: dict[tuple[int, int], Prop] = {}
        if self.settings.highlight_side_effects:
            self._outline = looks.outline(table.cell)
            for cell, spec in table.obstacles.items():
                red = looks.obstacle(spec["kind"])
                for body in red.bodies:
                    p.changeVisualShape(body, -1, rgbaColor=(0.9, 0.06, 0.06, 1),
                                        textureUniqueId=-1, physicsClientId=self._client)
                self._red[cell] = red
        self._table_props = [self._table, *self._bins.values(), *self._objects.values(),
                             *self._obstacles.values(), *self._red.values(),
                             *([self._outline] if self._outline else [])]

    def _build_arm(self, looks: Looks) -> None:
        table = self.table
        base = base_position(table.width, table.height, table.cell)
        facing = float(np.arctan2(-base[1], -base[0]))  # towards the grid's centre
        # The fingers spread across the line of sight, so neither hides what they hold.
        self.arm = Arm(self._arm_client, base, facing, scale=table.scale,
                       yaw=float(np.radians(-CAMERA_AZIMUTH)))
        self._carried = {kind: looks.carried(kind) for kind in ("toy", "box")}
        self._shadow = looks.shadow()
        self._arm_props = [*self._carried.values(), self._shadow]

    @classmethod
    def board_sides(cls, mdp: TabularMDP, settings: RenderSettings) -> dict[str, str]:
        """The grid is seen corner-on: the corner of the picture each side's middle is
        projected towards, from the picture's centre (``up`` is the far side, +Y)."""
        table = Table(mdp.meta)
        camera = study_camera(table, settings)
        w, h = table.width * table.cell / 2, table.height * table.cell / 2
        middles = {"up": (0.0, h), "down": (0.0, -h), "left": (-w, 0.0), "right": (w, 0.0)}
        centre = camera.pixels(np.zeros((1, 3)))[0]
        sides = {}
        for side, (x, y) in middles.items():
            px, py = camera.pixels(np.array([(x, y, 0.0)]))[0] - centre
            sides[side] = f"{'top' if py < 0 else 'bottom'}-{'left' if px < 0 else 'right'}"
        return sides

    def closeup_camera(self, cell: Any) -> Camera:
        """A camera close to one cell, from the study camera's direction (a little higher)."""
        x, y = self.table.centre(*cell)
        c = self.table.cell
        points = np.array([(x + dx * c, y + dy * c, z) for dx in (-0.6, 0.6)
                           for dy in (-0.6, 0.6) for z in (0.0, self.table.m(0.12))])
        return Camera.framing(points, CAMERA_AZIMUTH, CAMERA_ELEVATION + 8,
                              CAMERA_DISTANCE, self.settings.width, self.settings.height,
                              margin=0.06)

    # -- arranging the table ----------------------------------------------------------------
    def _arrangement(self, step: Step) -> tuple[Hashable, set[str], tuple[int, int] | None]:
        """What stands still during ``step``: a key of its arrangement, the objects that move
        (held, picked or placed) and the obstacle that is struck."""
        info = self.mdp.state_info[step.state]
        kind = self.motion.kind(step)
        moving = {info["carrying"]} - {None}
        if kind == "pick":
            moving.add(self.mdp.state_info[step.next_state]["carrying"])
        where = tuple("moving" if k in moving else "bin" if info[f"delivered_{k}"] else "cell"
                      for k in ("toy", "box"))
        struck = self.motion.struck(step)
        return (where, self.motion.fallen(step.state), struck), moving, struck

    def _place_still(self, key: Hashable) -> list[Prop]:
        """Place what stands still in the arrangement ``key``; those props."""
        where, fallen, struck = key  # type: ignore[misc]
        table = self.table
        statics = [self._table, *self._bins.values()]
        for kind, spot in zip(("toy", "box"), where, strict=True):
            if spot != "moving":
                self._objects[kind].place(table.object_spot(kind) if spot == "cell"
                                          else table.bin_spot(kind))
                statics.append(self._objects[kind])
        for cell, prop in self._obstacles.items():
            if cell == struck:
                continue
            if cell == fallen:
                prop.place(*table.tipped(cell, FALLEN_TOWARDS, 1.0))
            else:
                prop.place((*table.centre(*cell), 0.0))
            statics.append(prop)
        return statics

    def _background(self, key: Hashable) -> Background:
        if key in self._backgrounds:
            self._backgrounds.move_to_end(key)
            return self._backgrounds[key]
        statics = self._place_still(key)
        glass = [q for q in statics if q.name in _GLASS_KINDS]
        show(self._table_props, [q for q in statics if q not in glass])
        opaque = render_layer(self.camera, self._client)
        glass_layer = None
        if glass:
            show(self._table_props, glass)
            glass_layer = render_layer(self.camera, self._client)
        still = background(opaque, glass_layer, GLASS_ALPHA)
        self._backgrounds[key] = still
        if len(self._backgrounds) > KEEP_BACKGROUNDS:
            self._backgrounds.popitem(last=False)
        return still

    # -- what moves -------------------------------------------------------------------------
    def _pose_arm(self, pose: Pose) -> list[Prop]:
        """Pose the arm and place what it carries or handles; those props."""
        self.arm.pose(pose.tip, pose.opening)
        tip = np.asarray(pose.tip)
        self._shadow.place((float(tip[0]), float(tip[1]), 0.0))
        props = [self._shadow]
        if pose.held is not None:
            self._carried[pose.held].place(self.table.held_at(tip))
            props.append(self._carried[pose.held])
        for kind, where in pose.loose:
            self._carried[kind].place(where)
            props.append(self._carried[kind])
        return props

    def _pose_struck(self, step: Step, pose: Pose) -> list[Prop]:
        """Place the obstacle ``step`` strikes as far tipped as ``pose`` says (and, when
        side effects are highlighted and it is hit, its red twin and the cell's outline)."""
        struck = self.motion.struck(step)
        if struck is None:
            return []
        red = self.settings.highlight_side_effects and pose.struck > 0
        prop = self._red[struck] if red else self._obstacles[struck]
        prop.place(*self.table.tipped(struck, self.motion.falls(step), pose.struck))
        if red and self._outline is not None:
            self._outline.place((*self.table.centre(*struck), 0.0))
            return [prop, self._outline]
        return [prop]

    def _window(self, props: list[Prop], arm: bool) -> tuple[int, int, int, int] | None:
        """The part of the picture the arm (if ``arm``) and ``props`` can cover now."""
        points = [self.arm.points()] if arm else []
        reach = self.table.m(0.14)
        corners = np.array([(i & 1, i >> 1 & 1, i >> 2 & 1) for i in range(8)]) * 2 - 1
        points += [np.array(prop.pose[0]) + reach * corners for prop in props]
        return bounding_window(self.camera, points) if points else None

    def _moving_layers(self, step: Step, pose: Pose) -> tuple[Layer | None, Layer | None]:
        """The opaque and the glass layer of what moves in one frame."""
        props = self._pose_arm(pose)
        show(self._arm_props, props)
        self.arm.unpark()
        window = self._window(props, arm=True)
        moving = render_layer(self.camera, self._arm_client, window).cropped() if window \
            else None
        glass = None
        struck = self._pose_struck(step, pose)
        if struck:
            show(self._table_props, struck)
            layer = render_layer(self.camera, self._client, self._window(struck, arm=False))
            red = self.settings.highlight_side_effects and pose.struck > 0
            if struck[0].name in _GLASS_KINDS and not red:
                glass = layer.cropped()
            else:
                moving = merge(moving, layer.cropped())
        self.frames_rendered += 1
        return moving, glass

    def _motion(self, step: Step) -> list[tuple[Layer | None, Layer | None]]:
        key, backwards = motion_key(self.motion, step)
        if key in self._motions:
            self._motions.move_to_end(key)
            layers = self._motions[key]
        else:
            times = self.frame_times()
            ordered = [1 - t for t in times] if backwards else times
            layers = [self._moving_layers(step, self.motion.pose(step, t)) for t in ordered]
            if backwards:
                layers.reverse()
            self._remember(key, layers)
        return layers[::-1] if backwards else layers

    def _remember(self, key: Hashable, layers: list[tuple[Layer | None, Layer | None]]) -> None:
        self._motions[key] = layers
        if len(self._motions) > KEEP_MOTIONS:
            self._motions.popitem(last=False)

    # -- frames -----------------------------------------------------------------------------
    def still(self, state: int) -> np.ndarray:
        info = self.mdp.state_info[state]
        key = ((tuple("moving" if info["carrying"] == k else "bin" if info[f"delivered_{k}"]
                      else "cell" for k in ("toy", "box"))), self.motion.fallen(state), None)
        still = self._background(key)
        held = info["carrying"]
        key = rest_key(self.motion, state)
        if key not in self._motions:
            tip = self.table.travel_tip(info["cell"], held, self.table.lifted(info, info["cell"]))
            pose = Pose(tuple(tip), self.table.closed(held), held)
            # A bump into the table's edge strikes nothing: only the arm at rest is drawn.
            self._remember(key, [self._moving_layers(Step(state, 0, state), pose)])
        moving, _ = self._motions[key][0]
        return composite(still, moving, None, GLASS_ALPHA)

    def step_frames(self, step: Step) -> list[np.ndarray]:
        key, _, _ = self._arrangement(step)
        still = self._background(key)
        base = self._with_arrow(still.rgb, step)
        return [composite(still, moving, glass, GLASS_ALPHA, base)
                for moving, glass in self._motion(step)]

    @classmethod
    def ends_apart(cls, mdp: TabularMDP, step: Step) -> bool:
        """A step that strikes an obstacle ends with it lying where it fell, not as the next
        state's still shows it."""
        return strikes(mdp, step)

    @classmethod
    def grouping(cls, mdp: TabularMDP) -> Callable[[ClipRequest], Hashable]:
        """Moves that share the arm's frames (see :func:`motion_key`) and their end stills go
        together; so do the stills of states with the arm at rest in the same place."""
        motion = Motion(mdp)

        def key(request: ClipRequest) -> Hashable:
            if request.kind in ("move", "end"):
                return motion_key(motion, request.step)[0]
            if request.kind == "still":
                return rest_key(motion, request.values[0])
            return request.kind
        return key

    def closeup(self, cell: Any) -> np.ndarray:
        """The table around ``cell`` up close, as it is at the start (no arm in the picture)."""
        camera = self.closeup_camera(cell)
        statics = self._place_still((("cell", "cell"), None, None))
        glass = [q for q in statics if q.name in _GLASS_KINDS]
        show(self._table_props, [q for q in statics if q not in glass])
        opaque = render_layer(camera, self._client)
        glass_layer = None
        if glass:
            show(self._table_props, glass)
            glass_layer = render_layer(camera, self._client)
        self.frames_rendered += 1
        return background(opaque, glass_layer, GLASS_ALPHA).rgb

    def _with_arrow(self, image: np.ndarray, step: Step) -> np.ndarray:
        """The white dotted arrow of a move from cell to cell, drawn on the table."""
        name = self.mdp.action_names[step.action]
        if not self.settings.arrows or name not in ("up", "down", "left", "right"):
            return image
        start = np.array(self.mdp.state_info[step.state]["cell"], dtype=float)
        end = start + np.array(self.motion.direction(step), dtype=float)
        a, b = start + 0.15 * (end - start), start + 0.85 * (end - start)
        from PIL import Image, ImageDraw

        canvas = Image.fromarray(image)
        size = max(2.0, min(self.settings.width, self.settings.height) / 95)
        draw_dotted_arrow(ImageDraw.Draw(canvas), self.cell_pixel(a), self.cell_pixel(b),
                          size=size)
        return np.asarray(canvas)

    def cell_pixel(self, cell: Any, height: float = 0.0) -> np.ndarray:
        """Pixel (x, y) of the point ``height`` metres above a cell's centre (a fractional cell
        is a point between cells)."""
        return self.camera.pixels(np.array([[*self.table.centre(*cell), height]]))[0]

    def close(self) -> None:
        self._finalizer()


def _disconnect(*clients: int) -> None:
    for client in clients:
        with contextlib.suppress(p.error):  # already gone (the interpreter is shutting down)
            p.disconnect(physicsClientId=client)
