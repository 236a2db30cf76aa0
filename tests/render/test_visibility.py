"""The arm never hides what a clip is about: the move's source and destination cells and what
stands in them stay visible in every frame.

Each frame is drawn whole with PyBullet's segmentation buffer; the cells are the projections of
their corners with the camera's view and projection matrices (``app.render.visibility``). The
sample is every valid action, with the gripper empty, holding the toy and holding the box, from
the grid's corners and edge middles and from every cell next to an obstacle, a bin or an
object: the moves into and out of everything a participant must see.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.render import ClipRequest, RenderSettings
from app.render.camera import Camera
from app.render.delivery import DeliveryScene
from app.render.visibility import visibility

SETTINGS = RenderSettings(width=256, height=192, move_frames=3, motion_ms=300)
#: Of a cell's table area, the arm covers at most this much in any frame (the fingers reach
#: down beside what they hold; the rest of the arm is seen diagonally behind the cell).
MAX_CELL_COVER = 0.15
#: Of a thing in those cells, the arm covers at most this much in the first and the last
#: frame (the stills a clip opens and ends on) ...
MAX_THING_COVER_STILL = 0.15
#: ... and at most this much in between, when the held object reaches an obstacle and the
#: fingers holding it are in front of part of it.
MAX_THING_COVER_MOVING = 0.35


def sample_steps(mdp):
    """Moves from the grid's corners and edge middles (the arm at the ends of its reach) with
    every hand; every move that strikes an obstacle or passes over it, and every move out of an
    obstacle's cell (where it lies knocked over); moves over bins and waiting objects, picks
    and places. Nothing delivered yet (deliveries change only what stands in the bins)."""
    layout = mdp.meta
    width, height = layout["width"], layout["height"]
    edges = {(x, y) for x in (0, width // 2, width - 1) for y in (0, height // 2, height - 1)
             if x in (0, width - 1) or y in (0, height - 1)}
    obstacles = {tuple(o["cell"]) for o in layout["obstacles"]}
    stands = obstacles | {tuple(c) for c in layout["bins"].values()} | {
        tuple(o["cell"]) for o in layout["objects"].values()}
    steps = []
    for s, info in enumerate(mdp.state_info):
        if info["delivered_toy"] or info["delivered_box"] or mdp.goal[s]:
            continue
        cell = tuple(info["cell"])
        for a in np.flatnonzero(mdp.valid_actions[s]):
            step = ClipRequest.move(mdp, s, int(a)).step
            target = tuple(mdp.state_info[step.next_state]["cell"])
            if cell in edges or cell in obstacles or (target in stands and target != cell) \
                    or mdp.action_names[a] in ("pick", "place"):
                steps.append(step)
    return steps


@pytest.fixture(scope="module")
def covers(delivery):
    with DeliveryScene(delivery, SETTINGS) as scene:
        return [(step, list(visibility(scene, step))) for step in sample_steps(delivery)]


def describe(mdp, step):
    info = mdp.state_info[step.state]
    return f"{mdp.action_names[step.action]} from {info['cell']} holding {info['carrying']}"


def test_the_sample_covers_every_kind_of_move(delivery, covers):
    kinds = {(delivery.action_names[s.action], delivery.state_info[s.state]["carrying"])
             for s, _ in covers}
    for action in ("up", "down", "left", "right"):
        assert {(action, None), (action, "toy"), (action, "box")} <= kinds
    assert {("pick", None), ("place", "toy"), ("place", "box")} <= kinds
    struck = [s for s, _ in covers if DeliveryScene.ends_apart(delivery, s)]
    assert len(struck) >= 16  # every obstacle struck from several sides
    assert len(covers) < 200  # a sample, not every move (benchmarks/render.py checks all)


def test_the_arm_covers_little_of_the_source_and_destination_cells(delivery, covers):
    worst = max(((max(f.cells.values()), describe(delivery, s)) for s, frames in covers
                 for f in frames))
    assert worst[0] <= MAX_CELL_COVER, worst


def test_what_stands_in_those_cells_stays_visible(delivery, covers):
    still, moving = [], []
    for step, frames in covers:
        for i, frame in enumerate(frames):
            for label, cover in frame.things.items():
                entry = (cover, label, describe(delivery, step), round(frame.t, 2))
                (still if i in (0, len(frames) - 1) else moving).append(entry)
    assert len(still) > 200  # obstacles, bins and waiting objects were all looked at
    assert max(still)[0] <= MAX_THING_COVER_STILL, max(still)
    assert max(moving)[0] <= MAX_THING_COVER_MOVING, max(moving)


def test_the_check_sees_an_arm_that_covers_a_cell(delivery):
    """The measure can fail: seen from straight above, the gripper hides the cell it is in
    (which is why the camera looks from the front left)."""
    with DeliveryScene(delivery, SETTINGS) as scene:
        step = ClipRequest.move(delivery, find_step_state(delivery), "right").step
        scene.camera = Camera.framing(np.array([scene.table.corners(c) for c in ((0, 0), (5, 4))]
                                               ).reshape(-1, 3), 45.0, 89.0, 3.0,
                                      SETTINGS.width, SETTINGS.height)
        worst = max(max(f.cells.values()) for f in visibility(scene, step))
    assert worst > MAX_CELL_COVER


def find_step_state(mdp):
    """The state at the middle of the grid holding the box, nothing delivered."""
    cell = [mdp.meta["width"] // 2, mdp.meta["height"] // 2]
    return next(s for s, i in enumerate(mdp.state_info) if i["cell"] == cell
                and i["carrying"] == "box" and not i["delivered_toy"] and not i["delivered_box"])
