"""A pinhole camera for the 3-D scene: PyBullet's view and projection matrices, the projection of
world points to pixels, and a framing that fits given points into the picture.

The same matrices drive the renderer and the visibility checks, so a test that projects a cell
into the image looks where the renderer draws it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.render.bullet import p


@dataclass(frozen=True)
class Camera:
    """View and projection of one camera, as PyBullet wants them (column-major, 16 floats).

    Attributes
    ----------
    view, projection : tuple of float
        PyBullet's view and projection matrices.
    width, height : int
        Picture size in pixels.
    near, far : float
        Clipping planes (metres); the depth buffer maps them to 0 and 1.
    """

    view: tuple[float, ...]
    projection: tuple[float, ...]
    width: int
    height: int
    near: float
    far: float

    @classmethod
    def looking_at(cls, target: Sequence[float], azimuth: float, elevation: float,
                   distance: float, fov: float, width: int, height: int,
                   near: float = 0.2, far: float = 8.0) -> Camera:
        """A camera ``distance`` metres from ``target``.

        ``azimuth`` (degrees) turns the camera from straight in front of the table (0, looking
        towards +Y) to its left (positive); ``elevation`` (degrees) is its height angle above
        the table; ``fov`` (degrees) the vertical field of view.
        """
        az, el = math.radians(azimuth), math.radians(elevation)
        away = np.array([math.sin(az), math.cos(az), 0.0])  # horizontal viewing direction
        eye = (np.asarray(target, dtype=float) - distance * math.cos(el) * away
               + np.array([0.0, 0.0, distance * math.sin(el)]))
        view = p.computeViewMatrix(eye.tolist(), list(map(float, target)), [0.0, 0.0, 1.0])
        projection = p.computeProjectionMatrixFOV(fov, width / height, near, far)
        return cls(tuple(view), tuple(projection), width, height, near, far)

    @classmethod
    def framing(cls, points: np.ndarray, azimuth: float, elevation: float, distance: float,
                width: int, height: int, margin: float = 0.04) -> Camera:
        """A camera at ``azimuth``, ``elevation`` and ``distance`` that frames ``points``.

        The target is moved until the points' bounding box sits in the middle of the picture,
        and the field of view is the narrowest that keeps every point ``margin`` (a fraction of
        the picture) inside its edges.
        """
        points = np.asarray(points, dtype=float)
        target = points.mean(axis=0)
        fov = 40.0
        for _ in range(6):
            camera = cls.looking_at(target, azimuth, elevation, distance, fov, width, height)
            ndc = camera.ndc(points)
            centre = (ndc.min(axis=0) + ndc.max(axis=0)) / 2
            half = np.abs(ndc - centre).max(axis=0)
            # Move the target by the box's offset from the middle, along the camera's axes.
            right, up = camera.axes()
            scale = distance * math.tan(math.radians(fov) / 2)
            target = target + centre[0] * scale * width / height * right + centre[1] * scale * up
            extent = max(half[0], half[1]) / (1 - 2 * margin)
            fov = math.degrees(2 * math.atan(math.tan(math.radians(fov) / 2) * extent))
        return cls.looking_at(target, azimuth, elevation, distance, fov, width, height)

    @property
    def world_to_clip(self) -> np.ndarray:
        """The 4 x 4 matrix from world coordinates to clip coordinates (row-major)."""
        view = np.array(self.view).reshape(4, 4).T  # PyBullet matrices are column-major
        projection = np.array(self.projection).reshape(4, 4).T
        return projection @ view

    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        """The camera's right and up directions in world coordinates."""
        view = np.array(self.view).reshape(4, 4).T
        return view[0, :3], view[1, :3]

    def ndc(self, points: np.ndarray) -> np.ndarray:
        """Normalised device (x, y) in [-1, 1] of world points, shape (N, 2)."""
        points = np.atleast_2d(np.asarray(points, dtype=float))
        clip = np.c_[points, np.ones(len(points))] @ self.world_to_clip.T
        return clip[:, :2] / clip[:, 3:4]

    def pixels(self, points: np.ndarray) -> np.ndarray:
        """Pixel (x, y) of world points, shape (N, 2); y grows downwards."""
        ndc = self.ndc(points)
        return np.c_[(ndc[:, 0] + 1) / 2 * self.width, (1 - ndc[:, 1]) / 2 * self.height]
