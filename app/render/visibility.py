"""Checking that the arm never hides what a clip is about.

For each frame of a delivery move, :func:`visibility` draws the whole picture with PyBullet's
segmentation buffer (which body each pixel shows) and reports, for the move's source and
destination cells, which of their table pixels the arm covers, and for everything standing in
them (obstacles, bins, an object waiting to be picked) which of its pixels the arm covers. The
cells are found by projecting their corners with the scene camera's view and projection
matrices, the same ones the clips are drawn with. ``tests/render/test_visibility.py`` holds the
thresholds; ``benchmarks/render.py --visibility`` reports the worst cases of every move.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from app.render.base import Step
from app.render.delivery import DeliveryScene
from app.render.layers import render_layer

#: Segmentation ids of the arm's client are shifted by this to tell the two clients apart.
ARM_ID_OFFSET = 1 << 20


@dataclass
class FrameCover:
    """How much of what matters the arm covers in one frame.

    Attributes
    ----------
    t : float
        The frame's time in the step.
    cells : dict of cell -> float
        For the source and destination cells, the fraction of the cell's table area whose
        pixels show the arm.
    things : dict of str -> float
        For each thing in those cells, the fraction of its pixels (as they are with the arm
        taken away) that show the arm instead.
    """

    t: float
    cells: dict[tuple[int, int], float]
    things: dict[str, float]


def cell_mask(scene: DeliveryScene, cell: tuple[int, int]) -> np.ndarray:
    """The pixels of a cell of the table: its corners projected with the scene's camera."""
    return _mask(scene, scene.table.corners(cell))


def _mask(scene: DeliveryScene, world_corners: np.ndarray) -> np.ndarray:
    camera = scene.camera
    corners = camera.pixels(world_corners)
    from PIL import Image, ImageDraw

    mask = Image.new("L", (camera.width, camera.height), 0)
    ImageDraw.Draw(mask).polygon([tuple(map(float, c)) for c in corners], fill=1)
    return np.asarray(mask, dtype=bool)


def visibility(scene: DeliveryScene, step: Step) -> Iterator[FrameCover]:
    """What the arm covers in each frame of ``step`` (at :meth:`DeliveryScene.frame_times`)."""
    mdp = scene.mdp
    cells = list(dict.fromkeys(tuple(mdp.state_info[s]["cell"])
                               for s in (step.state, step.next_state)))
    masks = {cell: cell_mask(scene, cell) for cell in cells}
    table_client, arm_client = scene.clients
    arm_ids = np.array(sorted(scene.arm.bodies)) + ARM_ID_OFFSET
    for t in scene.frame_times():
        pose = scene.arrange(step, t)
        table = render_layer(scene.camera, table_client, segmentation=True)
        arm = render_layer(scene.camera, arm_client, segmentation=True)
        # The whole picture's segmentation: the nearer of the two clients at every pixel.
        arm_nearer = arm.depth < table.depth
        seg = np.where(arm_nearer, arm.seg + ARM_ID_OFFSET, table.seg)
        covered = np.isin(seg, arm_ids)
        # ... and without the arm: what the arm's client draws besides it (a carried or a
        # waiting object) in front of the table's client.
        scene.arm.park()
        bare_arm = render_layer(scene.camera, arm_client, segmentation=True)
        scene.arm.unpark()
        bare_nearer = bare_arm.depth < table.depth
        bare = np.where(bare_nearer, bare_arm.seg + ARM_ID_OFFSET, table.seg)
        things = {}
        for label, prop, cell in scene.things(step, pose):
            if cell not in masks:
                continue
            offset = ARM_ID_OFFSET if prop.client == arm_client else 0
            shows = np.isin(bare, np.array(prop.bodies) + offset)
            if shows.any():
                things[label] = float((shows & covered).sum() / shows.sum())
        yield FrameCover(t, {c: float((m & covered).sum() / m.sum()) for c, m in masks.items()},
                         things)
