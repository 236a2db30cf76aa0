"""What every clip renderer shares: settings, requests, keys and frame timing.

A move clip shows one *step* ``(state, action, next_state)`` of a domain: a still of ``state``,
the motion, and a still of where it ends. A still shows a state (or how a step ends, or a cell
up close). Renderers turn requests into RGB frames; :mod:`app.render.encode` encodes them and
:mod:`app.render.clips` stores them. Everything here is deterministic: the same request, scene
and settings give the same bytes.
"""

from __future__ import annotations

import hashlib
import json
import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Hashable, Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from app.afs.domains.base import TabularMDP

if TYPE_CHECKING:  # the renderers draw; a server process that serves clips imports no PIL
    from PIL import ImageDraw

#: Bumped whenever a renderer draws differently, so cached clips of an older look are not served.
RENDERER_VERSION = "3"  # 3: no words on the board (the page prints them beside it)


@dataclass(frozen=True)
class RenderSettings:
    """How clips are drawn and encoded; part of every cache key.

    Attributes
    ----------
    width, height : int
        Frame size in pixels (640 x 480 by default: the participant's page never shows a clip
        larger than that at 1280 x 800).
    move_frames : int
        Frames of motion in one step (the still frames before and after are extra). Motion
        eases in and out; the frames are spaced evenly along the way, not in time, so each
        moves things as far as the next and the slow start and end get longer frames instead
        of more of them (:meth:`Renderer.frame_times`).
    motion_ms : int
        How long the motion of a step takes.
    start_ms, end_ms : int
        Display time of the still before a clip's motion and of the still at its end (the
        pause before the clip loops). Every clip of a renderer lasts the same, whatever it
        shows, so its length says nothing about a side effect.
    quality : int
        Lossy WebP quality (0-100) of clips and stills.
    effort : int
        WebP encoder effort (0 fastest - 6 smallest).
    highlight_side_effects : bool
        Mark a collision (delivery: the struck obstacle turns red and its cell is outlined) or
        an NSE (grid domains: a red cross on the cell) in colour. Off by default: a colour cue
        would tell the participant the answer.
    arrows : bool
        Draw the white dotted arrow of a move (the paper's interface shows one).

    Nothing in a picture is written in a language: the words saying which side of a board
    seen corner-on is which (:meth:`Renderer.board_sides`) are the page's, so one set of clips
    serves a study in any language.
    """

    width: int = 640
    height: int = 480
    move_frames: int = 11
    motion_ms: int = 1000
    start_ms: int = 600
    end_ms: int = 1300
    quality: int = 85
    effort: int = 1
    highlight_side_effects: bool = False
    arrows: bool = True

    def __post_init__(self) -> None:
        if self.width < 16 or self.height < 16:
            raise ValueError(f"frames must be at least 16 x 16 pixels, got "
                             f"{self.width} x {self.height}")
        if self.move_frames < 2:
            raise ValueError(f"move_frames must be at least 2, got {self.move_frames}")
        if not 0 <= self.quality <= 100:
            raise ValueError(f"quality must be in 0..100, got {self.quality}")
        if not 0 <= self.effort <= 6:
            raise ValueError(f"effort must be in 0..6, got {self.effort}")
        if min(self.start_ms, self.end_ms) < 10 or self.motion_ms < 20 * self.move_frames:
            raise ValueError("display times must be at least 10 ms and motion frames 20 ms "
                             "on average (browsers slow down shorter frames)")

    @property
    def clip_ms(self) -> int:
        """How long one clip plays before it loops."""
        return self.start_ms + self.motion_ms + self.end_ms


def render_settings(highlight_side_effects: bool = False, **options: Any) -> RenderSettings:
    """The render settings of a study, the same for ``afs-study render`` and a server: the
    defaults with the study's ``highlight_side_effects`` (its protocol's
    ``queries.highlight_side_effects``), overridden by ``options`` (RenderSettings fields)."""
    return RenderSettings(**{"highlight_side_effects": bool(highlight_side_effects),
                             **options})


class Step(NamedTuple):
    """One transition shown in a clip: ``action`` taken in ``state`` leads to ``next_state``."""

    state: int
    action: int
    next_state: int


#: What a cached file can show: a move, a state, the last frame of a move, a cell up close.
REQUEST_KINDS = ("move", "still", "end", "closeup")


@dataclass(frozen=True)
class ClipRequest:
    """A picture to render: the clip of a move, or a still.

    Build one with :meth:`move`, :meth:`still`, :meth:`end` or :meth:`closeup`; ``kind`` and
    ``values`` are what the cache key is made of.

    Attributes
    ----------
    kind : str
        ``"move"`` (an animated clip of one step), ``"still"`` (a state), ``"end"`` (the last
        frame of a step, where it differs from the next state's still: a struck obstacle lying
        where it fell) or ``"closeup"`` (a cell of the table up close, for tutorials).
    values : tuple of int
        ``(state, action, next_state)`` for a move or an end, ``(state,)`` for a still,
        ``(x, y)`` for a close-up.
    """

    kind: str
    values: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in REQUEST_KINDS:
            raise ValueError(f"unknown clip kind {self.kind!r}")
        object.__setattr__(self, "values", tuple(int(v) for v in self.values))

    @property
    def step(self) -> Step:
        """The step of a move or an end."""
        if self.kind not in ("move", "end"):
            raise ValueError(f"a {self.kind} request has no step")
        return Step(*self.values)

    @property
    def animated(self) -> bool:
        """Whether the file is an animation (a move) rather than a still."""
        return self.kind == "move"

    @classmethod
    def move(cls, mdp: TabularMDP, state: int, action: int | str,
             next_state: int | None = None) -> ClipRequest:
        """The clip of ``action`` (index or name) in ``state``.

        ``next_state`` defaults to where the action is meant to lead
        (:meth:`TabularMDP.intended_next_state`); pass another successor to show a slip.
        """
        return cls("move", _checked_step(mdp, state, action, next_state))

    @classmethod
    def end(cls, mdp: TabularMDP, state: int, action: int | str,
            next_state: int | None = None) -> ClipRequest:
        """The last frame of the clip of a step (see :meth:`move`)."""
        return cls("end", _checked_step(mdp, state, action, next_state))

    @classmethod
    def still(cls, mdp: TabularMDP, state: int) -> ClipRequest:
        """A picture of ``state``."""
        if not 0 <= int(state) < mdp.n_states:
            raise ValueError(f"{mdp.name}: no state {state} (there are {mdp.n_states})")
        return cls("still", (int(state),))

    @classmethod
    def closeup(cls, cell: tuple[int, int]) -> ClipRequest:
        """A cell of the table up close."""
        return cls("closeup", tuple(cell))

    def label(self, mdp: TabularMDP) -> str:
        """A short readable part of the file name, e.g. ``m22-down-30``."""
        if self.kind in ("move", "end"):
            s, a, n = self.values
            return f"{self.kind[0]}{s}-{mdp.action_names[a]}-{n}"
        if self.kind == "still":
            return f"s{self.values[0]}"
        return "c{}-{}".format(*self.values)


def _checked_step(mdp: TabularMDP, state: int, action: int | str,
                  next_state: int | None) -> tuple[int, int, int]:
    check_step(mdp, state, action)
    a = mdp.action_index(action) if isinstance(action, str) else int(action)
    if next_state is None:
        next_state = mdp.intended_next_state(state, a)
    elif mdp.probs[state, a, mdp.next_states[state, a] == next_state].sum() <= 0:
        raise ValueError(f"{mdp.name}: state {next_state} cannot follow action "
                         f"{mdp.action_names[a]!r} in state {state}")
    return int(state), a, int(next_state)


def check_step(mdp: TabularMDP, state: int, action: int | str) -> None:
    """Raise ``ValueError`` unless ``action`` is a valid action of ``state`` in ``mdp``."""
    if not 0 <= int(state) < mdp.n_states:
        raise ValueError(f"{mdp.name}: no state {state} (there are {mdp.n_states})")
    a = mdp.action_index(action) if isinstance(action, str) else int(action)
    if not 0 <= a < mdp.n_actions or not mdp.valid_actions[state, a]:
        name = mdp.action_names[a] if 0 <= a < mdp.n_actions else a
        raise ValueError(f"{mdp.name}: action {name!r} is not valid in state {state}")


class Renderer(ABC):
    """Draws the steps and states of one domain instance.

    Parameters
    ----------
    mdp : TabularMDP
        The domain instance; its layout data (``mdp.meta``) decides the scene.
    settings : RenderSettings, optional
        Frame size, timing, encoding, highlighting.
    """

    #: Domains this renderer can draw.
    domains: tuple[str, ...] = ()

    def __init__(self, mdp: TabularMDP, settings: RenderSettings | None = None) -> None:
        if mdp.name not in self.domains:
            raise ValueError(f"{type(self).__name__} draws {list(self.domains)}, not "
                             f"{mdp.name!r}")
        self.mdp = mdp
        self.settings = RenderSettings() if settings is None else settings
        self.frames_rendered = 0

    @property
    def scene_key(self) -> str:
        """Hash of what the scene is built from: renderer, domain and its layout data."""
        return scene_key(self.mdp, type(self).__name__)

    @abstractmethod
    def still(self, state: int) -> np.ndarray:
        """The scene in ``state``, shape (height, width, 3), uint8."""

    @abstractmethod
    def step_frames(self, step: Step) -> list[np.ndarray]:
        """Frames of one step at :meth:`frame_times`: a still of ``step.state``, the motion,
        and how the step ends (``step.next_state``, plus any collision it caused)."""

    def frame_times(self) -> list[float]:
        """Times (0..1 of a step) of its frames: the start, ``move_frames`` frames, the end.

        Motion follows :func:`smoothstep`, so frames at evenly spaced progress ``u`` are at
        times ``smoothstep⁻¹(u)``: every frame moves things equally far, and the slow start
        and end show for longer. Symmetric, so a step backwards is the same frames reversed.
        """
        return frame_times(self.settings)

    @staticmethod
    def frame_durations(settings: RenderSettings) -> list[int]:
        """Display time (ms) of each frame of a move clip: the first frame until the second is
        due plus ``start_ms``, each motion frame until the next, the last ``end_ms``. The same
        for every move of every renderer."""
        ends = [round(t * settings.motion_ms) for t in frame_times(settings)[1:]]
        middle = [b - a for a, b in zip(ends, ends[1:], strict=False)]
        return [settings.start_ms + ends[0], *middle, settings.end_ms]

    @classmethod
    def grouping(cls, mdp: TabularMDP) -> Callable[[ClipRequest], Hashable]:
        """A function giving requests that share frames the same key, so pre-rendering hands
        them to one process together (by default every request is on its own)."""
        return lambda request: request

    @classmethod
    def board_sides(cls, mdp: TabularMDP, settings: RenderSettings) -> dict[str, str]:
        """For a board seen at an angle, the corner of the picture (``top-left``, ...) where
        each side lies, by the move towards it (``up``, ...): the page writes the side's name
        there, beside the picture. Empty where up is up (a top-down picture)."""
        return {}

    @classmethod
    def ends_apart(cls, mdp: TabularMDP, step: Step) -> bool:
        """Whether the last frame of ``step`` differs from the still of its next state (then
        the step has an ``end`` still of its own). Computed from the domain, without drawing."""
        return False

    def move_frames(self, state: int, action: int | str,
                    next_state: int | None = None) -> Frames:
        """Timed frames of one move: the still, the motion, and the final pause."""
        step = ClipRequest.move(self.mdp, state, action, next_state).step
        return Frames(self.step_frames(step), self.frame_durations(self.settings))

    def picture(self, request: ClipRequest) -> Frames:
        """The frames of a request: a whole clip for a move, one frame for a still."""
        if request.kind == "move":
            return Frames(self.step_frames(request.step), self.frame_durations(self.settings))
        if request.kind == "end":
            image = self.step_frames(request.step)[-1]
        elif request.kind == "still":
            image = self.still(request.values[0])
        else:
            image = self.closeup(request.values)
        return Frames([image], [0])

    def closeup(self, cell: tuple[int, ...]) -> np.ndarray:
        """A cell of the table up close (renderers of 3-D scenes draw one)."""
        raise NotImplementedError(f"{type(self).__name__} draws no close-ups")

    def close(self) -> None:  # noqa: B027 - a renderer without resources has nothing to do
        """Release what the renderer holds (nothing by default)."""

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def scene_key(mdp: TabularMDP, renderer: str) -> str:
    """A short hash of ``renderer``, the domain's name and its layout (``mdp.meta``)."""
    blob = json.dumps({"renderer": renderer, "domain": mdp.name, "meta": mdp.meta,
                       "n_states": mdp.n_states, "actions": list(mdp.action_names)},
                      sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def settings_key(scene: str, settings: RenderSettings) -> str:
    """The part of every clip key shared by one scene drawn with one set of settings."""
    return json.dumps({"version": RENDERER_VERSION, "scene": scene,
                       "settings": asdict(settings)}, sort_keys=True)


def clip_key(prefix: str, request: ClipRequest) -> str:
    """The cache key of a picture: :func:`settings_key` and the request."""
    blob = f"{prefix}|{request.kind}|{','.join(map(str, request.values))}"
    return hashlib.sha256(blob.encode()).hexdigest()


@dataclass
class Frames:
    """Frames of a clip with how long each is shown (a still has one frame)."""

    images: list[np.ndarray]
    durations: list[int]


def smoothstep(t: float) -> float:
    """Ease-in-out of t in [0, 1]: motion starts and stops gently."""
    t = min(max(t, 0.0), 1.0)
    return t * t * (3.0 - 2.0 * t)


def smoothstep_inverse(u: float) -> float:
    """The time at which :func:`smoothstep` reaches ``u`` (in [0, 1])."""
    u = min(max(u, 0.0), 1.0)
    return 0.5 - math.sin(math.asin(1.0 - 2.0 * u) / 3.0)


def frame_times(settings: RenderSettings) -> list[float]:
    """See :meth:`Renderer.frame_times`."""
    n = settings.move_frames
    inner = [smoothstep_inverse(i / (n + 1)) for i in range(1, n + 1)]
    return [0.0, *inner, 1.0]


def draw_dotted_arrow(draw: ImageDraw.ImageDraw, start: Sequence[float], end: Sequence[float],
                      size: float) -> None:
    """Draw the white dotted arrow of a move from ``start`` to ``end`` (pixels).

    ``size`` is the radius of a dot; the dots and the head are outlined in dark grey so the
    arrow shows on light and dark floors alike.
    """
    start_, end_ = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    length = float(np.hypot(*(end_ - start_)))
    if length < 1:
        return
    unit = (end_ - start_) / length
    head = end_ - unit * size * 3.2
    spacing = size * 2.8
    for k in range(max(1, int((length - size * 3.2) // spacing) + 1)):
        x, y = start_ + unit * k * spacing
        draw.ellipse((x - size, y - size, x + size, y + size), fill=_WHITE, outline=_OUTLINE)
    normal = np.array([-unit[1], unit[0]]) * size * 2.6
    draw.polygon([tuple(end_), tuple(head + normal), tuple(head - normal)], fill=_WHITE,
                 outline=_OUTLINE)


_WHITE, _OUTLINE = (255, 255, 255), (40, 40, 40)
