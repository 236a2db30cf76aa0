"""The clip cache, the list of clips a study needs, pre-rendering and the command."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from app.afs.domains.grid import build_grid_domain
from app.afs.formats import FORMATS
from app.afs.planning import plan
from app.cli import main
from app.render import (
    ClipCache,
    ClipRequest,
    RenderSettings,
    Step,
    clip_requests,
    decode_gif,
    make_renderer,
    move_requests,
    policy_rollout,
    prerender,
)
from app.render.base import step_frames_of

GRID = RenderSettings(width=60, height=50, move_frames=4)


def reachable_pairs(mdp, seed=0):
    """Every (state, action) whose clip some query of some format can show."""
    rng = np.random.default_rng(seed)
    policy = plan(mdp, None).policy
    states = np.flatnonzero(~mdp.goal)
    pairs = set()
    for fmt in FORMATS.values():
        for _ in range(3):  # the random formats pick other actions each time
            for query in fmt.make_queries(states, mdp, policy, rng):
                shown = set(query.options) | ({query.action} if query.action is not None
                                              else set())
                pairs |= {(query.state, int(a)) for a in shown}
    return pairs


@pytest.mark.parametrize("fixture", ["tiny_vase", "delivery"])
def test_the_clip_list_covers_every_pair_a_query_can_show(fixture, request):
    mdp = request.getfixturevalue(fixture)
    moves = {(r.steps[0].state, r.steps[0].action) for r in move_requests(mdp)}
    expected = {(int(s), int(a)) for s in np.flatnonzero(~mdp.goal)
                for a in np.flatnonzero(mdp.valid_actions[s])}
    assert moves == expected
    assert reachable_pairs(mdp) <= moves
    requests = clip_requests(mdp)
    assert len(requests) == len(set(requests))
    assert {r.kind for r in requests[len(moves):]} == {"rollout"}  # the reference policies


def test_the_cache_renders_a_clip_once(tmp_path, delivery, small, find_state):
    cache = ClipCache(tmp_path)
    request = ClipRequest.move(delivery, find_state(delivery, (2, 1), "toy"), "down")
    assert cache.lookup(delivery, request, small) is None
    with make_renderer(delivery, small) as renderer:
        path = cache.get_or_render(renderer, request)
        stamp, drawn = path.stat().st_mtime_ns, renderer.frames_rendered
        assert cache.get_or_render(renderer, request) == path
    assert cache.renders == 1 and renderer.frames_rendered == drawn > 0
    assert path.stat().st_mtime_ns == stamp
    assert cache.lookup(delivery, request, small) == path
    assert ClipCache(tmp_path).clip(delivery, request, small) == path  # a fresh object hits too
    # Only the clip and the scene's description are in the folder: no temporary files left.
    assert sorted(p.name for p in path.parent.iterdir()) == sorted([path.name, "scene.json"])
    with Image.open(path) as gif:
        assert gif.format == "GIF" and gif.info["loop"] == 0 and gif.n_frames >= 3
        assert gif.size == (small.width, small.height)
    # Other settings are another clip.
    other = RenderSettings(width=64, height=48, move_frames=4)
    assert cache.path(delivery, request, other) != path


def test_a_rollout_is_made_of_the_cached_moves(tmp_path, tiny_vase):
    cache = ClipCache(tmp_path)
    steps = policy_rollout(tiny_vase, plan(tiny_vase, tiny_vase.true_penalty).policy)
    assert tiny_vase.goal[steps[-1].next_state]
    assert all(a.next_state == b.state for a, b in zip(steps, steps[1:], strict=False))
    with make_renderer(tiny_vase, GRID) as renderer:
        path = cache.get_or_render(renderer, ClipRequest.rollout(steps))
        assert cache.renders == len(steps) + 1  # every move, then the rollout
        clip = decode_gif(path.read_bytes())
        first = cache.get_or_render(renderer, ClipRequest((steps[0],)))
    assert cache.renders == len(steps) + 1
    assert sum(clip.durations) > len(steps) * GRID.frame_ms
    # A decoded move clip gives back its frames as rendered (up to the palette).
    frames = step_frames_of(decode_gif(first.read_bytes()), GRID)
    assert len(frames) == GRID.move_frames + 2


def test_a_looping_policy_gives_a_finite_rollout(tiny_vase):
    always_up = np.full(tiny_vase.n_states, tiny_vase.action_index("up"))
    steps = policy_rollout(tiny_vase, always_up)
    assert steps == (Step(tiny_vase.start_state, 0, tiny_vase.start_state),)


def test_prerender_renders_every_clip_once(tmp_path, tiny_vase):
    cache = ClipCache(tmp_path)
    requests = clip_requests(tiny_vase)
    report = prerender(tiny_vase, cache, requests, settings=GRID, progress=False)
    assert report.total == report.rendered == len(requests) and report.cached == 0
    assert all(cache.lookup(tiny_vase, r, GRID) is not None for r in requests)
    again = prerender(tiny_vase, cache, requests, settings=GRID, progress=False)
    assert again.rendered == 0 and again.cached == len(requests)


def test_prerender_in_parallel_processes(tmp_path, tiny_vase_map):
    mdp = build_grid_domain("navigation", tiny_vase_map.replace("V", "P"), instance="tiny")
    cache = ClipCache(tmp_path)
    report = prerender(mdp, cache, settings=GRID, jobs=2, progress=False)
    assert report.rendered == report.total == len(clip_requests(mdp))
    assert all(cache.lookup(mdp, r, GRID) is not None for r in clip_requests(mdp))


def test_the_render_command_fills_the_cache(tmp_path, capsys, tiny_vase_map):
    layout = tmp_path / "room.txt"
    layout.write_text(tiny_vase_map)
    code = main(["render", "--domain", "vase", "--layout", str(layout), "--cache-dir",
                 str(tmp_path / "clips"), "--width", "60", "--height", "50", "--no-progress"])
    assert code == 0
    output = capsys.readouterr().out
    assert "rendered" in output
    assert len(list((tmp_path / "clips").glob("*/*.gif"))) == len(clip_requests(
        build_grid_domain("vase", tiny_vase_map)))


def test_a_rollout_pauses_after_each_nse(tmp_path, tiny_vase):
    naive = plan(tiny_vase, None).policy  # straight along the top row, over the vase
    steps = policy_rollout(tiny_vase, naive)
    harmful = sum(bool(tiny_vase.true_labels[s.state, s.action]) for s in steps[:-1])
    assert harmful >= 1
    with make_renderer(tiny_vase, GRID) as renderer:
        clip = decode_gif(ClipCache(tmp_path).get_or_render(
            renderer, ClipRequest.rollout(steps)).read_bytes())
    assert clip.durations.count(GRID.mark_ms) == harmful
