"""What every clip renderer shares: settings, clip requests, frame timing and GIF encoding.

A clip shows one or more *steps* ``(state, action, next_state)`` of a domain. A move clip is one
step: a still of ``state``, the motion, and a still of where it ends. A rollout clip strings the
steps of a policy together. Renderers turn steps into RGB frames; :mod:`app.render.clips` caches
and encodes them. Everything here is deterministic: the same steps, scene and settings give the
same bytes.
"""

from __future__ import annotations

import hashlib
import io
import json
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any, NamedTuple

import numpy as np
from PIL import Image, ImageDraw

from app.afs.domains.base import TabularMDP

#: Bumped whenever a renderer draws differently, so cached clips of an older look are not served.
RENDERER_VERSION = "1"


@dataclass(frozen=True)
class RenderSettings:
    """How clips are drawn; part of every cache key.

    Attributes
    ----------
    width, height : int
        Frame size in pixels.
    move_frames : int
        Frames of motion in one step (the still frames before and after are extra).
    frame_ms : int
        Display time of a motion frame.
    start_ms, end_ms : int
        Display time of the still before a clip's motion and of the still at its end (the
        pause before a browser loops the clip again).
    between_ms : int
        Pause between two steps of a rollout.
    mark_ms : int
        Pause after a step of a rollout that shows a collision or an NSE, so it is not missed.
    rollout_stride : int
        A rollout keeps every ``rollout_stride``-th motion frame of each step, so a policy's
        whole run stays short and small.
    colors : int
        Size of the GIF's single palette (at most 256).
    shadows : bool
        Cast shadows in the 3-D scene (about twice the render time of a frame); without
        them a dark spot under the gripper shows where it is.
    arrows : bool
        Draw the white dotted arrow of a move (the paper's interface shows one).
    """

    width: int = 320
    height: int = 240
    move_frames: int = 14
    frame_ms: int = 70
    start_ms: int = 500
    end_ms: int = 1200
    between_ms: int = 150
    mark_ms: int = 700
    rollout_stride: int = 3
    colors: int = 96
    shadows: bool = False
    arrows: bool = True

    def __post_init__(self) -> None:
        if self.width < 16 or self.height < 16:
            raise ValueError(f"frames must be at least 16 x 16 pixels, got "
                             f"{self.width} x {self.height}")
        if self.move_frames < 2:
            raise ValueError(f"move_frames must be at least 2, got {self.move_frames}")
        if self.rollout_stride < 1:
            raise ValueError(f"rollout_stride must be at least 1, got {self.rollout_stride}")
        if not 2 <= self.colors <= 256:
            raise ValueError(f"colors must be in 2..256, got {self.colors}")
        if min(self.frame_ms, self.start_ms, self.end_ms, self.between_ms, self.mark_ms) < 10:
            raise ValueError("every display time must be at least 10 ms")


class Step(NamedTuple):
    """One transition shown in a clip: ``action`` taken in ``state`` leads to ``next_state``."""

    state: int
    action: int
    next_state: int


@dataclass(frozen=True)
class ClipRequest:
    """A clip to render: one step (a move clip) or several (a rollout clip).

    Build one with :meth:`move` or :meth:`rollout`; ``steps`` is what the cache key is made of.
    """

    steps: tuple[Step, ...]

    def __post_init__(self) -> None:
        if not self.steps:
            raise ValueError("a clip needs at least one step")
        object.__setattr__(self, "steps", tuple(Step(*map(int, s)) for s in self.steps))

    @property
    def kind(self) -> str:
        """``"move"`` for a single step, ``"rollout"`` otherwise."""
        return "move" if len(self.steps) == 1 else "rollout"

    @classmethod
    def move(cls, mdp: TabularMDP, state: int, action: int | str,
             next_state: int | None = None) -> ClipRequest:
        """The clip of ``action`` (index or name) in ``state``.

        ``next_state`` defaults to where the action is meant to lead
        (:meth:`TabularMDP.intended_next_state`); pass another successor to show a slip.
        """
        check_step(mdp, state, action)
        a = mdp.action_index(action) if isinstance(action, str) else int(action)
        if next_state is None:
            next_state = mdp.intended_next_state(state, a)
        elif mdp.probs[state, a, mdp.next_states[state, a] == next_state].sum() <= 0:
            raise ValueError(f"{mdp.name}: state {next_state} cannot follow action "
                             f"{mdp.action_names[a]!r} in state {state}")
        return cls((Step(int(state), a, int(next_state)),))

    @classmethod
    def rollout(cls, steps: Sequence[Step | tuple[int, int, int]]) -> ClipRequest:
        """A clip of a sequence of steps, e.g. from :func:`app.render.clips.policy_rollout`."""
        return cls(tuple(Step(*s) for s in steps))

    def to_dict(self) -> dict[str, Any]:
        return {"steps": [list(s) for s in self.steps]}


def check_step(mdp: TabularMDP, state: int, action: int | str) -> None:
    """Raise ``ValueError`` unless ``action`` is a valid action of ``state`` in ``mdp``."""
    if not 0 <= int(state) < mdp.n_states:
        raise ValueError(f"{mdp.name}: no state {state} (there are {mdp.n_states})")
    a = mdp.action_index(action) if isinstance(action, str) else int(action)
    if not 0 <= a < mdp.n_actions or not mdp.valid_actions[state, a]:
        name = mdp.action_names[a] if 0 <= a < mdp.n_actions else a
        raise ValueError(f"{mdp.name}: action {name!r} is not valid in state {state}")


@dataclass
class Frames:
    """Frames of a clip with how long each is shown."""

    images: list[np.ndarray]
    durations: list[int]


class Renderer(ABC):
    """Draws the steps of one domain instance; subclasses implement :meth:`step_frames`.

    Parameters
    ----------
    mdp : TabularMDP
        The domain instance; its layout data (``mdp.meta``) decides the scene.
    settings : RenderSettings, optional
        Frame size, timing and palette.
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
        """Frames of one step: a still of ``step.state``, ``move_frames`` frames of motion, and
        a still of where the step ends (``step.next_state``, plus any collision it caused)."""

    def move_frames(self, state: int, action: int | str,
                    next_state: int | None = None) -> Frames:
        """Timed frames of one move: the still, the motion, and the final pause."""
        request = ClipRequest.move(self.mdp, state, action, next_state)
        return self.clip_frames(request)

    def clip_frames(self, request: ClipRequest) -> Frames:
        """Timed frames of a whole clip, rendering every step (see :meth:`step_frames`)."""
        return join_steps([self.step_frames(s) for s in request.steps], self.settings,
                          marked=[self.marks(s) for s in request.steps])

    def marks(self, step: Step) -> bool:
        """Whether the clip of ``step`` shows a collision or an NSE (it ends with a mark)."""
        return False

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


def clip_key(scene: str, request: ClipRequest, settings: RenderSettings) -> str:
    """The cache key of a clip: scene, steps, settings and :data:`RENDERER_VERSION`."""
    blob = json.dumps({"version": RENDERER_VERSION, "scene": scene, "settings": asdict(settings),
                       **request.to_dict()}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


def join_steps(steps: Sequence[Sequence[np.ndarray]], settings: RenderSettings,
               marked: Sequence[bool] | None = None) -> Frames:
    """Chain the frames of steps into one timed clip.

    Each element is a step's frames ``[start still, motion..., end still]``. A single step is
    kept whole; in a longer run only every ``rollout_stride``-th motion frame is kept, the start
    still of each later step is dropped (it is the previous step's end), and a step flagged in
    ``marked`` pauses ``mark_ms`` instead of ``between_ms`` on its end.
    """
    if not steps:
        raise ValueError("a clip needs at least one step")
    marked = [False] * len(steps) if marked is None else list(marked)
    stride = 1 if len(steps) == 1 else settings.rollout_stride
    images = [steps[0][0]]
    durations = [settings.start_ms]
    for i, frames in enumerate(steps):
        motion = list(frames[1:-1])[stride - 1::stride]
        images += [*motion, frames[-1]]
        if i == len(steps) - 1:
            last = settings.end_ms
        else:
            last = settings.mark_ms if marked[i] else settings.between_ms
        durations += [settings.frame_ms] * len(motion) + [last]
    return Frames(images, durations)


def encode_gif(frames: Frames, colors: int = 96) -> bytes:
    """Encode timed frames as a looping animated GIF with one shared palette.

    The palette is fitted once on all frames (every other pixel), so colours do not flicker
    between frames and the file carries a single colour table; no dithering, so the output is a
    deterministic function of the frames and unchanged regions compress away.
    """
    if not frames.images:
        raise ValueError("no frames to encode")
    stack = np.stack(frames.images)
    if stack.ndim != 4 or stack.shape[3] != 3 or stack.dtype != np.uint8:
        raise ValueError(f"frames must be uint8 RGB, got shape {stack.shape} {stack.dtype}")
    sample = stack[:, ::2, ::2]
    sample = np.ascontiguousarray(sample.reshape(-1, sample.shape[2], 3))  # frames stacked
    palette = Image.fromarray(sample).quantize(
        colors=colors, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE)
              for f in stack]
    buffer = io.BytesIO()
    images[0].save(buffer, format="GIF", save_all=True, append_images=images[1:],
                   duration=list(frames.durations), loop=0, optimize=False, disposal=1)
    return buffer.getvalue()


def decode_gif(data: bytes) -> Frames:
    """The RGB frames and display times of an animated GIF.

    The GIF writer merges identical consecutive frames (adding their times), so this is the
    inverse of :func:`encode_gif` up to the palette and such merges; :func:`step_frames_of`
    undoes the merges of a move clip.
    """
    images, durations = [], []
    with Image.open(io.BytesIO(data)) as gif:
        for index in range(getattr(gif, "n_frames", 1)):
            gif.seek(index)
            images.append(np.asarray(gif.convert("RGB")))
            durations.append(int(gif.info.get("duration", 0)))
    return Frames(images, durations)


def step_frames_of(move: Frames, settings: RenderSettings) -> list[np.ndarray]:
    """A decoded move clip back as ``[start still, motion..., end still]``.

    Identical frames the GIF writer merged are repeated again, as many times as their display
    time holds motion frames, so the result is what :meth:`Renderer.step_frames` returned (up to
    the palette) and can be chained by :func:`join_steps`.
    """
    images, durations = move.images, move.durations
    if len(images) == 1:  # nothing moved at all
        return [images[0]] * (settings.move_frames + 2)
    start = [images[0]] * (1 + max(0, durations[0] - settings.start_ms) // settings.frame_ms)
    middle = [img for img, d in zip(images[1:-1], durations[1:-1], strict=True)
              for _ in range(max(1, round(d / settings.frame_ms)))]
    end = [images[-1]] * (1 + max(0, durations[-1] - settings.end_ms) // settings.frame_ms)
    return start + middle + end


def encode_png(image: np.ndarray) -> bytes:
    """A single frame as PNG bytes (for still pictures of a state)."""
    buffer = io.BytesIO()
    Image.fromarray(image).save(buffer, format="PNG")
    return buffer.getvalue()


def smoothstep(t: float) -> float:
    """Ease-in-out of t in [0, 1]: motion starts and stops gently."""
    t = min(max(t, 0.0), 1.0)
    return t * t * (3.0 - 2.0 * t)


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
