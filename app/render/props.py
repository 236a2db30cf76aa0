"""Props of the 3-D scene: visual-only PyBullet bodies that move together, and the meshes and
textures they are made of (surfaces of revolution, textured boxes, generated pictures).

Nothing here is simulated: a prop is placed, never pushed. Meshes and textures are written to a
temporary folder that lives as long as the :class:`Workshop` that made them (PyBullet reads a
file when a shape or texture is created, so the folder can go once the scene is built).
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from app.render.bullet import p

if TYPE_CHECKING:  # PIL loads where a picture is drawn, not where clips are indexed
    from PIL import Image

Colour = tuple[float, float, float, float]
#: Where parked bodies wait, far below the table and out of every camera's sight.
PARKED = (0.0, 0.0, -50.0)


class Prop:
    """Bodies drawn as one thing: placed, hidden and shown together.

    Parameters
    ----------
    client : int
        The physics client the bodies live in (every call passes it on).
    name : str
        What the prop is, for the segmentation maps of the visibility checks.
    """

    def __init__(self, client: int, name: str) -> None:
        self.client, self.name = client, name
        self.bodies: list[int] = []
        self.pose: tuple[tuple[float, ...], tuple[float, ...]] = ((0.0, 0.0, 0.0),
                                                                   (0.0, 0.0, 0.0, 1.0))
        self.visible = False  # parked until placed
        self._specs: list[dict[str, Any]] = []

    # -- building ---------------------------------------------------------------------------
    def box(self, half: Sequence[float], at: Sequence[float], rgba: Colour) -> Prop:
        """Add a box of half extents ``half`` (metres) centred at ``at`` (prop frame)."""
        return self._spec(p.GEOM_BOX, at, rgba, halfExtents=list(half))

    def cylinder(self, radius: float, length: float, at: Sequence[float], rgba: Colour) -> Prop:
        """Add an upright cylinder centred at ``at``."""
        return self._spec(p.GEOM_CYLINDER, at, rgba, radius=radius, length=length)

    def mesh(self, path: Path, rgba: Colour = (1, 1, 1, 1), scale: float = 1.0,
             at: Sequence[float] = (0, 0, 0), texture: int | None = None) -> Prop:
        """Add a mesh (its own body: TinyRenderer draws one texture per body)."""
        shape = p.createVisualShape(p.GEOM_MESH, fileName=str(path), meshScale=[scale] * 3,
                                    visualFramePosition=list(at), rgbaColor=list(rgba),
                                    physicsClientId=self.client)
        body = p.createMultiBody(baseMass=0, baseVisualShapeIndex=shape,
                                 basePosition=PARKED, physicsClientId=self.client)
        if texture is not None:
            p.changeVisualShape(body, -1, textureUniqueId=texture, rgbaColor=list(rgba),
                                physicsClientId=self.client)
        self.bodies.append(body)
        return self

    def _spec(self, shape: int, at: Sequence[float], rgba: Colour, **size: Any) -> Prop:
        self._specs.append({"shapeType": shape, "at": list(at), "rgba": rgba, **size})
        return self

    def build(self) -> Prop:
        """Create one body for the boxes and cylinders added so far; the prop starts parked."""
        if self._specs:
            defaults = {"halfExtents": [0, 0, 0], "radius": 0.0, "length": 0.0}
            specs = [{**defaults, **spec} for spec in self._specs]
            shape = p.createVisualShapeArray(
                shapeTypes=[s["shapeType"] for s in specs],
                halfExtents=[s["halfExtents"] for s in specs],
                radii=[s["radius"] for s in specs], lengths=[s["length"] for s in specs],
                visualFramePositions=[s["at"] for s in specs],
                rgbaColors=[s["rgba"] for s in specs], physicsClientId=self.client)
            self.bodies.append(p.createMultiBody(baseMass=0, baseVisualShapeIndex=shape,
                                                 basePosition=PARKED,
                                                 physicsClientId=self.client))
            self._specs = []
        return self

    # -- posing -----------------------------------------------------------------------------
    def place(self, position: Sequence[float],
              orientation: Sequence[float] = (0.0, 0.0, 0.0, 1.0)) -> None:
        """Put the prop's frame at ``position`` with ``orientation`` (a quaternion)."""
        self.pose = (tuple(map(float, position)), tuple(map(float, orientation)))
        self.visible = True
        for body in self.bodies:
            p.resetBasePositionAndOrientation(body, *self.pose, physicsClientId=self.client)

    def park(self) -> None:
        """Take the prop out of sight (its pose is kept for :meth:`unpark`)."""
        if not self.visible:
            return
        self.visible = False
        for body in self.bodies:
            p.resetBasePositionAndOrientation(body, PARKED, (0, 0, 0, 1),
                                              physicsClientId=self.client)

    def unpark(self) -> None:
        """Put the prop back where it was last placed."""
        if not self.visible:
            self.place(*self.pose)


class Workshop:
    """Writes the meshes and textures of one scene into a temporary folder and loads them
    into ``client``; :meth:`close` removes the folder (PyBullet has read the files by then)."""

    def __init__(self, client: int) -> None:
        self.client = client
        self._folder = tempfile.TemporaryDirectory(prefix="afs-render-")
        self.path = Path(self._folder.name)
        self._count = 0

    def _file(self, suffix: str) -> Path:
        self._count += 1
        return self.path / f"{self._count}{suffix}"

    def texture(self, image: Image.Image | np.ndarray) -> int:
        """Load a picture as a texture of this client."""
        from PIL import Image

        picture = image if isinstance(image, Image.Image) else Image.fromarray(image)
        path = self._file(".png")
        picture.convert("RGB").save(path)
        return p.loadTexture(str(path), physicsClientId=self.client)

    def lathe(self, profile: Sequence[tuple[float, float]], segments: int = 36) -> Path:
        """A surface of revolution about the z axis through the (radius, height) points of
        ``profile``; texture u runs around the axis, v along the profile. Each profile segment
        gets its own normals, so a rim or a foot stays crisp."""
        profile = [(float(r), float(z)) for r, z in profile]
        lengths = np.r_[0, np.cumsum([math.dist(a, b) for a, b in zip(profile, profile[1:],
                                                                     strict=False)])]
        lines: list[str] = []
        faces: list[str] = []
        n_vertices = 0
        for i, ((r0, z0), (r1, z1)) in enumerate(zip(profile, profile[1:], strict=False)):
            dr, dz = r1 - r0, z1 - z0
            norm = math.hypot(dr, dz) or 1.0
            nr, nz = dz / norm, -dr / norm  # the travel direction turned clockwise
            for k in range(segments + 1):
                a = 2 * math.pi * k / segments
                c, s = math.cos(a), math.sin(a)
                for r, z, v in ((r0, z0, lengths[i]), (r1, z1, lengths[i + 1])):
                    lines.append(f"v {r * c:.5f} {r * s:.5f} {z:.5f}")
                    lines.append(f"vt {k / segments:.5f} {v / lengths[-1]:.5f}")
                    lines.append(f"vn {nr * c:.5f} {nr * s:.5f} {nz:.5f}")
            for k in range(segments):
                a, b = n_vertices + 2 * k + 1, n_vertices + 2 * k + 2  # bottom, top (1-based)
                c, d = a + 2, b + 2
                faces.append(f"f {a}/{a}/{a} {c}/{c}/{c} {d}/{d}/{d}")
                faces.append(f"f {a}/{a}/{a} {d}/{d}/{d} {b}/{b}/{b}")
            n_vertices += 2 * (segments + 1)
        path = self._file(".obj")
        path.write_text("\n".join(lines + faces) + "\n")
        return path

    def box_mesh(self, half: Sequence[float], centre: Sequence[float] = (0, 0, 0)) -> Path:
        """A box whose every face shows the whole texture."""
        hx, hy, hz = half
        cx, cy, cz = centre
        faces = (  # normal, then the face's corners counter-clockwise seen from outside
            ((1, 0, 0), ((1, -1, -1), (1, 1, -1), (1, 1, 1), (1, -1, 1))),
            ((-1, 0, 0), ((-1, 1, -1), (-1, -1, -1), (-1, -1, 1), (-1, 1, 1))),
            ((0, 1, 0), ((1, 1, -1), (-1, 1, -1), (-1, 1, 1), (1, 1, 1))),
            ((0, -1, 0), ((-1, -1, -1), (1, -1, -1), (1, -1, 1), (-1, -1, 1))),
            ((0, 0, 1), ((-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1))),
            ((0, 0, -1), ((-1, 1, -1), (1, 1, -1), (1, -1, -1), (-1, -1, -1))),
        )
        lines = ["vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1"]
        tris: list[str] = []
        for f, (normal, corners) in enumerate(faces):
            lines.append("vn {} {} {}".format(*normal))
            for x, y, z in corners:
                lines.append(f"v {cx + x * hx:.5f} {cy + y * hy:.5f} {cz + z * hz:.5f}")
            v = 4 * f
            n = f + 1
            tris.append(f"f {v + 1}/1/{n} {v + 2}/2/{n} {v + 3}/3/{n}")
            tris.append(f"f {v + 1}/1/{n} {v + 3}/3/{n} {v + 4}/4/{n}")
        path = self._file(".obj")
        path.write_text("\n".join(lines + tris) + "\n")
        return path

    def quad(self, half_x: float, half_y: float, pieces: int = 24) -> Path:
        """A horizontal rectangle at z = 0 facing up, the texture over its whole extent, made
        of ``pieces`` x ``pieces`` squares: TinyRenderer maps a texture linearly across each
        triangle, which bends a large triangle's picture under perspective."""
        lines = ["vn 0 0 1"]
        for j in range(pieces + 1):
            for i in range(pieces + 1):
                u, v = i / pieces, j / pieces
                lines.append(f"v {(2 * u - 1) * half_x:.5f} {(2 * v - 1) * half_y:.5f} 0")
                lines.append(f"vt {u:.5f} {v:.5f}")
        for j in range(pieces):
            for i in range(pieces):
                a = j * (pieces + 1) + i + 1
                b, c, d = a + 1, a + pieces + 2, a + pieces + 1
                lines.append(f"f {a}/{a}/1 {b}/{b}/1 {c}/{c}/1")
                lines.append(f"f {a}/{a}/1 {c}/{c}/1 {d}/{d}/1")
        path = self._file(".obj")
        path.write_text("\n".join(lines) + "\n")
        return path

    def close(self) -> None:
        """Remove the folder of generated files."""
        self._folder.cleanup()


def rgb255(rgba: Sequence[float]) -> tuple[int, int, int]:
    """An RGBA colour in [0, 1] as 8-bit RGB."""
    return tuple(round(255 * v) for v in rgba[:3])  # type: ignore[return-value]
