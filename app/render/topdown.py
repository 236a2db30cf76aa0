"""Top-down 2-D clips of the grid domains (vase, vase_unavoidable, navigation, push).

The map (``mdp.meta["map"]``) is drawn once: walls, floor, and each feature in its own colour
(a vase on a carpet, a vase on a hard floor, grass, a puddle, a hazard zone, the goal). A frame
adds the robot (a blue square moving smoothly from cell to cell), the box of ``push`` (on the
floor, on the robot once picked, with a ribbon once wrapped), the white dotted arrow of the
action. Only with ``RenderSettings.highlight_side_effects`` does an action that incurs an NSE
get a red cross over the cell where it happens, with the cell outlined in red (in these domains
an NSE is incurred by acting in a cell, or by pushing an unwrapped box, so the mark is on the
cell the robot leaves); by default nothing in the picture tells the answer, the participant
judges by the cells' features as the rules describe them.

A frame is ``width x height`` (640 x 480 by default) with the map centred in it in square cells
as large as fit, so every clip of a study has one size.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from app.afs.domains.base import TabularMDP
from app.afs.domains.grid import GRID_DOMAINS, MOVE_NAMES, MOVES
from app.afs.labels import Label
from app.render.base import Renderer, RenderSettings, Step, draw_dotted_arrow, smoothstep

if TYPE_CHECKING:  # PIL loads where a picture is drawn, not where clips are indexed
    from PIL import Image, ImageDraw

COLOURS = {
    "wall": (62, 64, 74), "floor": (236, 234, 226), "grid": (205, 202, 192),
    "carpet": (196, 132, 160), "hard_floor": (176, 184, 196), "vase": (108, 170, 228),
    "vase_dark": (46, 90, 150), "grass": (132, 190, 98), "puddle": (82, 136, 212),
    "hazard": (244, 200, 52), "hazard_stripe": (60, 52, 40), "goal": (250, 214, 90),
    "goal_dark": (190, 140, 20), "robot": (40, 96, 210), "robot_edge": (20, 44, 110),
    "box": (172, 118, 62), "box_edge": (100, 64, 30), "ribbon": (220, 40, 60),
    "nse": (226, 20, 20), "background": (250, 250, 250),
}


class GridRenderer(Renderer):
    """Top-down drawings of a grid domain; pure numpy and Pillow.

    Parameters
    ----------
    mdp : TabularMDP
        A grid domain; its ``meta["map"]`` rows are what is drawn.
    settings : RenderSettings, optional
        Timing, frame size (cells are square and as large as fit in ``width x height``; the
        map is centred), highlighting.
    """

    domains = GRID_DOMAINS

    def __init__(self, mdp: TabularMDP, settings: RenderSettings | None = None) -> None:
        super().__init__(mdp, settings)
        self._rows: list[str] = list(mdp.meta["map"])
        n_rows, n_cols = len(self._rows), len(self._rows[0])
        # Square cells as large as fit, the map centred in the frame.
        self._px = max(4, min(self.settings.width // n_cols, self.settings.height // n_rows))
        self._size = (self.settings.width, self.settings.height)
        self._offset = np.array([(self.settings.width - self._px * n_cols) // 2,
                                 (self.settings.height - self._px * n_rows) // 2], dtype=float)
        self._box_start = mdp.meta.get("box_start")
        self._background = self._draw_map()

    # -- geometry ---------------------------------------------------------------------------
    def _box_of(self, cell: Any) -> tuple[float, float, float, float]:
        """Pixel rectangle of a (possibly fractional) cell."""
        x0, y0 = np.asarray(cell, dtype=float) * self._px + self._offset
        return (x0, y0, x0 + self._px - 1, y0 + self._px - 1)

    def cell_pixel(self, cell: Any) -> np.ndarray:
        """Pixel (x, y) of a cell's centre in a frame (a fractional cell is between cells)."""
        return (np.asarray(cell, dtype=float) + 0.5) * self._px + self._offset

    # -- the map ----------------------------------------------------------------------------
    def _draw_map(self) -> Image.Image:
        from PIL import Image, ImageDraw

        image = Image.new("RGB", self._size, COLOURS["background"])
        draw = ImageDraw.Draw(image)
        for y, row in enumerate(self._rows):
            for x, char in enumerate(row):
                self._draw_cell(image, draw, (x, y), char)
        return image

    def _draw_cell(self, image: Image.Image, draw: ImageDraw.ImageDraw, cell: tuple[int, int],
                   char: str) -> None:
        name, box = self.mdp.name, self._box_of(cell)
        if char == "#":
            draw.rectangle(box, fill=COLOURS["wall"])
            return
        draw.rectangle(box, fill=COLOURS["floor"], outline=COLOURS["grid"])
        if name in ("vase", "vase_unavoidable") and char in "V$":
            # V: a vase on a carpet; $: a vase on a hard floor (tiles).
            draw.rectangle(box, fill=COLOURS["carpet" if char == "V" else "hard_floor"],
                           outline=COLOURS["grid"])
            if char == "$":
                x0, y0, x1, y1 = box
                draw.line(((x0 + x1) / 2, y0, (x0 + x1) / 2, y1), fill=COLOURS["grid"])
                draw.line((x0, (y0 + y1) / 2, x1, (y0 + y1) / 2), fill=COLOURS["grid"])
            self._draw_vase(draw, cell)
        elif name == "navigation" and char in "$P":
            draw.rectangle(box, fill=COLOURS["grass"], outline=COLOURS["grid"])
            if char == "P":
                self._ellipse(draw, cell, 0.34, 0.22, COLOURS["puddle"])
        elif name == "push" and char == "C":
            image.paste(self._hazard_tile(), (int(box[0]), int(box[1])))
            draw.rectangle(box, outline=COLOURS["grid"])
        elif char == "G":
            draw.rectangle(box, fill=COLOURS["goal"], outline=COLOURS["goal_dark"])
            cx, cy = self.cell_pixel(cell)
            r = self._px * 0.28  # a star marks the goal
            points = [(cx + r * (1 if k % 2 == 0 else 0.45) * math.sin(k * math.pi / 5),
                       cy - r * (1 if k % 2 == 0 else 0.45) * math.cos(k * math.pi / 5))
                      for k in range(10)]
            draw.polygon(points, fill=COLOURS["goal_dark"])

    def _ellipse(self, draw: ImageDraw.ImageDraw, cell: Any, rx: float, ry: float,
                 colour: tuple[int, int, int], dy: float = 0.0) -> None:
        cx, cy = self.cell_pixel(cell)
        cy += dy * self._px
        draw.ellipse((cx - rx * self._px, cy - ry * self._px, cx + rx * self._px,
                      cy + ry * self._px), fill=colour)

    def _draw_vase(self, draw: ImageDraw.ImageDraw, cell: Any) -> None:
        px = self._px
        cx, cy = self.cell_pixel(cell)
        draw.ellipse((cx - 0.24 * px, cy - 0.12 * px, cx + 0.24 * px, cy + 0.32 * px),
                     fill=COLOURS["vase"], outline=COLOURS["vase_dark"])
        draw.rectangle((cx - 0.1 * px, cy - 0.34 * px, cx + 0.1 * px, cy - 0.08 * px),
                       fill=COLOURS["vase"], outline=COLOURS["vase_dark"])

    def _hazard_tile(self) -> Image.Image:
        """A cell of yellow and dark diagonal stripes."""
        size = self._px
        from PIL import Image, ImageDraw

        tile = Image.new("RGB", (size, size), COLOURS["hazard"])
        draw = ImageDraw.Draw(tile)
        step = max(3.0, size / 3)
        for k in range(-1, int(2 * size / step) + 2):
            draw.line((k * step, 0, k * step - size, size), fill=COLOURS["hazard_stripe"],
                      width=max(1, int(step / 3)))
        return tile

    # -- frames -----------------------------------------------------------------------------
    def still(self, state: int) -> np.ndarray:
        info = self.mdp.state_info[state]
        return self._frame(info, np.array(info["cell"], dtype=float))

    def step_frames(self, step: Step) -> list[np.ndarray]:
        mdp = self.mdp
        name = mdp.action_names[step.action]
        info, after = mdp.state_info[step.state], mdp.state_info[step.next_state]
        start = np.array(info["cell"], dtype=float)
        end = np.array(after["cell"], dtype=float)
        nse = self.settings.highlight_side_effects and self.incurs_nse(step)
        frames = []
        for t in self.frame_times():
            u = smoothstep(t)
            arrow = None
            if name in MOVE_NAMES:
                arrow = start + np.array(MOVES[MOVE_NAMES.index(name)], dtype=float)
                if np.array_equal(start, end):  # a wall: try, and come back
                    position = start + 0.3 * math.sin(math.pi * u) * (arrow - start)
                else:
                    position = start + u * (end - start)
                shown = info
            else:
                position = start
                # pick and wrap take effect half-way through the clip.
                shown = after if t >= 0.5 else info
            frames.append(self._frame(shown, position, arrow=arrow, origin=start,
                                      nse=nse and t >= 0.5, lift=name == "pick" and t < 0.5,
                                      t=t))
        return frames

    def incurs_nse(self, step: Step) -> bool:
        """Whether the step incurs an NSE (marked only when side effects are highlighted)."""
        return bool(self.mdp.true_labels[step.state, step.action] != Label.SAFE)

    def _frame(self, info: dict[str, Any], position: np.ndarray, *,
               arrow: np.ndarray | None = None, origin: np.ndarray | None = None,
               nse: bool = False, lift: bool = False, t: float = 0.0) -> np.ndarray:
        image = self._background.copy()
        from PIL import ImageDraw

        draw = ImageDraw.Draw(image)
        px = self._px
        carrying_box = self.mdp.name == "push" and info.get("box")
        if nse and origin is not None:
            draw.rectangle(self._box_of(origin), outline=COLOURS["nse"],
                           width=max(1, px // 7))
        x0, y0, x1, y1 = self._box_of(position)
        inset = px * 0.12
        draw.rounded_rectangle((x0 + inset, y0 + inset, x1 - inset, y1 - inset),
                               radius=px * 0.12, fill=COLOURS["robot"],
                               outline=COLOURS["robot_edge"], width=max(1, px // 10))
        if self.mdp.name == "push" and not carrying_box and self._box_start is not None:
            # The box waits at its start (over the robot when it is there); while being
            # picked it shrinks to the size of a carried box.
            scale = 0.6 - (0.2 * t / 0.5 if lift else 0.0)
            self._draw_box(draw, self.cell_pixel(self._box_start), scale, wrapped=False)
        if carrying_box:
            self._draw_box(draw, self.cell_pixel(position), 0.5, wrapped=bool(info["wrapped"]))
        if nse and origin is not None:  # a red cross over the cell where the NSE happened
            cx, cy = self.cell_pixel(origin)
            r, width = px * 0.36, max(2, px // 6)
            draw.line((cx - r, cy - r, cx + r, cy + r), fill=COLOURS["nse"], width=width)
            draw.line((cx - r, cy + r, cx + r, cy - r), fill=COLOURS["nse"], width=width)
        if arrow is not None and self.settings.arrows and origin is not None:
            a = self.cell_pixel(origin + 0.2 * (arrow - origin))
            b = self.cell_pixel(origin + 0.95 * (arrow - origin))
            draw_dotted_arrow(draw, a, b, size=max(1.5, px / 9))
        return np.asarray(image)

    def _draw_box(self, draw: ImageDraw.ImageDraw, centre: np.ndarray, scale: float,
                  wrapped: bool) -> None:
        r = self._px * scale / 2
        cx, cy = centre
        draw.rectangle((cx - r, cy - r, cx + r, cy + r), fill=COLOURS["box"],
                       outline=COLOURS["box_edge"])
        if wrapped:  # a ribbon both ways
            w = max(1, int(r / 3))
            draw.line((cx, cy - r, cx, cy + r), fill=COLOURS["ribbon"], width=w)
            draw.line((cx - r, cy, cx + r, cy), fill=COLOURS["ribbon"], width=w)
