"""Clips on disk for serving: every picture a study can show, looked up by name, never rendered
on a lookup.

Rendering happens only in :mod:`app.render.prerender` (``afs-study render``). A server asks
:meth:`ClipCache.index` once per study: it returns a :class:`ClipIndex` (plain data: the file
of every move clip, state still and tutorial picture, with media type, frame size and
durations) when *every* picture the study can show is on disk, and None otherwise, so a study
shows either its clips everywhere or the page's own drawing everywhere, never a mix. Files are
then served by name through :meth:`ClipCache.file`, which accepts only names of the cache's
own form that exist, so a request can neither reach another file nor make one.

A file's name is ``<scene>-<label>-<key>.webp``: the scene's hash (renderer, domain, layout),
a readable label (``m22-down-30`` is the move ``down`` from state 22 to state 30, ``s22`` the
still of state 22, ``e...`` how a move ends, ``c2-2`` cell (2, 2) up close) and 16 hex digits
of the picture's key (scene, request, render settings, renderer version). The bytes under a
name never change, so a server may let browsers keep them for good.
"""

from __future__ import annotations

import os
import re
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from app.afs.domains.base import TabularMDP
from app.afs.planning import plan
from app.render.base import (
    ClipRequest,
    Renderer,
    RenderSettings,
    Step,
    clip_key,
    scene_key,
    settings_key,
)
from app.render.encode import EXTENSION, MEDIA_TYPE
from app.render.publish import published_names
from app.render.tutorial import TutorialExample, tutorial_examples

DEFAULT_CACHE_DIR = Path("var/clips")
#: The only names :meth:`ClipCache.file` serves.
NAME_PATTERN = re.compile(r"([0-9a-f]{16})-[a-z0-9-]{1,48}-[0-9a-f]{16}\." + EXTENSION)


def renderer_class(mdp: TabularMDP) -> type[Renderer]:
    """The renderer that draws ``mdp``: the PyBullet arm for delivery, top-down for grids."""
    from app.render.delivery import DeliveryScene
    from app.render.topdown import GridRenderer

    for cls in (DeliveryScene, GridRenderer):
        if mdp.name in cls.domains:
            return cls
    raise ValueError(f"no renderer draws the domain {mdp.name!r}")


def make_renderer(mdp: TabularMDP, settings: RenderSettings | None = None) -> Renderer:
    """A renderer for ``mdp`` (close it, or use it in a ``with`` block, when done)."""
    return renderer_class(mdp)(mdp, settings)


# -- what a study can show ---------------------------------------------------------------------
def move_steps(mdp: TabularMDP) -> list[Step]:
    """Every step a study can show: each valid action of each non-goal state, to each of its
    successors (queries show the intended one; a rollout of a slippery grid domain may show
    any)."""
    steps = []
    for s in np.flatnonzero(~mdp.goal):
        for a in np.flatnonzero(mdp.valid_actions[s]):
            successors = mdp.next_states[s, a][mdp.probs[s, a] > 0]
            for n in dict.fromkeys(int(v) for v in successors):
                steps.append(Step(int(s), int(a), n))
    return steps


def clip_requests(mdp: TabularMDP) -> list[ClipRequest]:
    """Every picture :meth:`ClipCache.index` needs: a clip of every step of
    :func:`move_steps`, the end still of the steps whose last frame is not their next state's
    still, a still of every state, and the tutorial's pictures; no duplicates."""
    cls = renderer_class(mdp)
    steps = move_steps(mdp)
    requests = [ClipRequest("move", s) for s in steps]
    requests += [ClipRequest("end", s) for s in steps if cls.ends_apart(mdp, s)]
    requests += [ClipRequest("still", (s,)) for s in range(mdp.n_states)]
    requests += [example.request for example in tutorial_examples(mdp)]
    return list(dict.fromkeys(requests))


def policy_rollout(mdp: TabularMDP, policy: Sequence[int] | np.ndarray,
                   start: int | None = None, max_steps: int | None = None) -> tuple[Step, ...]:
    """The steps of a policy from ``start`` along the intended successors.

    Stops at a goal state, after the step that returns to a state already visited (the policy
    loops), or after ``max_steps`` steps (default: the number of states). The page plays a
    rollout as the move clips of its steps (:meth:`ClipIndex.rollout`).

    Parameters
    ----------
    mdp : TabularMDP
        The domain.
    policy : array of int, shape (S,)
        Action of each state.
    start : int, optional
        First state; the domain's start state when omitted.
    max_steps : int, optional
        Step limit.

    Returns
    -------
    tuple of Step
    """
    policy = np.asarray(policy, dtype=np.int64)
    if policy.shape != (mdp.n_states,):
        raise ValueError(f"policy has shape {policy.shape}, expected ({mdp.n_states},)")
    state = mdp.start_state if start is None else int(start)
    limit = mdp.n_states if max_steps is None else max_steps
    steps: list[Step] = []
    seen = {state}
    while not mdp.goal[state] and len(steps) < limit:
        action = int(policy[state])
        nxt = mdp.intended_next_state(state, action)
        steps.append(Step(state, action, nxt))
        if nxt in seen:
            break
        seen.add(nxt)
        state = nxt
    return tuple(steps)


def reference_policies(mdp: TabularMDP) -> dict[str, np.ndarray]:
    """Policies whose rollouts make good examples: ``naive`` (the task only, so it causes the
    NSEs it meets) and ``oracle`` (avoids NSEs, knowing the true penalties). A page shows
    either as the clips of :func:`policy_rollout`'s steps."""
    return {"naive": plan(mdp, None).policy, "oracle": plan(mdp, mdp.true_penalty).policy}


# -- the index ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class ClipInfo:
    """One move clip.

    Attributes
    ----------
    name : str
        Its file name (for :meth:`ClipCache.file`).
    duration_ms : int
        How long it plays before it loops.
    still : str
        The file name of a still of its last frame: where the step ends (a struck obstacle
        lying where it fell), to show when a rollout is paused after this step.
    """

    name: str
    duration_ms: int
    still: str


@dataclass(frozen=True)
class TutorialClip:
    """A tutorial picture: a clip (``duration_ms`` > 0) or a still, with its caption."""

    id: str
    caption: str
    name: str
    duration_ms: int
    still: str


@dataclass(frozen=True)
class ClipIndex:
    """Every picture a study of one domain instance can show, all of them on disk.

    Attributes
    ----------
    scene : str
        Hash of what the pictures are drawn from (renderer, domain, layout).
    media_type : str
        Media type of every file (``image/webp``: clips are looping animated WebP).
    width, height : int
        Frame size in pixels of every clip and still.
    moves : mapping of (state, action name) -> ClipInfo
        The clip of each valid action of each non-goal state, to its intended successor.
    outcomes : mapping of (state, action name, next state) -> ClipInfo
        The clip of each step to each successor it can have (a slip in a grid domain); the
        intended ones are the clips of ``moves``.
    stills : mapping of state -> str
        The file name of a still of every state.
    tutorial : tuple of TutorialClip
        Pictures for the tutorials (empty for domains without any).
    sides : mapping of str -> str
        Where the page writes the name of each side of a board seen at an angle: the corner
        of the picture (``top-left``, ...) by the move towards it (``up``, ...); empty for a
        top-down picture (:meth:`Renderer.board_sides`).
    """

    scene: str
    media_type: str
    width: int
    height: int
    moves: Mapping[tuple[int, str], ClipInfo]
    outcomes: Mapping[tuple[int, str, int], ClipInfo]
    stills: Mapping[int, str]
    tutorial: tuple[TutorialClip, ...] = ()
    sides: Mapping[str, str] = field(default_factory=dict)
    _names: frozenset[str] = field(default=frozenset(), repr=False, compare=False)
    #: clip name -> its file in the object store (``app.render.publish``; empty if unpublished).
    published: Mapping[str, str] = field(default_factory=dict, repr=False, compare=False)

    @property
    def names(self) -> frozenset[str]:
        """Every picture's file name."""
        return self._names

    def move(self, state: int, action: str, next_state: int | None = None) -> ClipInfo | None:
        """The clip of ``action`` (a name) in ``state``, to ``next_state`` if given."""
        if next_state is None:
            return self.moves.get((int(state), action))
        return self.outcomes.get((int(state), action, int(next_state)))

    def rollout(self, steps: Iterable[Sequence[Any]], action_names: Sequence[str]
                ) -> list[ClipInfo] | None:
        """The clips of a rollout's steps, in order: ``steps`` are ``(state, action,
        next_state)`` with the action as an index into ``action_names`` or a name. None if a
        step has no clip (it is not a step the domain can take)."""
        clips = []
        for state, action, next_state in steps:
            name = action if isinstance(action, str) else action_names[int(action)]
            clip = self.move(int(state), name, int(next_state))
            if clip is None:
                return None
            clips.append(clip)
        return clips

    def __contains__(self, name: object) -> bool:
        """Whether ``name`` is the file of one of this index's pictures."""
        return name in self._names

    def to_dict(self) -> dict[str, Any]:
        """The index as JSON-ready data (keys ``"state/action"`` and
        ``"state/action/next_state"``)."""
        def info(c: ClipInfo) -> dict[str, Any]:
            return {"name": c.name, "duration_ms": c.duration_ms, "still": c.still}

        return {"scene": self.scene, "media_type": self.media_type, "width": self.width,
                "height": self.height,
                "moves": {f"{s}/{a}": info(c) for (s, a), c in self.moves.items()},
                "outcomes": {f"{s}/{a}/{n}": info(c) for (s, a, n), c in self.outcomes.items()},
                "stills": {str(s): name for s, name in self.stills.items()},
                "tutorial": [vars(t).copy() for t in self.tutorial], "sides": dict(self.sides)}


# -- the cache ---------------------------------------------------------------------------------
class ClipCache:
    """Rendered pictures under ``root``, one WebP file each, in a folder per scene.

    Parameters
    ----------
    root : str or Path
        Folder of the cache, e.g. ``var/clips``. Nothing here creates it or writes to it
        except :meth:`store` (used by pre-rendering).
    """

    def __init__(self, root: str | Path = DEFAULT_CACHE_DIR) -> None:
        self.root = Path(root)

    # -- names (pure) -----------------------------------------------------------------------
    def namer(self, mdp: TabularMDP, settings: RenderSettings | None = None) -> Namer:
        """A function from requests to file names for ``mdp`` drawn with ``settings``."""
        settings = RenderSettings() if settings is None else settings
        return Namer(mdp, scene_key(mdp, renderer_class(mdp).__name__), settings)

    def path_of(self, name: str) -> Path:
        """Where a file of this cache's form lives (whether or not it exists)."""
        match = NAME_PATTERN.fullmatch(name)
        if match is None:
            raise ValueError(f"not a clip name: {name!r}")
        return self.root / match.group(1) / name

    # -- serving ----------------------------------------------------------------------------
    def file(self, name: str) -> Path | None:
        """The file of a picture by its name, or None: the name must have the cache's form
        (so it cannot point anywhere else) and the file must exist. Never renders."""
        if not isinstance(name, str) or NAME_PATTERN.fullmatch(name) is None:
            return None
        path = self.path_of(name)
        return path if path.is_file() else None

    def index(self, mdp: TabularMDP, settings: RenderSettings | None = None,
              published: bool = False) -> ClipIndex | None:
        """Every picture a study of ``mdp`` can show, if all of them are on disk (or, with
        ``published``, in the object store), else None.

        Reads one folder listing (and the scene's ``published.json``, ``app.render.publish``);
        never renders. Pass the study's render settings (e.g.
        ``RenderSettings(highlight_side_effects=True)``): they are part of every name.
        """
        namer = self.namer(mdp, settings)
        folder = self.root / namer.scene
        store = published_names(self, namer.scene)
        try:
            # A picture published to the object store counts as there when the pages load it
            # from the store: such a host needs only the scene's manifest, not the files.
            present = set(os.listdir(folder)) | (set(store) if published else set())
        except OSError:
            return None
        cls, names = renderer_class(mdp), mdp.action_names
        settings = namer.settings
        duration = sum(cls.frame_durations(settings))
        stills = {s: namer(ClipRequest("still", (s,))) for s in range(mdp.n_states)}
        outcomes: dict[tuple[int, str, int], ClipInfo] = {}
        moves: dict[tuple[int, str], ClipInfo] = {}
        for step in move_steps(mdp):
            end = namer(ClipRequest("end", step)) if cls.ends_apart(mdp, step) \
                else stills[step.next_state]
            info = ClipInfo(namer(ClipRequest("move", step)), duration, end)
            outcomes[(step.state, names[step.action], step.next_state)] = info
            if step.next_state == mdp.intended_next_state(step.state, step.action):
                moves[(step.state, names[step.action])] = info
        tutorial = []
        for example in tutorial_examples(mdp):
            name = namer(example.request)
            animated = example.request.animated
            still = stills[example.request.step.next_state] if animated else name
            if animated and cls.ends_apart(mdp, example.request.step):
                still = namer(ClipRequest("end", example.request.step))
            tutorial.append(TutorialClip(example.id, example.caption, name,
                                         duration if animated else 0, still))
        needed = ({c.name for c in outcomes.values()} | {c.still for c in outcomes.values()}
                  | set(stills.values()) | {t.name for t in tutorial} | {t.still for t in tutorial})
        if not needed <= present:
            return None
        return ClipIndex(namer.scene, MEDIA_TYPE, settings.width, settings.height, moves,
                         outcomes, stills, tuple(tutorial), cls.board_sides(mdp, settings),
                         frozenset(needed),
                         {name: store[name] for name in needed if name in store})

    # -- writing (pre-rendering only) -------------------------------------------------------
    def missing(self, mdp: TabularMDP, requests: Iterable[ClipRequest],
                settings: RenderSettings | None = None) -> list[ClipRequest]:
        """The requests whose files are not on disk yet."""
        namer = self.namer(mdp, settings)
        try:
            present = set(os.listdir(self.root / namer.scene))
        except OSError:
            present = set()
        return [r for r in requests if namer(r) not in present]

    def store(self, name: str, data: bytes) -> Path:
        """Write a picture under its name, atomically (a reader never sees half a file, and
        two processes writing the same picture write the same bytes)."""
        path = self.path_of(name)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as file:
                file.write(data)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path


@dataclass(frozen=True)
class Namer:
    """Names the pictures of one domain instance drawn with one set of settings."""

    mdp: TabularMDP
    scene: str
    settings: RenderSettings

    def __post_init__(self) -> None:
        object.__setattr__(self, "_prefix", settings_key(self.scene, self.settings))

    def __call__(self, request: ClipRequest) -> str:
        key = clip_key(self._prefix, request)  # type: ignore[attr-defined]
        return f"{self.scene}-{request.label(self.mdp)}-{key[:16]}.{EXTENSION}"


__all__ = ["DEFAULT_CACHE_DIR", "ClipCache", "ClipIndex", "ClipInfo", "Namer", "TutorialClip",
           "TutorialExample", "clip_requests", "make_renderer", "move_steps", "policy_rollout",
           "reference_policies", "renderer_class"]
