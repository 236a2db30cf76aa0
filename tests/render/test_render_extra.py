"""Without PyBullet (the ``render`` extra), a server still serves pre-rendered delivery clips;
only drawing needs it, and then says how to install it."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

WITHOUT_PYBULLET = textwrap.dedent("""
    import sys
    sys.modules["pybullet"] = sys.modules["pybullet_data"] = None  # imports of them fail

    from app.afs.domains import load_domain
    from app.render import ClipCache, RenderSettings, renderer_class

    mdp = load_domain("delivery")
    assert renderer_class(mdp).__name__ == "DeliveryScene"
    cache = ClipCache(sys.argv[1])
    assert cache.namer(mdp).scene  # clip names, as serving needs them
    assert cache.index(mdp) is None  # nothing rendered: no index, and nothing drawn
    try:
        renderer_class(mdp)(mdp, RenderSettings(width=32, height=24))
    except ImportError as exc:
        assert "afs-study[render]" in str(exc), exc
    else:
        raise AssertionError("a delivery scene was drawn without PyBullet")
    print("ok")
""")


def test_serving_needs_no_pybullet_and_drawing_names_the_extra(tmp_path: Path) -> None:
    result = subprocess.run([sys.executable, "-c", WITHOUT_PYBULLET, str(tmp_path)], cwd=ROOT,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "ok"
