"""What the console shows about one participant: preference model, queries, learning, results.

``participant_detail`` gathers, per condition, the queries asked (format, state, answer,
response time), the learner's iterations (format chosen, critical states, the utility of every
format, V_f), the learned policy's result on the true NSEs, and the learned NSE labels beside the
true ones as grids (:func:`label_grids`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sqlalchemy.orm import Session

from app.afs.domains.base import TabularMDP
from app.afs.formats import get_format
from app.afs.labels import LABEL_NAMES
from app.afs.strategies import restore_learner
from app.analysis.catalogue import seconds_between
from app.db import crud
from app.db.models import ConditionResult, Iteration, Participant, PreferenceEstimate, Response
from app.db.models import StepLog as StepRow
from app.study.protocol import Protocol


def label_grids(mdp: TabularMDP, labels: np.ndarray) -> list[dict[str, Any]]:
    """The NSE labels as pictures of the grid: one layer of cells per situation.

    In ``delivery`` an NSE is a collision where a move leads, and depends on what the arm
    carries, so there is a layer per carried object, each cell holding the severest label of
    moving into it. In the grid domains the NSE is the cell's own (state-based): one layer, each
    cell holding the severest label of acting there. Cells without a state (walls) are None.
    """
    width = int(mdp.cells[:, 0].max()) + 1
    height = int(mdp.cells[:, 1].max()) + 1
    valid = mdp.valid_actions
    if mdp.name == "delivery":
        layers = []
        for hand, title in (("toy", "carrying the toy"), ("box", "carrying the box")):
            grid = np.full((height, width), -1)
            for s, info in enumerate(mdp.state_info):
                if info.get("carrying") != hand:
                    continue
                for a in np.flatnonzero(valid[s]):
                    if mdp.action_names[a] not in ("up", "down", "left", "right"):
                        continue
                    x, y = mdp.cells[mdp.intended_next_state(s, int(a))]
                    grid[y, x] = max(grid[y, x], int(labels[s, a]))
            layers.append((hand, title, grid))
    else:
        grid = np.full((height, width), -1)
        for s in range(mdp.n_states):
            x, y = mdp.cells[s]
            grid[y, x] = max(grid[y, x], int(labels[s][valid[s]].max()))
        layers = [("cell", "acting in the cell", grid)]
    return [{"id": key, "title": title,
             "cells": [[None if v < 0 else int(v) for v in row] for row in grid]}
            for key, title, grid in layers]


def domain_picture(mdp: TabularMDP) -> dict[str, Any]:
    """Size and landmarks of the grid for drawing (obstacles, objects, bins, start, goal)."""
    width = int(mdp.cells[:, 0].max()) + 1
    height = int(mdp.cells[:, 1].max()) + 1
    marks = []
    meta = mdp.meta or {}
    if mdp.name == "delivery":
        marks += [{"cell": o["cell"], "text": o["kind"].replace("_", " "),
                   "kind": "fragile" if o["fragile"] else "obstacle"}
                  for o in meta.get("obstacles", [])]
        marks += [{"cell": o["cell"], "text": name, "kind": "object"}
                  for name, o in meta.get("objects", {}).items()]
        marks += [{"cell": cell, "text": f"{name} bin", "kind": "bin"}
                  for name, cell in meta.get("bins", {}).items()]
        start = meta.get("start")
    else:
        rows = meta.get("map", [])  # cells are in the map's own coordinates
        for y in range(height):
            for x in range(width):
                ch = _char(rows, x, y)
                if ch not in (" ", ".", "", "#", "A", "G"):  # walls are drawn as walls
                    marks.append({"cell": [x, y], "text": ch, "kind": "map"})
        start = meta.get("start")
        if meta.get("goal"):
            marks.append({"cell": meta["goal"], "text": "goal", "kind": "goal"})
    walls = np.ones((height, width), dtype=bool)
    walls[mdp.cells[:, 1], mdp.cells[:, 0]] = False
    return {"width": width, "height": height, "start": start, "marks": marks,
            "walls": [[bool(v) for v in row] for row in walls],
            "label_names": list(LABEL_NAMES)}


def _char(rows: list[str], x: int, y: int) -> str:
    return rows[y][x] if 0 <= y < len(rows) and 0 <= x < len(rows[y]) else ""


def participant_detail(session: Session, protocol: Protocol, mdp: TabularMDP,
                       participant: Participant) -> dict[str, Any]:
    """Everything the console's participant page shows, as JSON-ready data."""
    pid = participant.id
    steps = {r.step_id: r for r in crud.participant_rows(session, StepRow, pid)}
    responses = crud.participant_rows(session, Response, pid)
    iterations = crud.participant_rows(session, Iteration, pid)
    results = {r.condition: r for r in crud.participant_rows(session, ConditionResult, pid)}
    preferences = crud.participant_rows(session, PreferenceEstimate, pid)
    state = participant.state
    cells = [mdp.state_info[s]["cell"] for s in range(mdp.n_states)]

    def query_row(r: Response) -> dict[str, Any]:
        step = steps.get(r.step_id)
        return {"step_id": r.step_id, "iteration": r.iteration, "format": r.format,
                "state": r.state, "cell": r.cell, "robot_action": r.action, "options": r.options,
                "answer": r.answer, "skipped": r.skipped,
                "labels": [[s, a, LABEL_NAMES[label]] for s, a, label in r.labels],
                "response_time_s": (seconds_between(step.served_at, step.answered_at)
                                    if step else None),
                "client_time_ms": step.client_time_ms if step else None}

    conditions = []
    for position, name in enumerate(participant.condition_order):
        spec = protocol.condition(name)
        learner_state = state.get("learners", {}).get(name)
        result = results.get(name)
        picture = None
        if learner_state is not None:
            learned = restore_learner(mdp, learner_state).q
            rollout = state.get("results", {}).get(name, {}).get("rollout")
            picture = {"true": label_grids(mdp, mdp.true_labels),
                       "learned": label_grids(mdp, learned),
                       "rollout": rollout["cells"] if rollout else None,
                       "accuracy": float(np.mean(learned[mdp.valid_actions]
                                                 == mdp.true_labels[mdp.valid_actions]))}
        status = ("done" if result is not None else "running" if learner_state is not None
                  else "not started")
        conditions.append({
            "name": name, "strategy": spec.strategy, "position": position, "status": status,
            "budget": spec.budget,
            "result": None if result is None else {
                "nse_penalty": result.mean_penalty, "mild_nse": result.mean_mild,
                "severe_nse": result.mean_severe, "task_cost": result.mean_cost,
                "budget_used": result.budget_used, "iterations": result.iterations,
                "queries": result.queries},
            "iterations": [{"t": it.t, "format": it.format, "received": it.received,
                            "budget": it.budget,
                            "states": [cells[s] for s in it.detail.get("states", [])],
                            "utilities": it.detail.get("utilities") or {},
                            "values": it.detail.get("values") or {},
                            "kl_omega": it.detail.get("kl_omega")}
                           for it in iterations if it.condition == name],
            "queries": [query_row(r) for r in responses if r.condition == name],
            "picture": picture})
    return {
        "formats": [{"id": f, "title": get_format(f).title} for f in protocol.formats],
        "preferences": [{"format": p.format, "title": get_format(p.format).title, "psi": p.psi,
                         "cost": p.cost, "beta": p.beta, "source": p.source}
                        for p in preferences],
        "training": [query_row(r) for r in responses if r.phase == "training"],
        "conditions": conditions,
        "domain": domain_picture(mdp),
    }
