"""``afs-study render --protocol``: every picture of a study's domain lands in the cache, and
``app.render`` keeps to its imports."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import app.render
from app.cli import main
from app.config import Settings
from app.render import ClipCache, RenderSettings, move_steps, render_settings
from app.study.protocol import load_protocol

SMALL = ["--width", "64", "--height", "48"]


def test_render_protocol_covers_every_move_of_its_domain(tmp_path, capsys):
    args = ["render", "--protocol", "vase_pilot", "--cache-dir", str(tmp_path), *SMALL,
            "--no-progress"]
    assert main(args) == 0
    mdp = load_protocol("vase_pilot").domain.load()
    index = ClipCache(tmp_path).index(mdp, RenderSettings(width=64, height=48))
    assert index is not None and len(index.outcomes) == len(move_steps(mdp)) > 0
    files = sorted(tmp_path.rglob("*.webp"))
    assert main(args) == 0  # a second run renders nothing new
    assert "0 rendered" in capsys.readouterr().out.splitlines()[-2]
    assert sorted(tmp_path.rglob("*.webp")) == files


def test_clip_settings_default_to_the_renderers_defaults():
    assert render_settings(**Settings().clip_options()) == RenderSettings()


def test_render_draws_clips_of_the_clip_settings(tmp_path, monkeypatch: pytest.MonkeyPatch):
    """``AFS_CLIP_*`` set the size and frames the command draws (a server with the same
    settings looks for exactly these names); ``--width`` still wins over the setting."""
    for name, value in {"WIDTH": "64", "HEIGHT": "48", "MOVE_FRAMES": "2"}.items():
        monkeypatch.setenv(f"AFS_CLIP_{name}", value)
    args = ["render", "--protocol", "vase_pilot", "--cache-dir", str(tmp_path), "--no-progress"]
    assert main(args) == 0
    mdp = load_protocol("vase_pilot").domain.load()
    cache = ClipCache(tmp_path)
    assert cache.index(mdp, RenderSettings(width=64, height=48, move_frames=2)) is not None
    assert cache.index(mdp, RenderSettings(width=64, height=48)) is None  # other frames
    assert cache.index(mdp, render_settings(**Settings().clip_options())) is not None
    assert main([*args, "--width", "80"]) == 0
    assert cache.index(mdp, RenderSettings(width=80, height=48, move_frames=2)) is not None


def test_app_render_imports_app_afs_and_libraries_only():
    """No web, database or server settings in the renderer; the command module may read a
    protocol and the data folder setting, inside the function that runs the command."""
    folder = Path(app.render.__file__).parent
    for path in folder.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("app"):
                module = node.module
                allowed = module.startswith(("app.afs", "app.render"))
                if path.name == "command.py" and module in ("app.study.protocol", "app.config"):
                    allowed = node.col_offset > 0  # inside a function, not at import time
                assert allowed, f"{path.name} imports {module}"
            if isinstance(node, ast.Import):
                assert not any(a.name.startswith("app.") and not a.name.startswith(
                    ("app.afs", "app.render")) for a in node.names), path.name
