"""The clip cache for serving: what a study needs, pre-rendering, the index, files by name."""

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
    decode,
    move_steps,
    policy_rollout,
    prerender,
    render_settings,
)
from app.render.delivery import DeliveryScene
from app.render.topdown import GridRenderer

GRID = RenderSettings(width=64, height=48, move_frames=3, motion_ms=150)
TINY3D = RenderSettings(width=64, height=48, move_frames=2, motion_ms=100)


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


@pytest.fixture(scope="module")
def rendered_grid(tmp_path_factory, tiny_vase):
    root = tmp_path_factory.mktemp("clips")
    report = prerender(tiny_vase, root, settings=GRID, progress=False)
    return root, report


@pytest.fixture(scope="module")
def rendered_delivery(tmp_path_factory, small_delivery):
    root = tmp_path_factory.mktemp("clips3d")
    prerender(small_delivery, root, settings=TINY3D, jobs=2, progress=False)
    return root


@pytest.mark.parametrize("fixture", ["tiny_vase", "delivery"])
def test_the_clips_cover_every_pair_a_query_can_show(fixture, request):
    mdp = request.getfixturevalue(fixture)
    steps = move_steps(mdp)
    pairs = {(s.state, s.action) for s in steps}
    assert pairs == {(int(s), int(a)) for s in np.flatnonzero(~mdp.goal)
                     for a in np.flatnonzero(mdp.valid_actions[s])}
    assert reachable_pairs(mdp) <= pairs
    # Every successor of a slippery move has its clip, the intended one included.
    for s, a in pairs:
        successors = set(mdp.next_states[s, a][mdp.probs[s, a] > 0].tolist())
        assert {x.next_state for x in steps if (x.state, x.action) == (s, a)} == successors
    requests = clip_requests(mdp)
    assert len(requests) == len(set(requests))
    assert {r.values[0] for r in requests if r.kind == "still"} == set(range(mdp.n_states))


def test_prerender_fills_the_index_and_resumes(rendered_grid, tiny_vase):
    root, report = rendered_grid
    assert report.rendered == report.total == len(clip_requests(tiny_vase))
    again = prerender(tiny_vase, root, settings=GRID, progress=False)
    assert again.rendered == 0 and again.cached == report.total
    index = ClipCache(root).index(tiny_vase, GRID)
    assert index is not None
    assert (index.width, index.height, index.media_type) == (64, 48, "image/webp")
    assert len(index.moves) == len({(s.state, s.action) for s in move_steps(tiny_vase)})
    assert len(index.outcomes) == len(move_steps(tiny_vase))
    assert set(index.stills) == set(range(tiny_vase.n_states))
    # Nothing but the pictures is in the folder: no temporary files left.
    files = {p.name for p in (root / index.scene).iterdir()}
    names = {c.name for c in index.outcomes.values()} | set(index.stills.values())
    assert files == names
    assert all(name in index for name in names) and "other.webp" not in index


def test_index_entries_are_the_files_they_name(rendered_grid, tiny_vase):
    root, _ = rendered_grid
    cache = ClipCache(root)
    index = cache.index(tiny_vase, GRID)
    down = tiny_vase.action_index("down")
    clip = index.move(tiny_vase.start_state, "down")
    assert clip == index.move(tiny_vase.start_state, "down",
                              tiny_vase.intended_next_state(tiny_vase.start_state, down))
    frames = decode(cache.file(clip.name).read_bytes())
    assert len(frames.images) >= 3 and frames.images[0].shape == (48, 64, 3)
    assert sum(frames.durations) == clip.duration_ms == GRID.clip_ms
    with Image.open(cache.file(clip.name)) as picture:
        assert picture.format == "WEBP" and picture.info.get("loop") == 0
    # The still a clip ends on is its next state's, and a slip has a clip of its own.
    assert clip.still == index.stills[tiny_vase.intended_next_state(tiny_vase.start_state,
                                                                   down)]
    slip = int(tiny_vase.next_states[tiny_vase.start_state, down, 1])
    assert index.move(tiny_vase.start_state, "down", slip).name != clip.name


def test_a_rollout_is_the_clips_of_its_steps(rendered_grid, tiny_vase):
    index = ClipCache(rendered_grid[0]).index(tiny_vase, GRID)
    steps = policy_rollout(tiny_vase, plan(tiny_vase, tiny_vase.true_penalty).policy)
    assert tiny_vase.goal[steps[-1].next_state]
    clips = index.rollout(steps, tiny_vase.action_names)
    assert [c.name for c in clips] == [index.move(s.state, tiny_vase.action_names[s.action],
                                                  s.next_state).name for s in steps]
    named = index.rollout([(s.state, tiny_vase.action_names[s.action], s.next_state)
                           for s in steps], tiny_vase.action_names)
    assert named == clips
    assert index.rollout([(0, 0, 99)], tiny_vase.action_names) is None  # not a step


def test_a_looping_policy_gives_a_finite_rollout(tiny_vase):
    always_up = np.full(tiny_vase.n_states, tiny_vase.action_index("up"))
    assert policy_rollout(tiny_vase, always_up) == (
        Step(tiny_vase.start_state, 0, tiny_vase.start_state),)


def test_the_index_never_renders_and_is_all_or_nothing(rendered_grid, tiny_vase, tmp_path,
                                                       monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("the index must not render")

    monkeypatch.setattr(GridRenderer, "__init__", refuse)
    monkeypatch.setattr(DeliveryScene, "__init__", refuse)
    root, _ = rendered_grid
    assert ClipCache(root).index(tiny_vase, GRID) is not None
    assert ClipCache(tmp_path).index(tiny_vase, GRID) is None  # an empty cache
    # One missing picture and the study gets none (the page draws every query itself).
    copy = tmp_path / "copy"
    index = ClipCache(root).index(tiny_vase, GRID)
    (copy / index.scene).mkdir(parents=True)
    for path in (root / index.scene).iterdir():
        (copy / index.scene / path.name).write_bytes(path.read_bytes())
    assert ClipCache(copy).index(tiny_vase, GRID) is not None
    (copy / index.scene / index.stills[0]).unlink()
    assert ClipCache(copy).index(tiny_vase, GRID) is None
    assert not list(tmp_path.glob("*.webp"))  # nothing was written by looking


def test_render_settings_are_part_of_every_name(rendered_grid, tiny_vase):
    root, _ = rendered_grid
    cache = ClipCache(root)
    request = ClipRequest.move(tiny_vase, tiny_vase.start_state, "down")
    highlighted = RenderSettings(width=64, height=48, move_frames=3, motion_ms=150,
                                 highlight_side_effects=True)
    assert cache.namer(tiny_vase, GRID)(request) != cache.namer(tiny_vase, highlighted)(request)
    assert cache.index(tiny_vase, highlighted) is None  # not rendered with these settings
    assert cache.index(tiny_vase, RenderSettings()) is None


@pytest.mark.parametrize("name", [
    "../../etc/passwd", "/etc/passwd", "", "scene.json", "a/b.webp",
    "0123456789abcdef-m0-up-1-0123456789abcdef.webp",  # the right form, but no such file
    "0123456789abcdef-m0-up-1-0123456789abcdef.webp/../x",
    "0123456789ABCDEF-m0-up-1-0123456789abcdef.webp", "..-m0-0123456789abcdef.webp",
    "{still}\n", "{still}/", "./{still}", "{still}\x00",
])
def test_file_serves_only_existing_pictures_by_their_names(rendered_grid, tiny_vase, name):
    cache = ClipCache(rendered_grid[0])
    still = cache.index(tiny_vase, GRID).stills[0]  # a real name, spoilt by what is around it
    assert cache.file(name.format(still=still)) is None


def test_file_finds_a_picture_inside_the_cache(rendered_grid, tiny_vase):
    root, _ = rendered_grid
    cache = ClipCache(root)
    name = cache.index(tiny_vase, GRID).stills[0]
    path = cache.file(name)
    assert path is not None and path.is_file() and root.resolve() in path.resolve().parents


def test_prerender_in_parallel_processes_and_the_tutorial(rendered_delivery, small_delivery):
    index = ClipCache(rendered_delivery).index(small_delivery, TINY3D)
    assert index is not None
    ids = [t.id for t in index.tutorial]
    assert {"kind-bowl", "kind-block", "object-toy", "object-box", "bin-wicker",
            "toy-fragile", "box-fragile", "box-sturdy", "empty-over"} <= set(ids)
    by_id = {t.id: t for t in index.tutorial}
    assert by_id["kind-bowl"].duration_ms == 0 and "fragile" in by_id["kind-bowl"].caption
    assert by_id["kind-block"].caption == "A wooden block (not fragile)."
    strike = by_id["box-fragile"]
    assert strike.duration_ms == TINY3D.clip_ms and "tips over" in strike.caption
    # A tutorial clip is one of the study's own move clips; it ends on the struck obstacle.
    assert strike.name in {c.name for c in index.outcomes.values()}
    assert strike.still not in set(index.stills.values())
    assert by_id["empty-over"].still in set(index.stills.values())
    assert not any("mild" in t.caption or "severe" in t.caption for t in index.tutorial)
    data = index.to_dict()
    assert data["moves"] and data["tutorial"][0]["id"] == ids[0]


def test_the_render_command_fills_the_cache(tmp_path, capsys, tiny_vase_map):
    layout = tmp_path / "room.txt"
    layout.write_text(tiny_vase_map)
    args = ["render", "--domain", "vase", "--layout", str(layout), "--cache-dir",
            str(tmp_path / "clips"), "--width", "64", "--height", "48", "--no-progress"]
    assert main(args) == 0
    output = capsys.readouterr().out
    assert "rendered" in output and "index of" in output
    mdp = build_grid_domain("vase", tiny_vase_map)
    settings = RenderSettings(width=64, height=48)
    assert ClipCache(tmp_path / "clips").index(mdp, settings) is not None
    assert main([*args, "--highlight-side-effects"]) == 0  # another set of pictures
    assert ClipCache(tmp_path / "clips").index(
        mdp, RenderSettings(width=64, height=48, highlight_side_effects=True)) is not None


def test_a_study_and_the_command_agree_on_its_render_settings():
    assert render_settings() == RenderSettings()
    assert not RenderSettings().highlight_side_effects  # no colour cue unless asked for
    assert render_settings(True).highlight_side_effects
    assert render_settings(True, width=320).width == 320


def test_the_board_sides_are_named_by_the_page_at_the_corners_they_are_seen_in():
    """No words are drawn into a clip (so its name depends on no language); the index says in
    which corner of the picture each side of the 3-D board lies, checked here against where the
    cells of that side's row or column are projected; a top-down picture needs none."""
    from dataclasses import fields

    from app.afs.domains import load_domain
    from app.afs.domains.delivery import MOVES
    from app.render.motion import Table, study_camera

    assert "directions" not in {f.name for f in fields(RenderSettings)}
    delivery, vase = load_domain("delivery"), load_domain("vase")
    sides = DeliveryScene.board_sides(delivery, RenderSettings())
    assert sorted(sides.values()) == ["bottom-left", "bottom-right", "top-left", "top-right"]
    table = Table(delivery.meta)
    camera = study_camera(table, RenderSettings())
    w, h = table.width, table.height
    # A side's cells: those its move leaves the grid from (the domain's own moves).
    rows = {name: [(x, y) for x in range(w) for y in range(h)
                   if not (0 <= x + dx < w and 0 <= y + dy < h)]
            for name, (dx, dy) in zip(delivery.action_names, MOVES, strict=False)}
    middle = camera.pixels(np.array([(*table.centre(x, y), 0.0) for x in range(w)
                                     for y in range(h)])).mean(axis=0)
    for side, cells in rows.items():
        x, y = camera.pixels(np.array([(*table.centre(*c), 0.0) for c in cells])).mean(
            axis=0) - middle
        assert sides[side] == f"{'top' if y < 0 else 'bottom'}-{'left' if x < 0 else 'right'}"
    assert GridRenderer.board_sides(vase, RenderSettings()) == {}
