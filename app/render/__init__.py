"""Robot clips for the study's pages: PyBullet scenes of the delivery task, top-down 2-D clips of
the grid domains, pre-rendering into a clip cache on disk, and an index for serving them.

Imports :mod:`app.afs` and libraries only (no web, no database, no server settings); the
``afs-study render`` command module also reads a study protocol and the data folder setting.

```python
from app.afs.domains import load_domain
from app.render import ClipCache, RenderSettings, prerender

mdp = load_domain("delivery")
prerender(mdp, "var/clips", jobs=2)              # the only place anything is rendered
index = ClipCache("var/clips").index(mdp)        # None unless every picture is on disk
clip = index.move(22, "down")                    # ClipInfo(name, duration_ms, still)
path = ClipCache("var/clips").file(clip.name)    # a file to serve, or None
```
"""

from app.render.base import (
    RENDERER_VERSION,
    ClipRequest,
    Frames,
    Renderer,
    RenderSettings,
    Step,
    render_settings,
)
from app.render.clips import (
    DEFAULT_CACHE_DIR,
    ClipCache,
    ClipIndex,
    ClipInfo,
    TutorialClip,
    clip_requests,
    make_renderer,
    move_steps,
    policy_rollout,
    reference_policies,
    renderer_class,
)
from app.render.encode import MEDIA_TYPE, decode, encode
from app.render.prerender import PrerenderReport, prerender, prerender_domain
from app.render.tutorial import TutorialExample, tutorial_examples

__all__ = [
    "DEFAULT_CACHE_DIR", "MEDIA_TYPE", "RENDERER_VERSION", "ClipCache", "ClipIndex", "ClipInfo",
    "ClipRequest", "Frames", "PrerenderReport", "RenderSettings", "Renderer", "Step",
    "TutorialClip", "TutorialExample", "clip_requests", "decode", "encode", "make_renderer",
    "move_steps", "policy_rollout", "prerender", "prerender_domain", "reference_policies",
    "render_settings", "renderer_class", "tutorial_examples",
]
