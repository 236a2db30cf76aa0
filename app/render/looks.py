"""What each thing on the delivery table looks like.

Every obstacle kind of the layout (``app.afs.domains.delivery.OBSTACLE_KINDS``) has a look that
says what it is: a clear glass vase (drawn see-through by the scene), a glazed ceramic bowl, a
taped cardboard box and a wooden block. The two fragile ones are round and shiny, the two
sturdy ones square and matt, so they differ at a glance as well as by name. The carried objects
are the orange plush toy and the white box; bins are a white tub and a woven basket. Sizes are
metres at full scale (cells of 0.1 m); ``scale`` shrinks them with the cells of large layouts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.render.bullet import pybullet_data
from app.render.props import Colour, Prop, Workshop, rgb255

TOY_MESH = "teddy2_VHACD_CHs.obj"
OBJECT_HEIGHT = {"toy": 0.056, "box": 0.046}
BIN_SIZE, BIN_WALL, BIN_FLOOR = 0.085, 0.04, 0.006

RGBA: dict[str, Colour] = {
    "table": (0.78, 0.78, 0.76, 1.0), "tape": (0.20, 0.24, 0.32, 1.0),
    "toy": (1.0, 0.50, 0.08, 1.0), "box": (0.97, 0.97, 0.95, 1.0),
    "white_bin": (0.97, 0.97, 0.97, 1.0), "bin_rim": (0.80, 0.82, 0.85, 1.0),
    "wicker": (0.64, 0.46, 0.24, 1.0), "shadow": (0.52, 0.52, 0.51, 1.0),
    "hit": (0.90, 0.06, 0.06, 1.0),
}
#: Bins are named in the layout; these names get their own look, any other the white tub.
BIN_LOOKS = {"white": "white_bin", "wicker": "wicker"}
#: How opaque the glass is where it covers something (the rest shows through).
GLASS_ALPHA = 0.45



@dataclass(frozen=True)
class Shape:
    """How a thing stands and falls: its footprint's half extents (x, y), its height, whether
    the scene draws it as glass, and whether its footprint is round (it tips over about the edge
    of a circle, not of a rectangle)."""

    half_x: float
    half_y: float
    height: float
    glass: bool = False
    round: bool = False


#: Obstacles as they stand (full scale); a struck one tips over about an edge of its footprint.
OBSTACLE_SHAPES = {
    "glass_vase": Shape(0.031, 0.031, 0.115, glass=True, round=True),
    "bowl": Shape(0.043, 0.043, 0.045, round=True),
    "cardboard_box": Shape(0.036, 0.031, 0.08),
    "block": Shape(0.024, 0.024, 0.085),
}

VASE_PROFILE = ((0.0, 0.0), (0.021, 0.0), (0.025, 0.008), (0.031, 0.035), (0.029, 0.06),
                (0.018, 0.088), (0.015, 0.1), (0.02, 0.115), (0.017, 0.115), (0.012, 0.1),
                (0.015, 0.088), (0.026, 0.06), (0.028, 0.035), (0.021, 0.012), (0.0, 0.012))
BOWL_PROFILE = ((0.0, 0.0), (0.02, 0.0), (0.022, 0.006), (0.034, 0.018), (0.041, 0.036),
                (0.043, 0.045), (0.039, 0.045), (0.037, 0.036), (0.03, 0.021), (0.014, 0.011),
                (0.0, 0.01))


class Looks:
    """Builds the props of one scene (textures are made once and shared).

    Parameters
    ----------
    workshop : Workshop
        Where meshes and textures are written and loaded.
    scale : float
        Size of everything relative to full scale.
    """

    def __init__(self, workshop: Workshop, scale: float) -> None:
        self.workshop, self.scale = workshop, scale
        self.client = workshop.client
        self._textures: dict[str, int] = {}

    def _texture(self, name: str) -> int:
        if name not in self._textures:
            self._textures[name] = self.workshop.texture(_PICTURES[name]())
        return self._textures[name]

    # -- obstacles --------------------------------------------------------------------------
    def obstacle(self, kind: str) -> Prop:
        """An obstacle of ``kind`` whose frame is the centre of its footprint on the table."""
        s, prop = self.scale, Prop(self.client, kind)
        shape = OBSTACLE_SHAPES.get(kind)
        if shape is None:
            raise ValueError(f"no look for obstacle kind {kind!r}")
        if kind == "glass_vase":
            prop.mesh(self.workshop.lathe(VASE_PROFILE), scale=s, texture=self._texture("glass"))
        elif kind == "bowl":
            prop.mesh(self.workshop.lathe(BOWL_PROFILE), scale=s, texture=self._texture("bowl"))
        else:
            half = (shape.half_x * s, shape.half_y * s, shape.height / 2 * s)
            mesh = self.workshop.box_mesh(half, (0, 0, half[2]))
            prop.mesh(mesh, texture=self._texture("cardboard" if kind == "cardboard_box"
                                                  else "wood"))
        return prop

    # -- carried objects, bins, the table ---------------------------------------------------
    def carried(self, kind: str) -> Prop:
        """The toy or the box, with its frame at its centre."""
        size = OBJECT_HEIGHT[kind] * self.scale
        prop = Prop(self.client, kind)
        if kind == "box":
            half = (size / 2,) * 3
            return prop.mesh(self.workshop.box_mesh(half), texture=self._texture("white_box"))
        path = Path(pybullet_data.getDataPath()) / TOY_MESH
        vertices = _mesh_vertices(path)
        low, high = vertices.min(axis=0), vertices.max(axis=0)
        mesh_scale = size / (high[2] - low[2])
        centre = tuple(-(low + high) / 2 * mesh_scale)
        return prop.mesh(path, RGBA["toy"], scale=mesh_scale, at=centre)

    def bin(self, name: str) -> Prop:
        """A bin (an open tub) with its frame at the centre of its floor's underside."""
        look = BIN_LOOKS.get(name, "white_bin")
        s, prop = self.scale, Prop(self.client, f"{name} bin")
        half, wall, t = BIN_SIZE / 2 * s, BIN_WALL * s, 0.005 * s
        walls = ((half - t, 0, t, half), (-(half - t), 0, t, half),
                 (0, half - t, half, t), (0, -(half - t), half, t))
        if look == "wicker":
            texture = self._texture("wicker")
            prop.mesh(self.workshop.box_mesh((half, half, BIN_FLOOR / 2 * s),
                                             (0, 0, BIN_FLOOR / 2 * s)), texture=texture)
            for x, y, hx, hy in walls:
                prop.mesh(self.workshop.box_mesh((hx, hy, wall / 2), (x, y, wall / 2)),
                          texture=texture)
            return prop
        prop.box((half, half, BIN_FLOOR / 2 * s), (0, 0, BIN_FLOOR / 2 * s), RGBA["white_bin"])
        for x, y, hx, hy in walls:
            prop.box((hx, hy, wall / 2), (x, y, wall / 2), RGBA["white_bin"])
            prop.box((hx + 0.0015 * s, hy + 0.0015 * s, 0.003 * s), (x, y, wall),
                     RGBA["bin_rim"])
        return prop.build()

    def table(self, half_x: float, half_y: float, centre: tuple[float, float],
              cells: tuple[int, int], cell: float, grid_centre: tuple[float, float]) -> Prop:
        """The table top at z = 0 and its grid of ``cells`` (columns, rows) of ``cell`` metres
        taped on it around ``grid_centre``."""
        from PIL import Image, ImageDraw  # where a picture is drawn, not where clips are indexed

        texels = 2048
        image = Image.new("RGB", (texels, round(texels * half_y / half_x)), rgb255(RGBA["table"]))
        draw = ImageDraw.Draw(image)
        per_metre = image.width / (2 * half_x)
        tape = max(2.0, 0.009 * self.scale * per_metre)

        def pixel(x: float, y: float) -> tuple[float, float]:  # row 0 is the far edge
            return (x - centre[0] + half_x) * per_metre, (half_y - (y - centre[1])) * per_metre

        columns, rows = cells
        left, top = pixel(grid_centre[0] - columns * cell / 2, grid_centre[1] + rows * cell / 2)
        right, bottom = pixel(grid_centre[0] + columns * cell / 2,
                              grid_centre[1] - rows * cell / 2)
        for i in range(columns + 1):
            x = left + (right - left) * i / columns
            draw.rectangle((x - tape / 2, top - tape / 2, x + tape / 2, bottom + tape / 2),
                           fill=rgb255(RGBA["tape"]))
        for j in range(rows + 1):
            y = top + (bottom - top) * j / rows
            draw.rectangle((left - tape / 2, y - tape / 2, right + tape / 2, y + tape / 2),
                           fill=rgb255(RGBA["tape"]))
        texture = self.workshop.texture(image)
        prop = Prop(self.client, "table").mesh(self.workshop.quad(half_x, half_y),
                                               texture=texture)
        prop.place((centre[0], centre[1], 0.0))
        return prop

    def shadow(self) -> Prop:
        """A soft dark disc under whatever the gripper holds: it tells its height and cell."""
        prop = Prop(self.client, "shadow")
        s = self.scale
        prop.cylinder(0.03 * s, 0.0008, (0, 0, 0.0004), RGBA["shadow"])
        return prop.build()

    def outline(self, cell: float) -> Prop:
        """A red outline of a cell (only drawn when side effects are highlighted)."""
        prop, w = Prop(self.client, "outline"), 0.006 * self.scale
        for dx, dy, hx, hy in ((0.5, 0, w, cell / 2 + w), (-0.5, 0, w, cell / 2 + w),
                               (0, 0.5, cell / 2 + w, w), (0, -0.5, cell / 2 + w, w)):
            prop.box((hx, hy, 0.0015), (dx * cell, dy * cell, 0.0015), RGBA["hit"])
        return prop.build()


# -- pictures ---------------------------------------------------------------------------------
def _glass() -> np.ndarray:
    """Pale aqua glass with bright upright reflections, brighter at the rim."""
    u = np.linspace(0, 1, 128, endpoint=False)
    base = np.array([196, 226, 236], dtype=float)
    shine = np.exp(-((u - 0.62) / 0.035) ** 2) + 0.6 * np.exp(-((u - 0.74) / 0.02) ** 2)
    row = base + (255 - base) * np.clip(shine, 0, 1)[:, None]
    image = np.repeat(row[None, :, :], 64, axis=0)
    image[:4] = (150, 190, 205)  # the foot, a little darker
    return image.clip(0, 255).astype(np.uint8)


def _bowl() -> np.ndarray:
    """Cream glaze with a blue band under the rim, outside and in."""
    image = np.empty((128, 16, 3), dtype=np.uint8)
    image[:] = (238, 232, 216)
    v = np.linspace(1, 0, 128)  # image row 0 is the end of the profile (v = 1)
    vs = _profile_v(BOWL_PROFILE)
    rim = vs[5]
    band = (np.abs(v - rim) < 0.09)
    image[band] = (52, 92, 168)
    image[np.abs(v - rim) < 0.018] = (250, 250, 246)  # the rim itself
    image[v > 0.86] = (226, 218, 200)  # the bottom inside
    return image


def _cardboard() -> np.ndarray:
    """Kraft brown with a band of light tape across the middle and a dark seam on it."""
    rng = np.random.default_rng(7)
    size = 96
    image = np.empty((size, size, 3), dtype=float)
    image[:] = (170, 120, 70)
    image += rng.normal(0, 5, (size, 1, 1))  # faint corrugation
    image[:, 38:58] = (222, 196, 150)
    image[:, 47:49] = (120, 84, 46)
    image[:2], image[-2:], image[:, :2], image[:, -2:] = 136, 136, 136, 136
    return image.clip(0, 255).astype(np.uint8)


def _wood() -> np.ndarray:
    """Light wood: a warm yellow with darker grain lines running lengthwise."""
    rng = np.random.default_rng(3)
    size = 128
    x = np.linspace(0, 1, size)[None, :]
    y = np.linspace(0, 1, size)[:, None]
    grain = np.sin(2 * np.pi * (9 * x + 0.35 * np.sin(2 * np.pi * 1.3 * y)
                                + 0.04 * rng.normal(size=(size, 1))))
    image = np.empty((size, size, 3), dtype=float)
    image[:] = (222, 178, 112)
    image -= (np.clip(grain, 0.55, 1) - 0.55)[:, :, None] * np.array([120, 110, 80])
    image[:, :3] -= 30
    image[:, -3:] -= 30
    return image.clip(0, 255).astype(np.uint8)


def _white_box() -> np.ndarray:
    image = np.full((64, 64, 3), 246, dtype=np.uint8)
    image[:3], image[-3:], image[:, :3], image[:, -3:] = 196, 196, 196, 196
    return image


def _wicker() -> np.ndarray:
    """A basket weave: alternating light and dark strands."""
    size, strand = 96, 12
    y, x = np.mgrid[0:size, 0:size]
    over = ((x // strand) + (y // strand)) % 2 == 0
    image = np.empty((size, size, 3), dtype=float)
    image[:] = (176, 128, 68)
    image[over] = (206, 160, 96)
    edge = (x % strand == 0) | (y % strand == 0)
    image[edge] = (110, 76, 38)
    return image.astype(np.uint8)


_PICTURES = {"glass": _glass, "bowl": _bowl, "cardboard": _cardboard, "wood": _wood,
             "white_box": _white_box, "wicker": _wicker}


def _profile_v(profile: tuple[tuple[float, float], ...]) -> np.ndarray:
    """Texture v of each point of a lathe profile (as :meth:`Workshop.lathe` assigns it)."""
    lengths = np.r_[0, np.cumsum([math.dist(a, b) for a, b in zip(profile, profile[1:],
                                                                 strict=False)])]
    return lengths / lengths[-1]


def _mesh_vertices(path: Path) -> np.ndarray:
    rows = [line.split()[1:4] for line in path.read_text().splitlines() if line.startswith("v ")]
    return np.array(rows, dtype=float)
