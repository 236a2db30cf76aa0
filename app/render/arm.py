"""The delivery task as a PyBullet scene: a 7-DoF arm on a table, rendered headless.

Everything is built from the domain's layout (``mdp.meta``, the validated delivery YAML): the
grid is taped on the table, the orange plush toy and the white box stand in their cells, the
white bin and the wicker bin in theirs, and each obstacle looks like its kind (glass vase and
bowl are fragile, cardboard box and block are not). A new layout renders without code changes;
the cell size shrinks for layouts larger than the default so the arm still reaches every cell.

The arm is the KUKA LBR iiwa shipped in ``pybullet_data`` (7-DoF, recoloured in greys, with a
two-finger gripper drawn here). The scene is kinematic: joint angles come from inverse kinematics
of end-effector targets and are set directly; nothing is simulated, so frames are a deterministic
function of the step. The empty gripper travels above every obstacle; an object in the gripper
hangs low enough to strike any obstacle in the cell it enters, which is the domain's collision
(the NSE depends on what is carried and on the obstacle's fragility, as in the study). A strike
tips the obstacle over, turns it red and outlines its cell in red.
"""

from __future__ import annotations

import contextlib
import math
import tempfile
import weakref
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as p
import pybullet_data
from PIL import Image, ImageDraw

from app.afs.domains.base import TabularMDP
from app.render.base import Renderer, RenderSettings, Step, draw_dotted_arrow, smoothstep

ARM_URDF = "kuka_iiwa/model.urdf"
TOY_MESH = "teddy2_VHACD_CHs.obj"
IK_ROUNDS = 12
EE_LINK = 6  # lbr_iiwa_link_7, the flange
N_JOINTS = 7
#: Joint angles the inverse kinematics starts from (elbow up, wrist down).
REST_POSE = (0.0, 0.55, 0.0, -1.45, 0.0, 1.15, 0.0)
DOWN = p.getQuaternionFromEuler((0.0, math.pi, 0.0))  # the gripper points at the table

BASE_CELL = 0.1  # metres per cell in the default layout; sizes below are at this scale
MAX_GRID = 0.6   # the grid's longer side never exceeds this (metres)
REACH = 0.76     # the farthest cell centre from the arm's base (metres; the iiwa reaches 0.8)
BASE_BEHIND = 0.2  # the arm's base stands this far behind the far edge of the grid (metres)

# Heights of the fingertips (metres, at BASE_CELL) and of the things on the table.
EMPTY_TIP = 0.145  # travelling empty: clear of the tallest obstacle
CARRY_TIP = 0.065  # travelling with an object: the object's bottom is below every obstacle's top
GRASP_ABOVE_TIP = 0.015  # a held object's centre sits this far above the fingertips
GRIPPER_LENGTH = 0.196  # flange to fingertips
FINGER_OPEN = 0.085
OBJECT_SIZE = {"toy": 0.056, "box": 0.046}  # height (the box is a cube)
BIN_SIZE, BIN_WALL, BIN_FLOOR = 0.085, 0.04, 0.006
TIP_ANGLE = math.radians(78)  # how far a struck obstacle tips over

TABLE_HALF, TABLE_SHIFT, TABLE_TEXTURE = 1.2, 0.35, 1024  # metres, metres, pixels
CAMERA_BACK, CAMERA_UP, CAMERA_AIM, CAMERA_FOV = 0.62, 0.7, 0.03, 40.0

RGBA = {
    "table": (0.80, 0.68, 0.52, 1.0), "tape": (0.18, 0.22, 0.30, 1.0),
    "shadow": (0.66, 0.55, 0.41, 1.0), "toy": (1.0, 0.50, 0.08, 1.0),
    "box": (0.97, 0.97, 0.95, 1.0), "white_bin": (0.96, 0.96, 0.96, 1.0),
    "wicker_bin": (0.60, 0.42, 0.22, 1.0), "glass": (0.62, 0.84, 0.98, 1.0),
    "glass_rim": (0.86, 0.95, 1.0, 1.0), "bowl": (0.93, 0.90, 0.82, 1.0),
    "bowl_inner": (0.55, 0.66, 0.80, 1.0), "cardboard": (0.70, 0.50, 0.28, 1.0),
    "cardboard_tape": (0.85, 0.70, 0.45, 1.0), "block": (0.52, 0.53, 0.55, 1.0),
    "hit": (0.90, 0.06, 0.06, 1.0), "arm_light": (0.78, 0.79, 0.81, 1.0),
    "arm_dark": (0.22, 0.23, 0.25, 1.0), "gripper": (0.16, 0.16, 0.18, 1.0),
}
#: Bins are named in the layout; these names get their own look, any other a neutral one.
BIN_LOOKS = {"white": "white_bin", "wicker": "wicker_bin"}


class _Thing:
    """Shapes that move together, drawn as one body (TinyRenderer's cost grows with the number
    of bodies more than with their shapes). A thing that can be struck also gets an all-red
    twin, kept out of sight until :meth:`paint` swaps the two (PyBullet recolours a body only
    as a whole). Sizes and offsets are in metres at :data:`BASE_CELL`; ``scale`` converts them.
    """

    def __init__(self, client: int, scale: float) -> None:
        self.client, self.scale = client, scale
        self.specs: list[dict[str, Any]] = []
        self.body = self.red_body = -1
        self.red = False
        self.pose: tuple[Any, Any] = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))

    def box(self, half: Any, at: Any, colour: str) -> _Thing:
        """Add a box of half extents ``half`` centred at ``at``."""
        return self._add(p.GEOM_BOX, at, colour, halfExtents=[h * self.scale for h in half])

    def cylinder(self, radius: float, length: float, at: Any, colour: str) -> _Thing:
        """Add an upright cylinder centred at ``at``."""
        return self._add(p.GEOM_CYLINDER, at, colour, radius=radius * self.scale,
                         length=length * self.scale)

    def mesh(self, file_name: str, scale: float, at: Any, colour: str) -> _Thing:
        """Add a mesh scaled by ``scale`` with its origin at ``at`` (both already in metres)."""
        return self._add(p.GEOM_MESH, [a / self.scale for a in at], colour,
                         fileName=file_name, meshScale=[scale] * 3)

    def _add(self, shape: int, at: Any, colour: str, **size: Any) -> _Thing:
        self.specs.append({"shapeType": shape, "at": [a * self.scale for a in at],
                           "rgba": RGBA[colour], **size})
        return self

    def build(self, strikable: bool = False) -> _Thing:
        self.body = self._body(red=False)
        if strikable:
            self.red_body = self._body(red=True)
            _hide(self.client, self.red_body)
        return self

    def _body(self, red: bool) -> int:
        defaults = {"halfExtents": [0, 0, 0], "radius": 0.0, "length": 0.0, "fileName": "",
                    "meshScale": [1, 1, 1]}
        columns = {"shapeTypes": "shapeType", "halfExtents": "halfExtents", "radii": "radius",
                   "lengths": "length", "fileNames": "fileName", "meshScales": "meshScale",
                   "visualFramePositions": "at"}
        specs = [{**defaults, **spec} for spec in self.specs]
        arrays = {name: [spec[key] for spec in specs] for name, key in columns.items()}
        arrays["rgbaColors"] = [RGBA["hit"] if red else spec["rgba"] for spec in specs]
        shape = p.createVisualShapeArray(physicsClientId=self.client, **arrays)
        return p.createMultiBody(baseMass=0, baseVisualShapeIndex=shape,
                                 physicsClientId=self.client)

    def place(self, position: Any, orientation: Any = (0.0, 0.0, 0.0, 1.0)) -> None:
        self.pose = (tuple(position), tuple(orientation))
        body = self.red_body if self.red else self.body
        p.resetBasePositionAndOrientation(body, *self.pose, physicsClientId=self.client)

    def paint(self, red: bool) -> None:
        """Show the red twin (``red``) or the thing in its own colours."""
        if red == self.red:
            return
        _hide(self.client, self.red_body if self.red else self.body)
        self.red = red
        self.place(*self.pose)


def _hide(client: int, body: int) -> None:
    p.resetBasePositionAndOrientation(body, (0.0, 0.0, -5.0), (0.0, 0.0, 0.0, 1.0),
                                      physicsClientId=client)


class DeliveryScene(Renderer):
    """The delivery task in PyBullet; owns one DIRECT physics client.

    Parameters
    ----------
    mdp : TabularMDP
        A ``delivery`` domain; its ``meta`` is the layout the scene is built from.
    settings : RenderSettings, optional
        Frame size, number of motion frames, shadows.

    Notes
    -----
    Several scenes can coexist (each passes its own ``physicsClientId`` to every call). Close a
    scene with :meth:`close` or use it as a context manager; the client is also released when
    the scene is garbage collected.
    """

    domains = ("delivery",)

    def __init__(self, mdp: TabularMDP, settings: RenderSettings | None = None) -> None:
        super().__init__(mdp, settings)
        layout = mdp.meta
        self._width, self._height = int(layout["width"]), int(layout["height"])
        self._cell = cell_size(self._width, self._height)
        self._scale = self._cell / BASE_CELL  # of everything but the arm
        self._client = p.connect(p.DIRECT)
        self._finalizer = weakref.finalize(self, _disconnect, self._client)
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=self._client)
        self._obstacles: dict[tuple[int, int], tuple[dict[str, Any], _Thing]] = {}
        self._objects: dict[str, _Thing] = {}
        self._build(layout)
        self._camera()
        self._bodies = frozenset(p.getBodyUniqueId(i, physicsClientId=self._client)
                                 for i in range(p.getNumBodies(physicsClientId=self._client)))

    # -- building ---------------------------------------------------------------------------
    def _m(self, metres: float) -> float:
        """A size given at the default cell size, scaled to this layout's cells."""
        return metres * self._scale

    def cell_centre(self, x: float, y: float) -> np.ndarray:
        """World (X, Y) of cell (x, y); y = 0 is the far row, as in the layout file."""
        return np.array([(x - (self._width - 1) / 2) * self._cell,
                         ((self._height - 1) / 2 - y) * self._cell])

    def _thing(self) -> _Thing:
        return _Thing(self._client, self._scale)

    def _build(self, layout: dict[str, Any]) -> None:
        c = BASE_CELL  # sizes below are at the default cell size; _Thing scales them
        self._base_y = self._height * c / 2 * self._scale + BASE_BEHIND
        self._table()
        self._arm()
        for name, cell in layout["bins"].items():
            self._bin(name).place((*self.cell_centre(*cell), 0.0))
        for kind in ("toy", "box"):
            self._objects[kind] = self._object(kind)
        for spec in layout["obstacles"]:
            self._obstacles[tuple(spec["cell"])] = (spec, self._obstacle(spec["kind"]))
        # Red outline of a struck cell, out of sight until a collision.
        self._outline = self._thing()
        w = 0.006
        for dx, dy, hx, hy in ((0.5, 0, w, c / 2 + w), (-0.5, 0, w, c / 2 + w),
                               (0, 0.5, c / 2 + w, w), (0, -0.5, c / 2 + w, w)):
            self._outline.box((hx, hy, 0.002), (dx * c, dy * c, 0), "hit")
        self._outline.build()
        _hide(self._client, self._outline.body)

    def _table(self) -> None:
        """The table top (z = 0): one textured square with the cells taped on it, wide enough
        to fill the camera's view (a single large surface is the cheapest thing to draw)."""
        half, pixels = TABLE_HALF, TABLE_TEXTURE
        image = Image.new("RGB", (pixels, pixels), _rgb255(RGBA["table"]))
        draw = ImageDraw.Draw(image)
        per_metre = pixels / (2 * half)
        tape = max(2, round(0.008 * self._scale * per_metre))

        def pixel(x: float, y: float) -> tuple[float, float]:  # image row 0 is the far edge
            return (x + half) * per_metre, (half - y) * per_metre

        (left, top), (right, bottom) = pixel(*self._corner(0, 0)), pixel(*self._corner(1, 1))
        for i in range(self._width + 1):
            x = left + (right - left) * i / self._width
            draw.rectangle((x - tape / 2, top - tape / 2, x + tape / 2, bottom + tape / 2),
                           fill=_rgb255(RGBA["tape"]))
        for j in range(self._height + 1):
            y = top + (bottom - top) * j / self._height
            draw.rectangle((left - tape / 2, y - tape / 2, right + tape / 2, y + tape / 2),
                           fill=_rgb255(RGBA["tape"]))
        obj = (f"v {-half} {-half} 0\nv {half} {-half} 0\nv {half} {half} 0\nv {-half} {half} 0\n"
               "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"
               "f 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n")
        with tempfile.TemporaryDirectory(prefix="afs-render-") as folder:
            image.save(Path(folder) / "table.png")
            (Path(folder) / "table.obj").write_text(obj)
            texture = p.loadTexture(str(Path(folder) / "table.png"),
                                    physicsClientId=self._client)
            shape = p.createVisualShape(p.GEOM_MESH, fileName=str(Path(folder) / "table.obj"),
                                        physicsClientId=self._client)
        body = p.createMultiBody(baseMass=0, baseVisualShapeIndex=shape,
                                 basePosition=(0.0, TABLE_SHIFT, 0.0),
                                 physicsClientId=self._client)
        p.changeVisualShape(body, -1, textureUniqueId=texture, rgbaColor=(1, 1, 1, 1),
                            physicsClientId=self._client)

    def _corner(self, right: int, front: int) -> tuple[float, float]:
        """World (X, Y) of a corner of the grid, relative to the table's centre."""
        x = (right - 0.5) * self._width * self._cell
        y = (0.5 - front) * self._height * self._cell - TABLE_SHIFT
        return x, y

    def _arm(self) -> None:
        client = self._client
        self._robot = p.loadURDF(
            ARM_URDF, basePosition=(0.0, self._base_y, 0.0),
            baseOrientation=p.getQuaternionFromEuler((0.0, 0.0, -math.pi / 2)),
            useFixedBase=True, physicsClientId=client)
        for link in range(-1, N_JOINTS):
            colour = "arm_dark" if link in (-1, 1, 3, 5) else "arm_light"
            p.changeVisualShape(self._robot, link, rgbaColor=RGBA[colour],
                                physicsClientId=client)
        # The gripper, in the flange's frame (its z axis points along the tool, down at the
        # table). A slim wrist extension keeps the arm's bulky wrist high above the cell it
        # works in, so a camera in front of the table sees the gripper and what it carries.
        self._palm = self._thing()
        self._palm.cylinder(0.03, 0.03, (0, 0, 0.015), "gripper")
        self._palm.cylinder(0.014, 0.09, (0, 0, 0.075), "arm_light")
        self._palm.box((0.05, 0.016, 0.012), (0, 0, 0.132), "gripper").build()
        self._fingers = [self._thing().box((0.007, 0.013, 0.026), (0, 0, 0), "arm_light").build()
                         for _ in range(2)]
        self._finger_z = self._m(GRIPPER_LENGTH - 0.026)
        # Without cast shadows, a soft dark spot under the gripper tells its height and cell.
        self._blob = self._thing().cylinder(0.026, 0.001, (0, 0, 0.0005), "shadow").build()

    def _bin(self, name: str) -> _Thing:
        look = BIN_LOOKS.get(name, "white_bin")
        thing = self._thing()
        half, wall, t = BIN_SIZE / 2, BIN_WALL, 0.005
        walls = ((1, 0, t, half), (-1, 0, t, half), (0, 1, half, t), (0, -1, half, t))
        thing.box((half, half, BIN_FLOOR / 2), (0, 0, BIN_FLOOR / 2), look)
        for dx, dy, hx, hy in walls:
            thing.box((hx, hy, wall / 2), (dx * (half - t), dy * (half - t), wall / 2), look)
        if look == "wicker_bin":  # a woven look: lighter bands around the walls
            for k in (0.3, 0.7):
                for dx, dy, hx, hy in walls:
                    thing.box((hx + 0.001, hy + 0.001, wall * 0.09),
                              (dx * (half - t), dy * (half - t), wall * k), "cardboard_tape")
        return thing.build()

    def _object(self, kind: str) -> _Thing:
        """The toy or the box, with its frame at its centre."""
        size = OBJECT_SIZE[kind]
        if kind == "box":
            return self._thing().box((size / 2,) * 3, (0, 0, 0), "box").build()
        # The plush toy: the teddy mesh of pybullet_data, scaled to its height and centred.
        vertices = _mesh_vertices(Path(pybullet_data.getDataPath()) / TOY_MESH)
        low, high = vertices.min(axis=0), vertices.max(axis=0)
        scale = self._m(size) / (high[2] - low[2])
        centre = tuple(-(low + high) / 2 * scale)
        return self._thing().mesh(TOY_MESH, scale, centre, "toy").build()

    def _obstacle(self, kind: str) -> _Thing:
        """An obstacle whose frame is the centre of its footprint on the table."""
        thing = self._thing()
        if kind == "glass_vase":
            r, h = 0.026, 0.08
            thing.cylinder(r, h, (0, 0, h / 2), "glass")
            thing.cylinder(r * 0.6, 0.03, (0, 0, h + 0.015), "glass")
            thing.cylinder(r * 0.75, 0.006, (0, 0, 0.112), "glass_rim")
        elif kind == "bowl":
            r, h = 0.036, 0.058
            thing.cylinder(r * 0.7, h * 0.4, (0, 0, h * 0.2), "bowl")
            thing.cylinder(r, h * 0.6, (0, 0, h * 0.7), "bowl")
            thing.cylinder(r * 0.82, 0.004, (0, 0, h + 0.002), "bowl_inner")
        elif kind == "cardboard_box":
            half = (0.034, 0.03, 0.0375)
            thing.box(half, (0, 0, half[2]), "cardboard")
            thing.box((half[0] + 0.001, 0.008, 0.002), (0, 0, 2 * half[2]), "cardboard_tape")
        elif kind == "block":
            thing.box((0.0325,) * 3, (0, 0, 0.0325), "block")
        else:
            raise ValueError(f"no look for obstacle kind {kind!r}")
        return thing.build(strikable=True)

    def _camera(self) -> None:
        # In front of the grid and above it, as a participant standing at the table sees it.
        span = max(self._width, self._height) * self._cell / MAX_GRID
        eye = (0.0, -CAMERA_BACK * span, CAMERA_UP * span)
        target = (0.0, CAMERA_AIM * span, 0.0)
        aspect = self.settings.width / self.settings.height
        self._view = p.computeViewMatrix(eye, target, (0, 0, 1), physicsClientId=self._client)
        self._proj = p.computeProjectionMatrixFOV(CAMERA_FOV, aspect, 0.05, 6.0,
                                                  physicsClientId=self._client)
        view = np.array(self._view).reshape(4, 4).T  # PyBullet matrices are column-major
        proj = np.array(self._proj).reshape(4, 4).T
        self._world_to_clip = proj @ view

    # -- posing -----------------------------------------------------------------------------
    def _pose_arm(self, tip: np.ndarray, opening: float) -> None:
        """Put the fingertips' midpoint at ``tip`` (world), gripper pointing down."""
        client, robot = self._client, self._robot
        flange = (float(tip[0]), float(tip[1]), float(tip[2]) + self._m(GRIPPER_LENGTH))
        # Always solve from the rest pose: the joints are a function of the target alone.
        for j in range(N_JOINTS):
            p.resetJointState(robot, j, REST_POSE[j], physicsClientId=client)
        # One call can stop short; a few more, each from the last answer, converge everywhere
        # on the table. (PyBullet's null-space variant, with joint limits and rest poses, fails
        # to reach the cells near the base, so it is not used.)
        for _ in range(IK_ROUNDS):
            joints = p.calculateInverseKinematics(
                robot, EE_LINK, flange, DOWN, maxNumIterations=100, residualThreshold=1e-6,
                physicsClientId=client)
            for j in range(N_JOINTS):
                p.resetJointState(robot, j, joints[j], physicsClientId=client)
            state = p.getLinkState(robot, EE_LINK, computeForwardKinematics=True,
                                   physicsClientId=client)
            pos, orn = state[4], state[5]
            if np.linalg.norm(np.subtract(pos, flange)) < 2e-4:
                break
        self._palm.place(pos, orn)
        for sign, finger in zip((1, -1), self._fingers, strict=True):
            local = (sign * (opening / 2 + self._m(0.007)), 0.0, self._finger_z)
            finger_pos, _ = p.multiplyTransforms(pos, orn, local, (0, 0, 0, 1))
            finger.place(finger_pos, orn)
        self._ik_error = float(np.linalg.norm(np.subtract(pos, flange)))
        if self.settings.shadows:
            _hide(self._client, self._blob.body)
        else:
            self._blob.place((float(tip[0]), float(tip[1]), 0.0))

    def _rest_z(self, kind: str) -> float:
        return self._m(OBJECT_SIZE[kind]) / 2

    def _bin_spot(self, kind: str) -> np.ndarray:
        """Where a delivered object rests in its bin (side by side if two share a bin)."""
        layout = self.mdp.meta
        name = layout["objects"][kind]["bin"]
        sharing = sorted(k for k, o in layout["objects"].items() if o["bin"] == name)
        offset = 0.0 if len(sharing) == 1 else (sharing.index(kind) - 0.5) * self._m(0.04)
        x, y = self.cell_centre(*layout["bins"][name])
        return np.array([x + offset, y, self._m(BIN_FLOOR) + self._rest_z(kind)])

    def _held_at(self, tip: np.ndarray) -> np.ndarray:
        """Centre of an object held by fingertips at ``tip``."""
        return tip + np.array([0.0, 0.0, self._m(GRASP_ABOVE_TIP)])

    def _tip_for_held(self, centre_z: float) -> float:
        """Fingertip height that holds an object's centre at ``centre_z``."""
        return centre_z - self._m(GRASP_ABOVE_TIP)

    def _closed(self, kind: str | None) -> float:
        return self._m(FINGER_OPEN) if kind is None else self._m(OBJECT_SIZE[kind]) * 0.95

    def _set_objects(self, info: dict[str, Any], tip: np.ndarray,
                     held: str | None, overrides: dict[str, np.ndarray] | None = None) -> None:
        layout = self.mdp.meta
        for kind, thing in self._objects.items():
            if overrides and kind in overrides:
                where = overrides[kind]
            elif kind == held:
                where = self._held_at(tip)
            elif info[f"delivered_{kind}"]:
                where = self._bin_spot(kind)
            else:
                where = np.array([*self.cell_centre(*layout["objects"][kind]["cell"]),
                                  self._rest_z(kind)])
            thing.place(tuple(where))

    def _reset_obstacles(self) -> None:
        for spec, thing in self._obstacles.values():
            thing.place((*self.cell_centre(*spec["cell"]), 0.0))
            thing.paint(False)
        _hide(self._client, self._outline.body)

    def _travel_tip(self, cell: Any, carrying: str | None) -> np.ndarray:
        z = self._m(EMPTY_TIP if carrying is None else CARRY_TIP)
        return np.array([*self.cell_centre(*cell), z])

    # -- frames -----------------------------------------------------------------------------
    def still(self, state: int) -> np.ndarray:
        info = self.mdp.state_info[state]
        tip = self._travel_tip(info["cell"], info["carrying"])
        self._reset_obstacles()
        self._pose_arm(tip, self._closed(info["carrying"]))
        self._set_objects(info, tip, info["carrying"])
        return self._capture()[0].copy()

    def step_frames(self, step: Step) -> list[np.ndarray]:
        name = self.mdp.action_names[step.action]
        n = self.settings.move_frames
        times = [i / (n + 1) for i in range(n + 2)]
        if name in ("pick", "place"):
            pose, arrow = (self._pick_pose if name == "pick" else self._place_pose), None
        else:
            pose, arrow = self._move_pose, self._arrow(step)
        self._reset_obstacles()
        # Without cast shadows, what stands still in a step is drawn once and each frame draws
        # only what moves (arm, gripper, the objects it handles, a struck obstacle), put in
        # front of the still part by depth: the same pixels as drawing everything, 2-3 times
        # faster, since TinyRenderer's cost is mostly the pixels it covers.
        moving = self._moving_bodies(step)
        still = None
        if not self.settings.shadows:
            self._pose_frame(step, *pose(step, 0.0))
            still = self._capture(hide=moving)
        frames = []
        for t in times:
            self._pose_frame(step, *pose(step, t))
            if still is None:
                image = self._capture()[0]
            else:
                rgb, depth = self._capture(hide=self._bodies - moving)
                image = np.where((depth < still[1])[:, :, None], rgb, still[0])
            frames.append(self._overlay(image, arrow))
        self._reset_obstacles()
        return frames

    def _pose_frame(self, step: Step, tip: np.ndarray, opening: float, held: str | None,
                    overrides: dict[str, np.ndarray] | None = None) -> None:
        self._pose_arm(tip, opening)
        self._set_objects(self.mdp.state_info[step.state], tip, held, overrides)

    def _moving_bodies(self, step: Step) -> set[int]:
        """Bodies that may move during ``step``."""
        bodies = {self._robot, self._palm.body, self._blob.body,
                  *(finger.body for finger in self._fingers)}
        info, after = self.mdp.state_info[step.state], self.mdp.state_info[step.next_state]
        for kind in {info["carrying"], after["carrying"]} - {None}:
            bodies.add(self._objects[kind].body)
        struck = self._struck(step)
        if struck is not None:
            bodies |= {struck[1].body, struck[1].red_body, self._outline.body}
        return bodies

    def marks(self, step: Step) -> bool:
        """Whether the held object strikes an obstacle in this step."""
        return self._struck(step) is not None

    def _struck(self, step: Step) -> tuple[dict[str, Any], _Thing] | None:
        """The obstacle a move runs the held object into, if any."""
        info, after = self.mdp.state_info[step.state], self.mdp.state_info[step.next_state]
        if self.mdp.action_names[step.action] not in _MOVES or info["carrying"] is None:
            return None
        if after["cell"] == info["cell"]:  # into the table's edge
            return None
        return self._obstacles.get(tuple(after["cell"]))

    def _move_pose(self, step: Step, t: float) -> tuple:
        info = self.mdp.state_info[step.state]
        held = info["carrying"]
        start = np.array(info["cell"], dtype=float)
        direction = np.array(_MOVES[self.mdp.action_names[step.action]], dtype=float)
        target = np.array(self.mdp.state_info[step.next_state]["cell"], dtype=float)
        u = smoothstep(t)
        # Into the edge of the table: try, and come back.
        reach = 0.35 * math.sin(math.pi * u) if np.array_equal(target, start) else u
        tip = self._travel_tip(start + reach * direction, held)
        struck = self._struck(step)
        if struck is not None:
            self._strike(struck, direction, held, u)
        return tip, self._closed(held), held

    def _strike(self, hit: tuple[dict[str, Any], _Thing], direction: np.ndarray, held: str,
                u: float) -> None:
        """Tip the obstacle over once the held object reaches it (u: progress of the move)."""
        spec, thing = hit
        radius = self._m(0.035)
        contact = 1.0 - (self._m(OBJECT_SIZE[held]) / 2 + radius) / self._cell
        if u < contact:
            return
        progress = smoothstep((u - contact) / (1.0 - contact) * 1.6)
        world_dir = np.array([direction[0], -direction[1], 0.0])  # layout y grows towards us
        axis = np.cross((0.0, 0.0, 1.0), world_dir)
        orn = p.getQuaternionFromAxisAngle(axis.tolist(), TIP_ANGLE * progress)
        centre = np.array([*self.cell_centre(*spec["cell"]), 0.0])
        pivot = centre + radius * world_dir + self._m(0.02) * progress * world_dir
        offset, _ = p.multiplyTransforms((0, 0, 0), orn, tuple(-radius * world_dir),
                                         (0, 0, 0, 1))
        thing.place(tuple(pivot + np.array(offset)), orn)
        thing.paint(True)
        self._outline.place(tuple(centre + np.array([0.0, 0.0, 0.001])))

    def _pick_pose(self, step: Step, t: float) -> tuple:
        info = self.mdp.state_info[step.state]
        kind = self.mdp.state_info[step.next_state]["carrying"]
        top = self._travel_tip(info["cell"], None)
        grasp = top.copy()
        grasp[2] = self._tip_for_held(self._rest_z(kind))
        carry = self._travel_tip(info["cell"], kind)
        if t < 0.45:
            return _lerp(top, grasp, smoothstep(t / 0.45)), self._closed(None), None
        if t < 0.6:
            w = smoothstep((t - 0.45) / 0.15)
            return grasp, (1 - w) * self._closed(None) + w * self._closed(kind), None
        return _lerp(grasp, carry, smoothstep((t - 0.6) / 0.4)), self._closed(kind), kind

    def _place_pose(self, step: Step, t: float) -> tuple:
        info = self.mdp.state_info[step.state]
        kind = info["carrying"]
        carry = self._travel_tip(info["cell"], kind)
        spot = self._bin_spot(kind)
        low = carry.copy()
        low[2] = self._tip_for_held(spot[2] + self._m(0.018))
        top = self._travel_tip(info["cell"], None)
        if t < 0.4:
            return _lerp(carry, low, smoothstep(t / 0.4)), self._closed(kind), kind
        # Released: the object drops onto the bin's floor as the fingers open.
        w = smoothstep((t - 0.4) / 0.15)
        dropped = {kind: _lerp(self._held_at(low), spot, w)}
        if t < 0.55:
            opening = (1 - w) * self._closed(kind) + w * self._closed(None)
            return low, opening, None, dropped
        return _lerp(low, top, smoothstep((t - 0.55) / 0.45)), self._closed(None), None, dropped

    def _arrow(self, step: Step) -> tuple[np.ndarray, np.ndarray] | None:
        """Pixel end points of the white dotted arrow of a move, from cell to cell."""
        if not self.settings.arrows:
            return None
        name = self.mdp.action_names[step.action]
        start = np.array(self.mdp.state_info[step.state]["cell"], dtype=float)
        end = start + np.array(_MOVES[name], dtype=float)
        a, b = start + 0.12 * (end - start), start + 0.82 * (end - start)
        return self.cell_pixel(a), self.cell_pixel(b)

    def cell_pixel(self, cell: Any, height: float = 0.003) -> np.ndarray:
        """Pixel (x, y) in a frame of the point ``height`` metres above a cell's centre
        (a fractional cell is a point between cells)."""
        world = np.array([*self.cell_centre(*cell), height, 1.0])
        clip = self._world_to_clip @ world
        ndc = clip[:3] / clip[3]
        return np.array([(ndc[0] + 1) / 2 * self.settings.width,
                         (1 - ndc[1]) / 2 * self.settings.height])

    def _capture(self, hide: set[int] | frozenset[int] = frozenset()
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Render with the bodies ``hide`` out of sight: RGB (H, W, 3) and depth (H, W)."""
        client = self._client
        saved = [(b, *p.getBasePositionAndOrientation(b, physicsClientId=client)) for b in hide]
        for body in hide:
            p.resetBasePositionAndOrientation(body, (0.0, 0.0, -50.0), (0, 0, 0, 1),
                                              physicsClientId=client)
        width, height = self.settings.width, self.settings.height
        _, _, rgba, depth, _ = p.getCameraImage(
            width, height, self._view, self._proj, renderer=p.ER_TINY_RENDERER,
            shadow=int(self.settings.shadows), lightDirection=(0.45, -0.75, 1.3),
            lightAmbientCoeff=0.62, lightDiffuseCoeff=0.38, lightSpecularCoeff=0.04,
            flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=client)
        for body, pos, orn in saved:
            p.resetBasePositionAndOrientation(body, pos, orn, physicsClientId=client)
        self.frames_rendered += 1
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]
        return rgb, np.asarray(depth, dtype=np.float32).reshape(height, width)

    def _overlay(self, image: np.ndarray,
                 arrow: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray:
        if arrow is None:
            return np.ascontiguousarray(image)
        canvas = Image.fromarray(np.ascontiguousarray(image))
        size = max(2.0, min(self.settings.width, self.settings.height) / 90)
        draw_dotted_arrow(ImageDraw.Draw(canvas), *arrow, size=size)
        return np.asarray(canvas)

    @property
    def ik_error(self) -> float:
        """Distance (m) between the last end-effector target and where the arm put it."""
        return self._ik_error

    def close(self) -> None:
        self._finalizer()


def cell_size(width: int, height: int) -> float:
    """Metres per cell: :data:`BASE_CELL`, less for a layout so large that the grid would pass
    :data:`MAX_GRID` or its farthest cell would be out of the arm's :data:`REACH`."""
    # Farthest cell centre: dx = (W - 1) / 2 c, dy = BASE_BEHIND + (H - 1/2) c; solve
    # dx^2 + dy^2 = REACH^2 for c.
    a = ((width - 1) / 2) ** 2 + (height - 0.5) ** 2
    b = 2 * BASE_BEHIND * (height - 0.5)
    k = BASE_BEHIND ** 2 - REACH ** 2
    reachable = (-b + math.sqrt(b * b - 4 * a * k)) / (2 * a)
    return min(BASE_CELL, MAX_GRID / max(width, height), reachable)


_MOVES = {"up": (0, -1), "down": (0, 1), "left": (-1, 0), "right": (1, 0)}


def _lerp(a: np.ndarray, b: np.ndarray, w: float) -> np.ndarray:
    return (1 - w) * np.asarray(a, dtype=float) + w * np.asarray(b, dtype=float)


def _disconnect(client: int) -> None:
    with contextlib.suppress(p.error):  # already gone (the interpreter is shutting down)
        p.disconnect(physicsClientId=client)


def _rgb255(rgba: tuple[float, ...]) -> tuple[int, int, int]:
    return tuple(round(255 * v) for v in rgba[:3])  # type: ignore[return-value]


def _mesh_vertices(path: Path) -> np.ndarray:
    rows = [line.split()[1:4] for line in path.read_text().splitlines() if line.startswith("v ")]
    return np.array(rows, dtype=float)
