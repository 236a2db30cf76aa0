"""Robot clips for the participant's pages, served from the clip cache (``app.render``).

``/clips/{study_id}/{state}/{action}.gif`` is the clip of one move, and
``/clips/{study_id}/rollout/{steps}.gif`` the clip of a rollout, its steps written as
``state.action.next_state`` joined by ``-``. Clips are pre-rendered by ``afs-study render``; a
query's view carries a clip's address only when the clip is in the cache (otherwise the page
draws its own picture of the grid), so a participant never waits on a render. A request for a
clip that is not cached (the cache was cleared since) renders it, as a fallback.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from fastapi import APIRouter, HTTPException, Request, status
from fastapi.responses import FileResponse, Response

from app.afs.domains.base import TabularMDP
from app.api import service
from app.api.deps import RuntimeDep, SessionDep
from app.db.models import Study
from app.render import ClipCache, ClipRequest, Step
from app.study.protocol import protocol_from_dict

router = APIRouter(prefix="/clips", tags=["clips"], include_in_schema=False)

#: A clip's bytes never change under its address while the renderer stays the same; a day of
#: caching, revalidated by ETag afterwards, survives a re-render with a new look.
CACHE_CONTROL = "public, max-age=86400"
#: Longer rollouts (a policy that wanders) are shown by the page's own animation.
MAX_ROLLOUT_STEPS = 60


def clip_url_factory(cache: ClipCache) -> Callable[[Study], Callable[[Any, str], str | None]]:
    """``Runtime.clip_url``: per study, ``(state, action) -> address`` of a cached clip or None.

    For a rollout the first argument is its steps, ``[(state, action, next_state), ...]``, and
    the action is ``"rollout"``; its clip is put together from move clips, so it has an address
    when every one of them is cached.
    """

    def for_study(study: Study) -> Callable[[Any, str], str | None]:
        study_id = study.id
        mdp = protocol_from_dict(study.protocol, source=study.protocol_name).domain.load()
        # Where each move clip's file would be: working it out hashes the scene, far dearer
        # than the stat that then says whether the clip has been rendered.
        paths: dict[tuple[int, str], Path] = {}

        def url(state: Any, action: str) -> str | None:
            if action == "rollout":
                steps = [Step(*map(int, s)) for s in state or ()]
                if not steps or len(steps) > MAX_ROLLOUT_STEPS:
                    return None
                request = ClipRequest.rollout(steps)
                ready = cache.lookup(mdp, request) is not None or all(
                    cache.lookup(mdp, ClipRequest((s,))) is not None for s in steps)
                path = "-".join(f"{s.state}.{s.action}.{s.next_state}" for s in steps)
                return f"/clips/{study_id}/rollout/{path}.gif" if ready else None
            key = (int(state), action)
            if key not in paths:
                paths[key] = cache.path(mdp, ClipRequest.move(mdp, key[0], action))
            return f"/clips/{study_id}/{key[0]}/{action}.gif" if paths[key].is_file() else None

        return url

    return for_study


def _mdp(db, runtime, study_id: int) -> TabularMDP:
    try:
        study = service.get_study(db, study_id)
    except service.NotFoundError as exc:
        raise HTTPException(status.HTTP_404_NOT_FOUND, str(exc)) from None
    return runtime.context(study).mdp


def _serve(request: Request, mdp: TabularMDP, clip: ClipRequest) -> Response:
    cache: ClipCache = request.app.state.clip_cache
    path = cache.clip(mdp, clip)  # a cache hit is a stat; a miss renders (fallback)
    # The file's name holds the key of what it shows and how it was drawn.
    headers = {"Cache-Control": CACHE_CONTROL, "ETag": f'"{path.stem}"'}
    if headers["ETag"] in request.headers.get("if-none-match", ""):
        return Response(status_code=status.HTTP_304_NOT_MODIFIED, headers=headers)
    return FileResponse(path, media_type="image/gif", headers=headers)


def _rollout_steps(mdp: TabularMDP, text: str) -> Sequence[Step]:
    steps = []
    try:
        for part in text.split("-"):
            state, action, next_state = (int(v) for v in part.split("."))
            steps.append(ClipRequest.move(mdp, state, action, next_state).steps[0])
    except ValueError as exc:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no such rollout: {exc}") from None
    if len(steps) > MAX_ROLLOUT_STEPS:
        raise HTTPException(status.HTTP_404_NOT_FOUND, "rollout too long for a clip")
    return steps


@router.get("/{study_id}/rollout/{steps}.gif")
def rollout_clip(study_id: int, steps: str, request: Request, db: SessionDep,
                 runtime: RuntimeDep) -> Response:
    mdp = _mdp(db, runtime, study_id)
    return _serve(request, mdp, ClipRequest.rollout(_rollout_steps(mdp, steps)))


@router.get("/{study_id}/{state}/{action}.gif")
def move_clip(study_id: int, state: int, action: str, request: Request, db: SessionDep,
              runtime: RuntimeDep) -> Response:
    mdp = _mdp(db, runtime, study_id)
    try:
        clip = ClipRequest.move(mdp, state, action)
    except ValueError as exc:
        raise HTTPException(status.HTTP_404_NOT_FOUND, str(exc)) from None
    return _serve(request, mdp, clip)
