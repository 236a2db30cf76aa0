"""Encoding clips and stills as WebP (Pillow's libwebp), and decoding them back.

Why animated WebP: a browser shows it in a plain ``<img>`` (no player, no script), it has full
colour (a GIF's 256-colour palette bands the table's shading and the glass), and it is lossy
with inter-frame differencing, so a 640 x 480 clip of about two seconds is a few tens of KB
where the same GIF is over a megabyte. The encoder runs single-threaded with fixed settings, so
the same frames give the same bytes.
"""

from __future__ import annotations

import io

import numpy as np

from app.render.base import Frames, RenderSettings

#: The media type of every file the cache holds.
MEDIA_TYPE = "image/webp"
EXTENSION = "webp"


def encode(frames: Frames, settings: RenderSettings) -> bytes:
    """Encode a clip (looping forever) or, for a single frame, a still.

    Parameters
    ----------
    frames : Frames
        RGB uint8 frames of one size and their display times (ms).
    settings : RenderSettings
        ``quality`` and ``effort`` of the encoder.

    Returns
    -------
    bytes
        A WebP file.
    """
    if not frames.images:
        raise ValueError("no frames to encode")
    stack = [np.ascontiguousarray(f) for f in frames.images]
    for f in stack:
        if f.ndim != 3 or f.shape[2] != 3 or f.dtype != np.uint8 or f.shape != stack[0].shape:
            raise ValueError(f"frames must be uint8 RGB of one size, got {f.shape} {f.dtype}")
    from PIL import Image  # here: a server process only names the media type

    images = [Image.fromarray(f) for f in stack]
    buffer = io.BytesIO()
    if len(images) == 1:
        images[0].save(buffer, format="WEBP", quality=settings.quality, method=settings.effort)
    else:
        # No key frames after the first (kmin = kmax = 0): every later frame is stored as the
        # rectangle that changed since the one before, about half the size and twice as fast
        # to encode as libwebp's default of a key frame every few frames. A browser plays the
        # clip from its start anyway.
        images[0].save(buffer, format="WEBP", save_all=True, append_images=images[1:],
                       duration=list(frames.durations), loop=0, quality=settings.quality,
                       method=settings.effort, kmin=0, kmax=0)
    return buffer.getvalue()


def decode(data: bytes) -> Frames:
    """The RGB frames and display times of a WebP clip (one frame for a still)."""
    from PIL import Image

    images, durations = [], []
    with Image.open(io.BytesIO(data)) as picture:
        for index in range(getattr(picture, "n_frames", 1)):
            picture.seek(index)
            images.append(np.asarray(picture.convert("RGB")))
            durations.append(int(picture.info.get("duration", 0)))
    return Frames(images, durations)
