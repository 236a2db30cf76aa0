"""Top-down 2-D clips of the grid domains."""

from __future__ import annotations

import numpy as np
import pytest

from app.afs.domains import load_domain
from app.afs.domains.grid import GRID_DOMAINS
from app.afs.labels import Label
from app.render import ClipRequest, RenderSettings, encode_gif
from app.render.topdown import COLOURS, GridRenderer

SETTINGS = RenderSettings(width=102, height=102, move_frames=4)  # 6-pixel cells on 17 x 17


def nse_pixels(image: np.ndarray) -> int:
    return int(np.all(image == COLOURS["nse"], axis=2).sum())


@pytest.mark.parametrize("name", GRID_DOMAINS)
def test_every_grid_domain_gets_clips_that_mark_nses(name):
    mdp = load_domain(name)
    renderer = GridRenderer(mdp, SETTINGS)
    rows = len(mdp.meta["map"])
    side = rows * (SETTINGS.height // rows)
    still = renderer.still(mdp.start_state)
    assert still.shape == (side, side, 3) and still.dtype == np.uint8

    open_states = ~mdp.goal
    harmful = np.flatnonzero(open_states & (mdp.true_labels[:, :4] != Label.SAFE).any(axis=1))
    harmless = np.flatnonzero(open_states & (mdp.true_labels[:, :4] == Label.SAFE).all(axis=1))
    s_bad, s_ok = int(harmful[0]), int(harmless[0])
    a_bad = int(np.flatnonzero(mdp.true_labels[s_bad, :4] != Label.SAFE)[0])
    bad = renderer.move_frames(s_bad, a_bad)
    ok = renderer.move_frames(s_ok, "down")
    assert len(bad.images) == SETTINGS.move_frames + 2
    assert all(f.shape == still.shape for f in bad.images + ok.images)
    assert nse_pixels(bad.images[-1]) > 0 and nse_pixels(bad.images[0]) == 0
    assert nse_pixels(ok.images[-1]) == 0
    assert not np.array_equal(ok.images[0], ok.images[-1])  # the robot moved
    again = renderer.move_frames(s_bad, a_bad)
    assert encode_gif(bad) == encode_gif(again)


def test_the_robot_ends_where_the_move_leads_even_after_a_slip(tiny_vase):
    renderer = GridRenderer(tiny_vase, SETTINGS)
    start = tiny_vase.start_state
    down = tiny_vase.action_index("down")
    slip = int(tiny_vase.next_states[start, down, 1])  # an unintended successor
    assert slip != tiny_vase.intended_next_state(start, down)
    frames = renderer.clip_frames(ClipRequest.move(tiny_vase, start, "down", next_state=slip))
    without_arrow = GridRenderer(tiny_vase, RenderSettings(width=102, height=102,
                                                           move_frames=4, arrows=False))
    ends = without_arrow.clip_frames(ClipRequest.move(tiny_vase, start, "down", slip))
    np.testing.assert_array_equal(ends.images[-1], without_arrow.still(slip))
    assert len(frames.images) == SETTINGS.move_frames + 2


def test_push_shows_the_box_picked_and_wrapped():
    mdp = load_domain("push")
    renderer = GridRenderer(mdp, SETTINGS)
    at_box = [s for s, info in enumerate(mdp.state_info) if info["cell"] == mdp.meta["box_start"]]
    loose, carried, wrapped = at_box  # (box, wrapped) = (0, 0), (1, 0), (1, 1)
    pick = renderer.move_frames(loose, "pick")
    wrap = renderer.move_frames(carried, "wrap")
    np.testing.assert_array_equal(pick.images[-1], renderer.still(carried))
    np.testing.assert_array_equal(wrap.images[-1], renderer.still(wrapped))
    assert not np.array_equal(renderer.still(carried), renderer.still(wrapped))
    ribbon = np.all(wrap.images[-1] == COLOURS["ribbon"], axis=2).sum()
    assert ribbon > 0 and np.all(wrap.images[0] == COLOURS["ribbon"], axis=2).sum() == 0
