"""How the arm moves in each kind of step of the delivery task, as a function of time.

Pure geometry (no PyBullet): for a step and a time t in [0, 1], :meth:`Motion.pose` says where
the fingertips are, how wide the fingers open, what the gripper holds, where a released object
falls and how far a struck obstacle has tipped. Motions ease in and out, and a step's poses at
t and 1 - t are those of the reverse step (a move and its way back show the same arm), which
lets the renderer draw a pair of moves once.
"""

from __future__ import annotations

import math
from collections.abc import Hashable
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.afs.domains.base import TabularMDP
from app.render.base import RenderSettings, Step, smoothstep
from app.render.camera import Camera
from app.render.looks import BIN_FLOOR, OBJECT_HEIGHT, OBSTACLE_SHAPES

BASE_CELL = 0.1  # metres per cell in the default layout; heights below are at this scale
MAX_GRID = 0.6   # the grid's longer side never exceeds this (metres)
REACH = 0.78     # the farthest cell centre from the arm's base never exceeds this (metres)

# The camera looks from the front left (azimuth from straight in front, elevation above the
# table); the arm's base stands behind the grid's far right corner, on the camera's line of
# sight, so that whatever the arm holds up is seen diagonally behind the cell it works in.
CAMERA_AZIMUTH, CAMERA_ELEVATION, CAMERA_DISTANCE = 45.0, 44.0, 3.0
#: The direction an obstacle lies in when a state shows it already knocked over (layout dx, dy:
#: away from the camera, where it hides the least).
FALLEN_TOWARDS = (-1, 1)
BASE_BEYOND = 0.1  # metres from the grid's far right corner to the arm's base (each way, at most)

EMPTY_TIP = 0.13   # fingertips travelling empty: clear of the tallest obstacle
CARRY_TIP = 0.041  # carrying: the object's bottom is well below every obstacle's top
LIFT_TIP = 0.075   # carrying over a bin or a waiting object: clear of it
GRASP_ABOVE_TIP = 0.012  # a held object's centre sits this far above the fingertips
FINGER_OPEN = 0.064
BUMP = 0.35  # how far (cells) a move into the table's edge gets before it comes back

MOVES = {"up": (0, -1), "down": (0, 1), "left": (-1, 0), "right": (1, 0)}


@dataclass(frozen=True)
class Pose:
    """Where everything that moves is in one frame of a step.

    Attributes
    ----------
    tip : tuple of float
        World position of the fingertips' midpoint.
    opening : float
        Gap between the fingers (metres).
    held : str or None
        The object in the gripper.
    loose : tuple of (kind, position)
        Objects that move without being held: one waiting to be picked, one falling into its
        bin.
    struck : float
        How far the struck obstacle has tipped over, 0 (upright) to 1 (lying).
    """

    tip: tuple[float, float, float]
    opening: float
    held: str | None
    loose: tuple[tuple[str, tuple[float, float, float]], ...] = ()
    struck: float = 0.0


class Table:
    """The grid's geometry: metres per cell, cell centres, heights.

    Parameters
    ----------
    layout : dict
        A validated delivery layout (``mdp.meta``).
    """

    def __init__(self, layout: dict[str, Any]) -> None:
        self.layout = layout
        self.width, self.height = int(layout["width"]), int(layout["height"])
        self.cell = cell_size(self.width, self.height)
        self.scale = self.cell / BASE_CELL
        self.obstacles = {tuple(o["cell"]): o for o in layout["obstacles"]}

    def m(self, metres: float) -> float:
        """A size given at the default cell size, scaled to this layout's cells."""
        return metres * self.scale

    def centre(self, x: float, y: float) -> np.ndarray:
        """World (X, Y) of cell (x, y); y = 0 is the far row, as in the layout file."""
        return np.array([(x - (self.width - 1) / 2) * self.cell,
                         ((self.height - 1) / 2 - y) * self.cell])

    def corners(self, cell: Any) -> np.ndarray:
        """World corners of a cell on the table, shape (4, 3), in order around it."""
        x, y = self.centre(*cell)
        h = self.cell / 2
        return np.array([(x - h, y - h, 0.0), (x + h, y - h, 0.0), (x + h, y + h, 0.0),
                         (x - h, y + h, 0.0)])

    def travel_tip(self, cell: Any, carrying: str | None, lifted: bool = False) -> np.ndarray:
        """Fingertips above ``cell`` (possibly fractional) at the travelling height: high when
        empty, low when carrying, a little higher when carrying over a bin or an object."""
        z = EMPTY_TIP if carrying is None else LIFT_TIP if lifted else CARRY_TIP
        return np.array([*self.centre(*cell), self.m(z)])

    def lifted(self, state_info: dict[str, Any], cell: Any) -> bool:
        """Whether an object carried over ``cell`` is lifted over what stands there (a bin, or
        an object waiting to be picked): only obstacles are struck."""
        cell = list(cell)
        if cell in self.layout["bins"].values():
            return True
        return any(o["cell"] == cell and not state_info[f"delivered_{k}"]
                   and state_info["carrying"] != k for k, o in self.layout["objects"].items())

    def rest_z(self, kind: str) -> float:
        """Height of an object's centre standing on the table."""
        return self.m(OBJECT_HEIGHT[kind]) / 2

    def held_at(self, tip: np.ndarray) -> np.ndarray:
        """Centre of an object held by fingertips at ``tip``."""
        return np.asarray(tip, dtype=float) + np.array([0.0, 0.0, self.m(GRASP_ABOVE_TIP)])

    def closed(self, kind: str | None) -> float:
        """Finger gap: open when empty, a little less than the object's size when holding."""
        return self.m(FINGER_OPEN) if kind is None else self.m(OBJECT_HEIGHT[kind]) * 0.95

    def bin_spot(self, kind: str) -> np.ndarray:
        """Where a delivered object rests in its bin (side by side if two share a bin)."""
        name = self.layout["objects"][kind]["bin"]
        sharing = sorted(k for k, o in self.layout["objects"].items() if o["bin"] == name)
        offset = 0.0 if len(sharing) == 1 else (sharing.index(kind) - 0.5) * self.m(0.04)
        x, y = self.centre(*self.layout["bins"][name])
        return np.array([x + offset, y, self.m(BIN_FLOOR) + self.rest_z(kind)])

    def object_spot(self, kind: str) -> np.ndarray:
        """Where an object waits before it is picked."""
        return np.array([*self.centre(*self.layout["objects"][kind]["cell"]), self.rest_z(kind)])

    def tipped(self, cell: tuple[int, int], direction: tuple[float, float],
               amount: float) -> tuple[np.ndarray, np.ndarray]:
        """Position and orientation (quaternion) of the obstacle of ``cell`` tipped over by
        ``amount`` (0..1 of a quarter turn) towards ``direction`` (layout dx, dy), about the
        edge of its footprint on that side, pushed a little as it goes."""
        spec = self.obstacles[cell]
        shape = OBSTACLE_SHAPES[spec["kind"]]
        world = np.array([direction[0], -direction[1], 0.0], dtype=float)  # layout y: towards us
        world /= np.linalg.norm(world)
        # The footprint's extent towards ``direction``: a radius, or a box's half side(s).
        half = self.m(shape.half_x if shape.round
                      else abs(world[0]) * shape.half_x + abs(world[1]) * shape.half_y)
        angle = math.pi / 2 * amount
        axis = np.cross((0.0, 0.0, 1.0), world)
        quat = _axis_angle(axis, angle)
        centre = np.array([*self.centre(*cell), 0.0])
        pivot = centre + (half + self.m(0.02) * amount) * world
        offset = _rotate(quat, -half * world)
        return pivot + offset, quat


class Motion:
    """The poses of the steps of one delivery domain.

    Parameters
    ----------
    mdp : TabularMDP
        A ``delivery`` domain.
    """

    def __init__(self, mdp: TabularMDP) -> None:
        self.mdp = mdp
        self.table = Table(mdp.meta)

    def kind(self, step: Step) -> str:
        """``"move"``, ``"bump"`` (into the table's edge), ``"pick"`` or ``"place"``."""
        name = self.mdp.action_names[step.action]
        if name in ("pick", "place"):
            return name
        same = self.mdp.state_info[step.state]["cell"] == self.mdp.state_info[
            step.next_state]["cell"]
        return "bump" if same else "move"

    def struck(self, step: Step) -> tuple[int, int] | None:
        """The cell of the obstacle a move runs the held object into, if any."""
        info = self.mdp.state_info[step.state]
        if self.kind(step) != "move" or info["carrying"] is None:
            return None
        cell = tuple(self.mdp.state_info[step.next_state]["cell"])
        return cell if cell in self.table.obstacles else None  # type: ignore[return-value]

    def fallen(self, state: int) -> tuple[int, int] | None:
        """The obstacle a state shows lying on its side: the arm holds an object in its cell."""
        info = self.mdp.state_info[state]
        cell = tuple(info["cell"])
        if info["carrying"] is None or cell not in self.table.obstacles:
            return None
        return cell  # type: ignore[return-value]

    def direction(self, step: Step) -> tuple[int, int]:
        """The move's direction (layout dx, dy)."""
        return MOVES[self.mdp.action_names[step.action]]

    def falls(self, step: Step) -> tuple[float, float]:
        """Where an obstacle struck in ``step`` falls (layout dx, dy): the way it is pushed,
        turned aside if that is away from the camera, where the arm would hide it."""
        d = np.array(self.direction(step), dtype=float)
        az = math.radians(CAMERA_AZIMUTH)
        away = np.array([math.sin(az), -math.cos(az)])  # the line of sight, in layout axes
        along = float(d @ away)
        if along > 1e-9:
            d = d - along * away
        return float(d[0]), float(d[1])

    def pose(self, step: Step, t: float) -> Pose:
        """Everything that moves at time ``t`` (0..1) of ``step``."""
        kind = self.kind(step)
        if kind == "pick":
            return self._pick(step, t)
        if kind == "place":
            return self._place(step, t)
        table = self.table
        info = self.mdp.state_info[step.state]
        held = info["carrying"]
        start = np.array(info["cell"], dtype=float)
        direction = np.array(self.direction(step), dtype=float)
        u = smoothstep(t)
        reach = BUMP * math.sin(math.pi * u) if kind == "bump" else u
        tip = table.travel_tip(start + reach * direction, held)
        if held is not None:  # low, lifted over a bin or an object on the way
            end = start + direction if kind == "move" else start
            z0, z1 = (table.travel_tip(c, held, table.lifted(info, c))[2] for c in (start, end))
            tip[2] = z0 + (z1 - z0) * smoothstep((reach - 0.25) / 0.5)
        struck = 0.0
        if self.struck(step) is not None:
            # Contact when the held object's front meets the obstacle's near side; it then
            # tips over faster than the object advances, so the two never pass through.
            shape = OBSTACLE_SHAPES[table.obstacles[self.struck(step)]["kind"]]
            near = shape.half_x if direction[0] else shape.half_y
            contact = 1.0 - (OBJECT_HEIGHT[held] / 2 + near) / BASE_CELL
            struck = smoothstep((u - contact) / (1.0 - contact) * 1.4) if u > contact else 0.0
        return Pose(tuple(tip), table.closed(held), held, struck=round(struck, 9))

    def _pick(self, step: Step, t: float) -> Pose:
        table = self.table
        info = self.mdp.state_info[step.state]
        kind = self.mdp.state_info[step.next_state]["carrying"]
        top = table.travel_tip(info["cell"], None)
        grasp = top.copy()
        grasp[2] = table.rest_z(kind) - table.m(GRASP_ABOVE_TIP)
        after = self.mdp.state_info[step.next_state]
        carry = table.travel_tip(info["cell"], kind, table.lifted(after, info["cell"]))
        waiting = ((kind, tuple(table.object_spot(kind))),)
        if t < 0.45:
            return Pose(tuple(_lerp(top, grasp, smoothstep(t / 0.45))), table.closed(None), None,
                        waiting)
        if t < 0.6:
            w = smoothstep((t - 0.45) / 0.15)
            return Pose(tuple(grasp), (1 - w) * table.closed(None) + w * table.closed(kind),
                        None, waiting)
        return Pose(tuple(_lerp(grasp, carry, smoothstep((t - 0.6) / 0.4))), table.closed(kind),
                    kind)

    def _place(self, step: Step, t: float) -> Pose:
        table = self.table
        info = self.mdp.state_info[step.state]
        kind = info["carrying"]
        carry = table.travel_tip(info["cell"], kind, table.lifted(info, info["cell"]))
        spot = table.bin_spot(kind)
        low = carry.copy()
        low[2] = spot[2] + table.m(0.018) - table.m(GRASP_ABOVE_TIP)
        top = table.travel_tip(info["cell"], None)
        if t < 0.4:
            return Pose(tuple(_lerp(carry, low, smoothstep(t / 0.4))), table.closed(kind), kind)
        # Released: the object drops onto the bin's floor as the fingers open.
        w = smoothstep((t - 0.4) / 0.15)
        loose = ((kind, tuple(_lerp(table.held_at(low), spot, w))),)
        if t < 0.55:
            opening = (1 - w) * table.closed(kind) + w * table.closed(None)
            return Pose(tuple(low), opening, None, loose)
        return Pose(tuple(_lerp(low, top, smoothstep((t - 0.55) / 0.45))), table.closed(None),
                    None, loose)


def motion_key(motion: Motion, step: Step) -> tuple[Hashable, bool]:
    """A key shared by the steps whose moving layers are the same, and whether ``step`` shows
    them backwards: a move and its way back, and the same move whatever has been delivered
    elsewhere, move the same arm with the same object (a strike moves an obstacle too, so it
    is its own)."""
    mdp, table = motion.mdp, motion.table
    info, after = mdp.state_info[step.state], mdp.state_info[step.next_state]
    kind, a, b = motion.kind(step), tuple(info["cell"]), tuple(after["cell"])
    lifts = (table.lifted(info, a), table.lifted(info, b))
    if kind == "move" and motion.struck(step) is None:
        return ("move", info["carrying"], min(a, b), max(a, b),
                lifts if a < b else lifts[::-1]), a > b
    if kind == "pick":
        return ("pick", a, after["carrying"], table.lifted(after, a)), False
    return (kind, info["carrying"], a, b, step.action, lifts), False


def rest_key(motion: Motion, state: int) -> Hashable:
    """A key shared by the states whose arm rests in the same pose."""
    info = motion.mdp.state_info[state]
    return ("rest", tuple(info["cell"]), info["carrying"],
            motion.table.lifted(info, info["cell"]))


def strikes(mdp: TabularMDP, step: Step) -> bool:
    """Whether the object held in ``step`` strikes an obstacle: a move, with something in the
    gripper, into another cell that holds an obstacle."""
    info, after = mdp.state_info[step.state], mdp.state_info[step.next_state]
    return (mdp.action_names[step.action] in ("up", "down", "left", "right")
            and info["carrying"] is not None and after["cell"] != info["cell"]
            and bool(after["obstacle"]))


def base_position(width: int, height: int, cell: float) -> np.ndarray:
    """World (X, Y) of the arm's base: beyond the grid's far right corner along the camera's
    line of sight."""
    az = math.radians(CAMERA_AZIMUTH)
    away = np.array([math.sin(az), math.cos(az)])
    corner = np.array([width * cell / 2, height * cell / 2])
    return corner + away * (BASE_BEYOND / max(away))


def cell_size(width: int, height: int) -> float:
    """Metres per cell: :data:`BASE_CELL`, less for a layout so large that the grid would pass
    :data:`MAX_GRID` or its farthest cell centre would be out of the arm's :data:`REACH`."""
    for cell in np.linspace(BASE_CELL, BASE_CELL / 4, 76):
        base = base_position(width, height, cell)
        farthest = np.array([-(width - 1) * cell / 2, -(height - 1) * cell / 2])
        if max(width, height) * cell <= MAX_GRID + 1e-9 and \
                np.linalg.norm(base - farthest) <= REACH:
            return float(cell)
    return BASE_CELL / 4


def _lerp(a: np.ndarray, b: np.ndarray, w: float) -> np.ndarray:
    return (1 - w) * np.asarray(a, dtype=float) + w * np.asarray(b, dtype=float)


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return np.r_[axis * math.sin(angle / 2), math.cos(angle / 2)]


def _rotate(quat: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """Rotate ``vector`` by the unit quaternion (x, y, z, w) ``quat``."""
    q, w = np.asarray(quat[:3]), float(quat[3])
    v = np.asarray(vector, dtype=float)
    return v + 2 * w * np.cross(q, v) + 2 * np.cross(q, np.cross(q, v))


def study_camera(table: Table, settings: RenderSettings) -> Camera:
    """The whole grid with the tops of the obstacles, as large as fits the picture."""
    corners = [(*table.centre(x, y), z) for x in (-0.5, table.width - 0.5)
               for y in (-0.5, table.height - 0.5) for z in (0.0, table.m(0.1))]
    return Camera.framing(np.array(corners), CAMERA_AZIMUTH, CAMERA_ELEVATION,
                          CAMERA_DISTANCE, settings.width, settings.height, margin=0.025)
