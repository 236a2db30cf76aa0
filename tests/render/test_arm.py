"""The PyBullet delivery scene: frames, determinism, collisions and carried objects."""

from __future__ import annotations

import numpy as np
import pytest

from app.afs.domains.delivery import build_delivery_domain
from app.render import ClipRequest, RenderSettings, decode_gif, encode_gif
from app.render.arm import DeliveryScene


def red_pixels(image: np.ndarray) -> int:
    r, g, b = (image[:, :, k].astype(int) for k in range(3))
    return int(np.sum((r > 170) & (g < 70) & (b < 70)))


def orange_pixels(image: np.ndarray) -> np.ndarray:
    r, g, b = (image[:, :, k].astype(int) for k in range(3))
    return (r > 200) & (g > 70) & (g < 170) & (b < 60)


def test_still_has_the_frame_shape_and_is_deterministic(scene, delivery, small, find_state):
    first = scene.still(delivery.start_state)
    assert first.shape == (small.height, small.width, 3) and first.dtype == np.uint8
    scene.move_frames(find_state(delivery, (1, 2), "toy"), "right")  # render something else
    np.testing.assert_array_equal(scene.still(delivery.start_state), first)
    assert scene.ik_error < 1e-3  # the gripper is where it was sent


def test_two_scenes_coexist_and_draw_the_same_frames(scene, delivery, small, find_state):
    state = find_state(delivery, (3, 1), "box")
    with DeliveryScene(delivery, small) as other:
        theirs = other.move_frames(state, "down")
    ours = scene.move_frames(state, "down")
    assert len(ours.images) == small.move_frames + 2
    assert len(ours.durations) == len(ours.images)
    for a, b in zip(ours.images, theirs.images, strict=True):
        np.testing.assert_array_equal(a, b)
    # ... and the same frames encode to the same bytes.
    assert encode_gif(ours, small.colors) == encode_gif(theirs, small.colors)


def test_a_move_into_a_fragile_obstacle_shows_a_collision(delivery, find_state):
    settings = RenderSettings(width=128, height=96, move_frames=4, arrows=False)
    with DeliveryScene(delivery, settings) as scene:
        # Carrying the toy from (2, 1) down into the glass vase at (2, 2) ...
        hit = scene.move_frames(find_state(delivery, (2, 1), "toy"), "down")
        # ... against carrying it from (3, 1) down to the free cell (3, 2).
        free = scene.move_frames(find_state(delivery, (3, 1), "toy"), "down")
        free_start = scene.still(find_state(delivery, (3, 1), "toy"))
        hit_end = scene.still(find_state(delivery, (2, 2), "toy"))
        free_end = scene.still(find_state(delivery, (3, 2), "toy"))
        # The empty gripper passes over the vase: nothing happens.
        empty = scene.move_frames(find_state(delivery, (2, 1)), "down")
        empty_end = scene.still(find_state(delivery, (2, 2)))
    assert red_pixels(hit.images[-1]) > 40
    assert red_pixels(free.images[-1]) == 0 and red_pixels(empty.images[-1]) == 0
    # A free move starts and ends exactly in the states' pictures (frames drawn in two layers
    # are the pixels of a whole render); a collision leaves the vase knocked over and its
    # cell marked.
    np.testing.assert_array_equal(free.images[0], free_start)
    np.testing.assert_array_equal(free.images[-1], free_end)
    np.testing.assert_array_equal(empty.images[-1], empty_end)
    changed = np.any(hit.images[-1] != hit_end, axis=2).mean()
    assert changed > 0.01


def test_a_severe_collision_with_the_box_is_visible_too(scene, delivery, find_state):
    frames = scene.move_frames(find_state(delivery, (4, 4), "box"), "left")  # into the bowl
    assert red_pixels(frames.images[-1]) > 40
    assert red_pixels(frames.images[0]) == 0


def test_the_carried_toy_is_drawn_at_the_gripper(scene, delivery, find_state):
    cell = (3, 1)
    x, y = scene.cell_pixel(cell, height=0.07).round().astype(int)
    window = (slice(max(0, y - 14), y + 14), slice(max(0, x - 14), x + 14))
    carrying = orange_pixels(scene.still(find_state(delivery, cell, "toy")))
    empty = orange_pixels(scene.still(find_state(delivery, cell)))
    assert carrying[window].sum() >= 8
    assert empty[window].sum() == 0
    # Not carried, the toy waits in its own cell.
    tx, ty = scene.cell_pixel((0, 2)).round().astype(int)
    assert empty[max(0, ty - 10):ty + 10, max(0, tx - 10):tx + 10].sum() >= 8


def test_pick_and_place_move_the_object(scene, delivery, find_state):
    pick = scene.move_frames(find_state(delivery, (0, 2)), "pick")
    place = scene.move_frames(find_state(delivery, (4, 2), "toy"), "place")
    bx, by = scene.cell_pixel((4, 2)).round().astype(int)
    in_bin = orange_pixels(place.images[-1])[max(0, by - 12):by + 12, max(0, bx - 12):bx + 12]
    assert in_bin.sum() >= 8  # the toy lies in the white bin
    assert not np.array_equal(pick.images[0], pick.images[-1])
    with pytest.raises(ValueError, match="not valid"):
        scene.move_frames(find_state(delivery, (1, 1)), "pick")  # nothing to pick there


def test_a_new_layout_renders_without_code_changes(delivery, small, find_state):
    layout = {
        "name": "small", "width": 4, "height": 3, "start": [0, 0],
        "objects": {"toy": {"cell": [1, 0], "bin": "wicker"},
                    "box": {"cell": [3, 2], "bin": "wicker"}},
        "bins": {"wicker": [0, 2]},
        "obstacles": [{"cell": [2, 1], "kind": "bowl"}, {"cell": [1, 1], "kind": "block"}],
    }
    mdp = build_delivery_domain(layout, instance="small")
    with DeliveryScene(mdp, small) as scene:
        image = scene.still(mdp.start_state)
        hit = scene.move_frames(find_state(mdp, (2, 0), "toy"), "down")  # into the bowl
        request = ClipRequest.move(mdp, find_state(mdp, (0, 2), "box", True), "place")
        both = scene.clip_frames(request)  # two objects share the wicker bin
        assert scene.scene_key != DeliveryScene(delivery, small).scene_key
    assert image.shape == (small.height, small.width, 3)
    assert red_pixels(hit.images[-1]) > 20
    assert len(decode_gif(encode_gif(both)).images) >= 2
