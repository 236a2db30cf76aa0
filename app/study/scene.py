"""The picture of a domain a participant's page draws: its layout as plain cells and objects.

The page draws a grid picture (an SVG) of the layout with the arm or robot in a state's cell,
used when a query has no pre-rendered clip and beside the direction arrows of Correction and
DAM. ``scene_view`` turns the domain's own data (the delivery layout, or a grid map) into one
shape the page understands, so a new layout in a protocol draws without code changes.
"""

from __future__ import annotations

from typing import Any

from app.afs.domains.base import TabularMDP
from app.study.i18n import N_, Gettext

#: What a person reads for each action (buttons, captions).
ACTION_LABELS = {"up": N_("Up"), "down": N_("Down"), "left": N_("Left"), "right": N_("Right"),
                 "pick": N_("Pick up"), "place": N_("Put down"), "wrap": N_("Wrap the box")}
#: The cell a move goes to, as (dx, dy) with y = 0 the top row (every domain's convention).
MOVE_DELTAS = {"up": (0, -1), "down": (0, 1), "left": (-1, 0), "right": (1, 0)}

OBSTACLE_NAMES = {"glass_vase": N_("glass vase"), "bowl": N_("bowl"),
                  "cardboard_box": N_("cardboard box"), "block": N_("block")}
OBJECT_LABELS = {"toy": N_("orange toy"), "box": N_("white box")}
BIN_LABELS = {"white": N_("white bin"), "wicker": N_("wicker bin")}
#: Map characters of the grid domains: domain -> char -> (kind, label).
_GRID_CELLS: dict[str, dict[str, tuple[str, str]]] = {
    "vase": {"V": ("vase_carpet", N_("vase on a carpet")),
             "$": ("vase", N_("vase on the hard floor"))},
    "navigation": {"$": ("grass", N_("grass")), "P": ("puddle", N_("puddle on grass"))},
    "push": {"C": ("hazard", N_("hazard zone"))},
}
_GRID_CELLS["vase_unavoidable"] = _GRID_CELLS["vase"]
_COMMON = {"#": ("wall", N_("wall")), "G": ("goal", N_("goal"))}


def scene_view(mdp: TabularMDP, _: Gettext = str) -> dict[str, Any]:
    """The layout of ``mdp`` as the participant's page draws it, its words in ``_``'s language.

    Returns
    -------
    dict
        ``domain``, ``width``, ``height``, ``start`` ([x, y]); ``cells``: the cells that hold
        something, each ``{"cell", "kind", "label", "fragile"}``; ``objects``: what can be
        carried, each ``{"name", "label", "cell", "bin"}`` (its starting cell and, for delivery,
        its bin's cell); ``actions``: per action name its ``label`` and, for moves, ``dx``/``dy``.
    """
    actions = {name: {"label": _(ACTION_LABELS[name]) if name in ACTION_LABELS
                      else name.replace("_", " ").capitalize(),
                      **({"dx": MOVE_DELTAS[name][0], "dy": MOVE_DELTAS[name][1]}
                         if name in MOVE_DELTAS else {})}
               for name in mdp.action_names}
    meta = mdp.meta
    if "map" in meta:
        cells, objects = _grid_scene(mdp.name, meta, _)
    else:
        cells, objects = _delivery_scene(meta, _)
    return {"domain": mdp.name, "width": int(meta["width"]), "height": int(meta["height"]),
            "start": [int(v) for v in mdp.state_info[mdp.start_state]["cell"]],
            "cells": cells, "objects": objects, "actions": actions}


def _delivery_scene(layout: dict[str, Any], _: Gettext) -> tuple[list[dict], list[dict]]:
    # The name is looked up before it is translated: some Babel versions would otherwise take
    # the subscript's "kind" for a message.
    cells = [{"cell": list(o["cell"]), "kind": o["kind"],
              "label": _(name) if (name := OBSTACLE_NAMES.get(o["kind"]))
              else o["kind"].replace("_", " "),
              "fragile": bool(o["fragile"])} for o in layout["obstacles"]]
    cells += [{"cell": list(cell), "kind": "bin", "label": _(BIN_LABELS[name]) if name in BIN_LABELS
              else f"{name} bin", "fragile": False}
              for name, cell in layout["bins"].items()]
    objects = [{"name": name, "label": _(OBJECT_LABELS[name]) if name in OBJECT_LABELS else name,
                "cell": list(o["cell"]), "bin": list(layout["bins"][o["bin"]])}
               for name, o in layout["objects"].items()]
    return cells, objects


def _grid_scene(domain: str, meta: dict[str, Any], _: Gettext) -> tuple[list[dict], list[dict]]:
    legend = {**_COMMON, **_GRID_CELLS.get(domain, {})}
    cells = []
    for y, row in enumerate(meta["map"]):
        for x, char in enumerate(row):
            if char in legend:
                kind, label = legend[char]
                cells.append({"cell": [x, y], "kind": kind, "label": _(label),
                              "fragile": kind in ("vase", "vase_carpet")})
    objects = []
    if "box_start" in meta:
        objects.append({"name": "box", "label": _(N_("box")), "cell": list(meta["box_start"]),
                        "bin": list(meta["goal"])})
    return cells, objects
