"""Pre-rendering: draw every picture a study can show into the clip cache.

This is the only place pictures are rendered (``afs-study render`` and ``make serve`` call it);
a server only looks them up (:meth:`app.render.clips.ClipCache.index`). Pictures already on
disk are kept, so an interrupted run resumes. Requests are handed out in groups that share
their frames (:meth:`Renderer.group`: a move and its way back, the same move with other objects
already delivered, a move and its end still), so each group is drawn by one process in one go.
"""

from __future__ import annotations

import time
from collections.abc import Hashable, Iterable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

from app.afs.domains.base import TabularMDP
from app.render.base import ClipRequest, Renderer, RenderSettings
from app.render.clips import DEFAULT_CACHE_DIR, ClipCache, clip_requests, make_renderer
from app.render.encode import encode


@dataclass(frozen=True)
class PrerenderReport:
    """What :func:`prerender` did."""

    total: int
    rendered: int
    cached: int
    seconds: float
    folder: Path

    def __str__(self) -> str:
        rate = f", {self.seconds / self.rendered * 1000:.0f} ms per picture" \
            if self.rendered else ""
        return (f"{self.total} pictures: {self.rendered} rendered, {self.cached} already "
                f"cached, in {self.seconds:.1f} s{rate} -> {self.folder}")


def prerender(mdp: TabularMDP, cache: ClipCache | str | Path = DEFAULT_CACHE_DIR,
              requests: Iterable[ClipRequest] | None = None, *,
              settings: RenderSettings | None = None, jobs: int = 1,
              progress: bool = True) -> PrerenderReport:
    """Render every requested picture that is not on disk yet.

    Parameters
    ----------
    mdp : TabularMDP
        The domain instance.
    cache : ClipCache, str or Path
        Where the pictures go.
    requests : iterable of ClipRequest, optional
        The pictures; :func:`app.render.clips.clip_requests` ``(mdp)`` (everything
        :meth:`ClipCache.index` needs) when omitted.
    settings : RenderSettings, optional
        Render settings (part of every name).
    jobs : int, default 1
        Processes that render in parallel (each builds its own scene).
    progress : bool, default True
        Show a tqdm progress bar.

    Returns
    -------
    PrerenderReport
    """
    from tqdm import tqdm  # here: the server processes, which import this module, never draw

    cache = cache if isinstance(cache, ClipCache) else ClipCache(cache)
    settings = RenderSettings() if settings is None else settings
    requests = clip_requests(mdp) if requests is None else list(dict.fromkeys(requests))
    start = time.perf_counter()
    missing = cache.missing(mdp, requests, settings)
    folder = cache.root / cache.namer(mdp, settings).scene
    bar = tqdm(total=len(requests), initial=len(requests) - len(missing), unit="picture",
               desc=f"{mdp.name} clips", disable=not progress)
    try:
        if missing:
            groups = _groups(mdp, settings, missing)
            if jobs > 1 and len(groups) > 1:
                # Spawned workers: a forked child would share the parent's PyBullet state.
                with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn"),
                                         initializer=_start_worker,
                                         initargs=(mdp, settings, str(cache.root))) as pool:
                    for done in pool.map(_render_in_worker, groups, chunksize=1):
                        bar.update(done)
            else:
                with make_renderer(mdp, settings) as renderer:
                    for group in groups:
                        bar.update(render_group(renderer, cache, group))
    finally:
        bar.close()
    return PrerenderReport(total=len(requests), rendered=len(missing),
                           cached=len(requests) - len(missing),
                           seconds=time.perf_counter() - start, folder=folder)


def prerender_domain(mdp: TabularMDP, cache_dir: str | Path = DEFAULT_CACHE_DIR, *,
                     settings: RenderSettings | None = None, jobs: int = 1,
                     progress: bool = True) -> PrerenderReport:
    """Pre-render everything a study of ``mdp`` can show into ``cache_dir``."""
    return prerender(mdp, ClipCache(cache_dir), settings=settings, jobs=jobs,
                     progress=progress)


def render_group(renderer: Renderer, cache: ClipCache, group: list[ClipRequest]) -> int:
    """Render, encode and store a group of requests with one renderer; how many."""
    namer = cache.namer(renderer.mdp, renderer.settings)
    for request in group:
        cache.store(namer(request), encode(renderer.picture(request), renderer.settings))
    return len(group)


def _groups(mdp: TabularMDP, settings: RenderSettings,
            requests: list[ClipRequest]) -> list[list[ClipRequest]]:
    """Requests in groups that share frames, the largest first (so the processes finish
    together)."""
    from app.render.clips import renderer_class

    key = renderer_class(mdp).grouping(mdp)
    groups: dict[Hashable, list[ClipRequest]] = {}
    for request in requests:
        groups.setdefault(key(request), []).append(request)
    for group in groups.values():  # a move before its end still, which reuses its frames
        group.sort(key=lambda r: (r.kind != "move", r.kind, r.values))
    return sorted(groups.values(), key=lambda g: (-len(g), g[0].kind, g[0].values))


_WORKER: dict[str, object] = {}


def _start_worker(mdp: TabularMDP, settings: RenderSettings, root: str) -> None:
    _WORKER["renderer"] = make_renderer(mdp, settings)
    _WORKER["cache"] = ClipCache(root)


def _render_in_worker(group: list[ClipRequest]) -> int:
    cache, renderer = _WORKER["cache"], _WORKER["renderer"]
    assert isinstance(cache, ClipCache) and isinstance(renderer, Renderer)
    return render_group(renderer, cache, group)
