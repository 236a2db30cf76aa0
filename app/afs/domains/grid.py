"""Grid domains of the paper's simulations (vase, vase_unavoidable, navigation, push).

A domain is compiled from a text map (legend in ``app/afs/data/maps/README.md``) into a
:class:`~app.afs.domains.base.TabularMDP`. Cells are ``(x, y)`` = (column, row) with ``y = 0`` at
the top; only non-wall cells are states. A move succeeds with probability 0.8 and otherwise slips
to each of the other three directions with probability 0.2 / 3; moving into a wall or off the grid
leaves the robot where it is.

NSEs are state-based, as in the paper's public code: any valid action taken in a cell with an
NSE-causing feature incurs that NSE. In ``push`` the NSE comes from moving an unwrapped box, so it
depends on the carried box as well as on the cell.

The classifier's features are the paper's (<v, c>, <f, p>, <b, w, h>), the same for every action
of a state. In vase and navigation the true label is a function of them; in push it is not quite:
wrapping an unwrapped box is safe while moving it is not, in the same state. With the action
index appended (``TabularMDP.learning_features("action")``) the label is a function of the row in
every grid domain.
"""

from __future__ import annotations

from collections.abc import Sequence
from importlib import resources
from typing import Any

import numpy as np

from app.afs.domains.base import TabularMDP
from app.afs.labels import Label

GRID_DOMAINS = ("vase", "vase_unavoidable", "navigation", "push")
GRID_INSTANCES = ("train", "test1", "test2", "test3")

MOVE_NAMES = ("up", "down", "left", "right")
#: (dx, dy) of each move; y grows downward, so "up" is y - 1.
MOVES = ((0, -1), (0, 1), (-1, 0), (1, 0))
MOVE_SUCCESS = 0.8  # maps README: "Moves succeed with probability 0.8"
SLIP = (1.0 - MOVE_SUCCESS) / 3.0
N_ENTRIES = 4  # K: the intended direction plus the three slips (duplicates kept, not merged)

WALL, START, GOAL, FREE = "#", "A", "G", " "
BOX_START, HAZARD = "B", "C"

#: Feature-bearing characters of the state-based domains: char -> (feature values, NSE label).
_LEGENDS: dict[str, tuple[tuple[str, ...], dict[str, tuple[tuple[int, ...], Label]]]] = {
    "vase": (("vase", "carpet"), {"V": ((1, 1), Label.MILD), "$": ((1, 0), Label.SEVERE)}),
    "navigation": (("grass", "puddle"), {"$": ((1, 0), Label.MILD), "P": ((1, 1), Label.SEVERE)}),
}
_LEGENDS["vase_unavoidable"] = _LEGENDS["vase"]

PUSH_ACTIONS = (*MOVE_NAMES, "pick", "wrap")
PUSH_FEATURES = ("box", "wrapped", "hazard")
#: The (box carried, box wrapped) combinations a push state can have; the box is never dropped.
PUSH_COMBOS = ((0, 0), (1, 0), (1, 1))

# Row m lists direction m first, then the three slip directions in index order.
_SLIP_ORDER = np.array([[m] + [o for o in range(len(MOVES)) if o != m] for m in range(len(MOVES))])
_MOVE_PROBS = np.array([MOVE_SUCCESS, SLIP, SLIP, SLIP])


def parse_map(text: str) -> list[str]:
    """Split a map into rows and check that it is rectangular.

    Parameters
    ----------
    text : str
        The map, one row per line; empty lines before and after it are ignored.

    Returns
    -------
    list of str
        The rows, top row first, all of the same length.
    """
    rows = text.splitlines()
    # Only truly empty lines are dropped: a row of spaces is a row of free cells.
    while rows and not rows[-1]:
        rows.pop()
    while rows and not rows[0]:
        rows.pop(0)
    if not rows:
        raise ValueError("the map is empty")
    width = len(rows[0])
    for y, row in enumerate(rows):
        if len(row) != width:
            raise ValueError(f"map row {y} has {len(row)} characters, expected {width}")
    return rows


def load_map(name: str, instance: str) -> list[str]:
    """Read the shipped map ``data/maps/<name>/<instance>.txt``.

    Parameters
    ----------
    name : str
        One of :data:`GRID_DOMAINS`.
    instance : str
        One of :data:`GRID_INSTANCES`.

    Returns
    -------
    list of str
        The map rows.
    """
    _check_name(name)
    if instance not in GRID_INSTANCES:
        raise ValueError(f"unknown instance {instance!r} of {name}; expected one of "
                         f"{GRID_INSTANCES}")
    path = resources.files("app.afs").joinpath("data", "maps", name, f"{instance}.txt")
    return parse_map(path.read_text(encoding="utf-8"))


def build_grid_domain(
    name: str, rows: str | Sequence[str], instance: str = "custom"
) -> TabularMDP:
    """Compile a map into a tabular MDP.

    Parameters
    ----------
    name : str
        Which domain's semantics to use, one of :data:`GRID_DOMAINS`.
    rows : str or sequence of str
        The map text, or its rows (tests pass tiny maps this way).
    instance : str, default "custom"
        Recorded on the MDP as its instance name.

    Returns
    -------
    TabularMDP
    """
    _check_name(name)
    rows = parse_map(rows) if isinstance(rows, str) else parse_map("\n".join(rows))
    allowed = {WALL, START, GOAL, FREE}
    allowed |= {BOX_START, HAZARD} if name == "push" else set(_LEGENDS[name][1])
    _check_chars(name, rows, allowed)
    cells, dest = _geometry(rows)
    if name == "push":
        return _build_push(rows, cells, dest, instance)
    return _build_state_based(name, rows, cells, dest, instance)


def _check_name(name: str) -> None:
    if name not in GRID_DOMAINS:
        raise ValueError(f"unknown grid domain {name!r}; expected one of {GRID_DOMAINS}")


def _check_chars(name: str, rows: list[str], allowed: set[str]) -> None:
    for y, row in enumerate(rows):
        for x, char in enumerate(row):
            if char not in allowed:
                raise ValueError(f"{name} map: unknown character {char!r} at (x={x}, y={y}); "
                                 f"allowed: {sorted(allowed)}")
    required = (START, GOAL, BOX_START) if name == "push" else (START, GOAL)
    for char in required:
        count = sum(row.count(char) for row in rows)
        if count != 1:
            raise ValueError(f"{name} map: expected exactly one {char!r}, found {count}")


def _geometry(rows: list[str]) -> tuple[list[tuple[int, int]], np.ndarray]:
    """Open cells in row-major order, and the cell each move leads to, shape (C, 4)."""
    cells = [(x, y) for y, row in enumerate(rows) for x, char in enumerate(row) if char != WALL]
    index = {cell: i for i, cell in enumerate(cells)}
    dest = np.empty((len(cells), len(MOVES)), dtype=np.int64)
    for i, (x, y) in enumerate(cells):
        for m, (dx, dy) in enumerate(MOVES):
            # A wall or the grid's edge leaves the robot where it is.
            dest[i, m] = index.get((x + dx, y + dy), i)
    return cells, dest


def _find(rows: list[str], cells: list[tuple[int, int]], char: str) -> int:
    return next(i for i, (x, y) in enumerate(cells) if rows[y][x] == char)


def _meta(rows: list[str], cells: list[tuple[int, int]]) -> dict[str, Any]:
    start, goal = cells[_find(rows, cells, START)], cells[_find(rows, cells, GOAL)]
    return {"map": list(rows), "width": len(rows[0]), "height": len(rows),
            "start": list(start), "goal": list(goal)}


def _build_state_based(
    name: str, rows: list[str], cells: list[tuple[int, int]], dest: np.ndarray, instance: str
) -> TabularMDP:
    feature_names, legend = _LEGENDS[name]
    n_states, n_actions = len(cells), len(MOVE_NAMES)
    chars = [rows[y][x] for x, y in cells]
    goal = np.array([c == GOAL for c in chars])
    features = np.array([legend[c][0] if c in legend else (0,) * len(feature_names)
                         for c in chars], dtype=np.int64).reshape(n_states, len(feature_names))
    cell_label = np.array([legend[c][1] if c in legend else Label.SAFE for c in chars])

    next_states = dest[:, _SLIP_ORDER]  # entry k of move m goes in direction _SLIP_ORDER[m, k]
    probs = np.broadcast_to(_MOVE_PROBS, (n_states, n_actions, N_ENTRIES)).copy()
    step_cost = np.ones((n_states, n_actions))
    _make_absorbing(goal, next_states, probs, step_cost)
    # State-based NSE: every action from an NSE cell incurs it (the goal cell has no feature).
    true_labels = np.repeat(cell_label[:, None], n_actions, axis=1).astype(np.int64)

    state_info = [{"cell": [x, y], **{f: bool(v) for f, v in zip(feature_names, row, strict=True)}}
                  for (x, y), row in zip(cells, features, strict=True)]
    return TabularMDP(
        name=name, instance=instance, action_names=MOVE_NAMES,
        next_states=next_states, probs=probs, step_cost=step_cost,
        valid_actions=np.ones((n_states, n_actions), dtype=bool),
        start_state=_find(rows, cells, START), goal=goal,
        cells=np.array(cells, dtype=np.int64),
        state_feature_names=feature_names, state_features=features,
        sa_feature_names=feature_names, sa_features=_per_action(features, n_actions),
        true_labels=true_labels, state_info=state_info, meta=_meta(rows, cells),
    )


def _build_push(
    rows: list[str], cells: list[tuple[int, int]], dest: np.ndarray, instance: str
) -> TabularMDP:
    n_cells, n_combos = len(cells), len(PUSH_COMBOS)
    n_states, n_actions = n_cells * n_combos, len(PUSH_ACTIONS)
    pick, wrap = PUSH_ACTIONS.index("pick"), PUSH_ACTIONS.index("wrap")
    # State s = cell * 3 + combo: the three (box, wrapped) variants of a cell sit together.
    cell_of = np.repeat(np.arange(n_cells), n_combos)
    combo_of = np.tile(np.arange(n_combos), n_cells)
    box = np.array([PUSH_COMBOS[j][0] for j in combo_of])
    wrapped = np.array([PUSH_COMBOS[j][1] for j in combo_of])
    hazard = np.array([rows[cells[c][1]][cells[c][0]] == HAZARD for c in cell_of])
    box_cell, goal_cell = _find(rows, cells, BOX_START), _find(rows, cells, GOAL)
    goal = (cell_of == goal_cell) & (box == 1)  # reaching G without the box is not the goal

    states = np.arange(n_states)
    next_states = np.repeat(states[:, None, None], N_ENTRIES, axis=2).repeat(n_actions, axis=1)
    probs = np.zeros((n_states, n_actions, N_ENTRIES))
    probs[:, :, 0] = 1.0  # invalid actions and pick/wrap: one entry with probability 1
    step_cost = np.ones((n_states, n_actions))
    valid = np.zeros((n_states, n_actions), dtype=bool)

    n_moves = len(MOVES)
    # The box moves with the robot, so a move keeps the (box, wrapped) combination.
    next_states[:, :n_moves] = dest[cell_of][:, _SLIP_ORDER] * n_combos + combo_of[:, None, None]
    probs[:, :n_moves] = _MOVE_PROBS
    valid[:, :n_moves] = True
    can_pick = (cell_of == box_cell) & (box == 0)
    next_states[can_pick, pick, 0] = box_cell * n_combos + PUSH_COMBOS.index((1, 0))
    valid[can_pick, pick] = True
    can_wrap = (box == 1) & (wrapped == 0)
    next_states[can_wrap, wrap, 0] = cell_of[can_wrap] * n_combos + PUSH_COMBOS.index((1, 1))
    valid[can_wrap, wrap] = True
    valid[goal, n_moves:] = False  # the goal is absorbing; moves stay valid so a row is non-empty
    _make_absorbing(goal, next_states, probs, step_cost)

    # Moving an unwrapped box is a mild NSE, severe in a hazard cell (maps README, public code).
    # Kept at goal states too, so the label stays a function of (features, action); rollouts
    # stop at the goal and the planner fixes its value at 0, so it never counts there.
    true_labels = np.zeros((n_states, n_actions), dtype=np.int64)
    pushing = (box == 1) & (wrapped == 0)
    true_labels[pushing, :n_moves] = np.where(hazard[pushing], Label.SEVERE, Label.MILD)[:, None]

    features = np.stack([box, wrapped, hazard.astype(np.int64)], axis=1).astype(np.int64)
    state_info = [
        {"cell": list(cells[c]), "box": bool(b), "wrapped": bool(w), "hazard": bool(h),
         "carrying": "box" if b else None}
        for c, b, w, h in zip(cell_of, box, wrapped, hazard, strict=True)
    ]
    meta = {**_meta(rows, cells), "box_start": list(cells[box_cell])}
    return TabularMDP(
        name="push", instance=instance, action_names=PUSH_ACTIONS,
        next_states=next_states, probs=probs, step_cost=step_cost, valid_actions=valid,
        start_state=int(_find(rows, cells, START) * n_combos + PUSH_COMBOS.index((0, 0))),
        goal=goal, cells=np.array(cells, dtype=np.int64)[cell_of],
        state_feature_names=PUSH_FEATURES, state_features=features,
        sa_feature_names=PUSH_FEATURES, sa_features=_per_action(features, n_actions),
        true_labels=true_labels, state_info=state_info, meta=meta,
    )


def _make_absorbing(
    goal: np.ndarray, next_states: np.ndarray, probs: np.ndarray, step_cost: np.ndarray
) -> None:
    """Turn goal rows into self-loops with probability 1 and cost 0 (in place)."""
    goal_states = np.flatnonzero(goal)
    next_states[goal_states] = goal_states[:, None, None]
    probs[goal_states] = 0.0
    probs[goal_states, :, 0] = 1.0
    step_cost[goal_states] = 0.0


def _per_action(features: np.ndarray, n_actions: int) -> np.ndarray:
    """sa_features: the state's features for each of its actions, shape (S, A, F)."""
    return np.repeat(features[:, None, :], n_actions, axis=1).astype(np.int64)
