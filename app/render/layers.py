"""Drawing a frame in layers: what stands still is drawn once, what moves is drawn alone and put
in front of it by depth, and glass is blended over whatever is behind it.

TinyRenderer (PyBullet's CPU renderer) has neither transparency nor a way to draw only part of
a picture, and its cost is mostly the pixels it fills. Here a *layer* is a render of a chosen
set of bodies (the others parked out of sight) with its depth buffer, optionally restricted to
a window of the picture (through an off-axis projection, so the window's pixels are the pixels
of the whole picture there). Without cast shadows every pixel depends only on the surface it
shows, so putting layers together by depth gives the picture of everything drawn at once.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from app.render.bullet import p
from app.render.camera import Camera

#: Lighting of every render (no cast shadows: they would not survive drawing in layers).
LIGHT = {"lightDirection": (0.35, -0.6, 1.4), "lightAmbientCoeff": 0.6,
         "lightDiffuseCoeff": 0.42, "lightSpecularCoeff": 0.05}


@dataclass
class Layer:
    """A render of some bodies: colour and depth (1.0 where nothing is drawn) of the window
    whose top left pixel is ``(x0, y0)``, and the segmentation (body ids, -1 for none) when it
    was asked for."""

    rgb: np.ndarray
    depth: np.ndarray
    x0: int = 0
    y0: int = 0
    seg: np.ndarray | None = None

    @property
    def window(self) -> tuple[slice, slice]:
        """Rows and columns of the whole picture that this layer covers."""
        h, w = self.depth.shape
        return slice(self.y0, self.y0 + h), slice(self.x0, self.x0 + w)

    def cropped(self) -> Layer | None:
        """The same layer cut down to the pixels it draws (None if it draws none)."""
        drawn = self.depth < 1.0
        rows, cols = np.flatnonzero(drawn.any(axis=1)), np.flatnonzero(drawn.any(axis=0))
        if not len(rows):
            return None
        top, bottom, left, right = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
        seg = None if self.seg is None else self.seg[top:bottom, left:right]
        return Layer(self.rgb[top:bottom, left:right], self.depth[top:bottom, left:right],
                     self.x0 + int(left), self.y0 + int(top), seg)


def render_layer(camera: Camera, client: int, window: tuple[int, int, int, int] | None = None,
                 segmentation: bool = False) -> Layer:
    """Render what is in sight in ``client``.

    Parameters
    ----------
    camera : Camera
        The picture's camera.
    client : int
        The physics client.
    window : (x0, y0, x1, y1), optional
        Render only these pixels of the picture (x1, y1 exclusive); the whole picture when
        omitted.
    segmentation : bool, default False
        Also return which body each pixel shows.
    """
    x0, y0, x1, y1 = (0, 0, camera.width, camera.height) if window is None else window
    width, height = x1 - x0, y1 - y0
    projection = camera.projection
    if (x0, y0, x1, y1) != (0, 0, camera.width, camera.height):
        projection = _window_projection(camera, x0, y0, x1, y1)
    flags = 0 if segmentation else p.ER_NO_SEGMENTATION_MASK
    _, _, rgba, depth, seg = p.getCameraImage(
        width, height, camera.view, projection, renderer=p.ER_TINY_RENDERER, shadow=0,
        flags=flags, physicsClientId=client, **LIGHT)
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]
    layer = Layer(np.ascontiguousarray(rgb),
                  np.asarray(depth, dtype=np.float32).reshape(height, width), x0, y0)
    if segmentation:
        layer.seg = np.asarray(seg, dtype=np.int32).reshape(height, width)
    return layer


def _window_projection(camera: Camera, x0: int, y0: int, x1: int, y1: int) -> tuple[float, ...]:
    """A projection whose whole picture is the window (x0, y0)-(x1, y1) of ``camera``'s."""
    # Window edges in normalised device coordinates (y up), then the map that stretches them
    # to [-1, 1]: x' = sx x + tx w in clip space, likewise for y.
    left, right = 2 * x0 / camera.width - 1, 2 * x1 / camera.width - 1
    top, bottom = 1 - 2 * y0 / camera.height, 1 - 2 * y1 / camera.height
    stretch = np.eye(4)
    stretch[0, 0], stretch[0, 3] = 2 / (right - left), -(right + left) / (right - left)
    stretch[1, 1], stretch[1, 3] = 2 / (top - bottom), -(top + bottom) / (top - bottom)
    matrix = stretch @ np.array(camera.projection).reshape(4, 4).T
    return tuple(float(v) for v in matrix.T.reshape(-1))


def merge(a: Layer | None, b: Layer | None) -> Layer | None:
    """Two layers of different bodies as one: the nearer surface at every pixel."""
    if a is None or b is None:
        return a if b is None else b
    x0, y0 = min(a.x0, b.x0), min(a.y0, b.y0)
    x1 = max(a.x0 + a.depth.shape[1], b.x0 + b.depth.shape[1])
    y1 = max(a.y0 + a.depth.shape[0], b.y0 + b.depth.shape[0])
    rgb = np.zeros((y1 - y0, x1 - x0, 3), dtype=np.uint8)
    depth = np.ones((y1 - y0, x1 - x0), dtype=np.float32)
    for layer in (a, b):
        rows = slice(layer.y0 - y0, layer.y0 - y0 + layer.depth.shape[0])
        cols = slice(layer.x0 - x0, layer.x0 - x0 + layer.depth.shape[1])
        nearer = layer.depth < depth[rows, cols]
        np.copyto(rgb[rows, cols], layer.rgb, where=nearer[:, :, None])
        np.copyto(depth[rows, cols], layer.depth, where=nearer)
    return Layer(rgb, depth, x0, y0)


@dataclass
class Background:
    """The still part of a frame: its picture (glass already blended in), the depth of what is
    opaque, and the static glass (colour and depth) for what moves behind it."""

    rgb: np.ndarray
    depth: np.ndarray
    glass_rgb: np.ndarray | None = None
    glass_depth: np.ndarray | None = None


def background(opaque: Layer, glass: Layer | None, alpha: float) -> Background:
    """The still part of a frame from a render of its opaque bodies and one of its glass."""
    rgb = opaque.rgb.copy()
    if glass is None:
        return Background(rgb, opaque.depth)
    front = glass.depth < opaque.depth
    _blend_glass(rgb, glass.rgb, front, alpha)
    return Background(rgb, opaque.depth, glass.rgb, glass.depth)


def _blend_glass(under: np.ndarray, glass: np.ndarray, front: np.ndarray, alpha: float) -> None:
    """Blend ``glass`` over ``under`` where ``front``, in place; the glass's outline (its
    pixels next to a pixel without glass) is drawn almost opaque, as the edge of a real
    glass catches the light, so its shape reads even against a pale table."""
    inner = front.copy()
    inner[1:] &= front[:-1]
    inner[:-1] &= front[1:]
    inner[:, 1:] &= front[:, :-1]
    inner[:, :-1] &= front[:, 1:]
    edge = front & ~inner
    under[inner] = _blend(under[inner], glass[inner], alpha)
    under[edge] = _blend(under[edge], glass[edge] * 0.8, 0.85)


def composite(still: Background, moving: Layer | None, moving_glass: Layer | None,
              alpha: float, base: np.ndarray | None = None) -> np.ndarray:
    """A whole frame: ``base`` (the still picture, or one with an overlay drawn on the table)
    with the moving bodies in front of it where they are nearer, seen through any glass that
    is nearer still, and the moving glass blended over the nearest opaque surface."""
    frame = (still.rgb if base is None else base).copy()
    if moving is not None:
        rows, cols = moving.window
        nearer = moving.depth < still.depth[rows, cols]
        colour = moving.rgb
        if still.glass_depth is not None:
            glass_front = nearer & (still.glass_depth[rows, cols] < moving.depth)
            if glass_front.any():
                colour = colour.copy()
                colour[glass_front] = _blend(colour[glass_front],
                                             still.glass_rgb[rows, cols][glass_front], alpha)
        np.copyto(frame[rows, cols], colour, where=nearer[:, :, None])
    if moving_glass is not None:
        rows, cols = moving_glass.window
        nearest = still.depth[rows, cols]
        if moving is not None:
            nearest = _nearest(nearest, moving, rows, cols)
        nearer = moving_glass.depth < nearest
        _blend_glass(frame[rows, cols], moving_glass.rgb, nearer, alpha)
    return frame


def _nearest(behind: np.ndarray, moving: Layer, rows: slice, cols: slice) -> np.ndarray:
    """Depth of the nearest opaque surface in a glass layer's window."""
    nearest = behind.copy()
    m_rows, m_cols = moving.window
    # The overlap of the two windows, in the glass window's and the moving layer's pixels.
    top, left = max(rows.start, m_rows.start), max(cols.start, m_cols.start)
    bottom, right = min(rows.stop, m_rows.stop), min(cols.stop, m_cols.stop)
    if top < bottom and left < right:
        mine = (slice(top - rows.start, bottom - rows.start),
                slice(left - cols.start, right - cols.start))
        theirs = (slice(top - m_rows.start, bottom - m_rows.start),
                  slice(left - m_cols.start, right - m_cols.start))
        nearest[mine] = np.minimum(nearest[mine], moving.depth[theirs])
    return nearest


def _blend(under: np.ndarray, glass: np.ndarray, alpha: float) -> np.ndarray:
    return ((1 - alpha) * under.astype(np.float32) + alpha * glass.astype(np.float32) + 0.5
            ).astype(np.uint8)


def bounding_window(camera: Camera, points: Iterable[np.ndarray], pad: int = 6
                    ) -> tuple[int, int, int, int] | None:
    """The smallest window of the picture that holds the projections of ``points`` (world),
    padded by ``pad`` pixels and clipped to the picture; None when it is empty."""
    cloud = np.concatenate([np.atleast_2d(q) for q in points])
    pixels = camera.pixels(cloud)
    x0, y0 = np.floor(pixels.min(axis=0)).astype(int) - pad
    x1, y1 = np.ceil(pixels.max(axis=0)).astype(int) + pad
    x0, y0 = max(0, x0), max(0, y0)
    x1, y1 = min(camera.width, x1), min(camera.height, y1)
    if x1 <= x0 or y1 <= y0:
        return None
    return int(x0), int(y0), int(x1), int(y1)
