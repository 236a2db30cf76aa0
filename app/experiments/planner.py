"""A study planned before recruiting: simulated participants through the real step machine.

``dry_run`` walks N simulated participants, each with preferences of their own
(``app.afs.preferences.draw_preferences``), through a protocol's step machine
(``app.study.machine``: the same ``new_session`` / ``answer_step`` the server calls), in the
protocol's counterbalanced orders; given a ``DryRunStudy`` it also stores every answer as the
server does, for the exports and the report a real study gives
(``app.experiments.dry_run_study``). A participant

* answers every query as the simulated human does (true labels, softmax over safe actions);
* in the learning conditions declines a query (skips it) with probability 1 - psi(f) of its
  format, and answers the format ratings with their own psi (as a percentage) and C (mapped
  from [1, 10] onto the item's scale), which is what a self-report protocol turns into D;
* answers every other questionnaire item with a seeded value on its scale.

What it writes is what the study's objective measures would give: one row per participant
and condition (NSE penalty, mild and severe occurrences per run of the learned policy, queries,
effort) and, per measure, the rANOVA across conditions with its effect size and the
participants needed for 80% power (``app.experiments.power``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from app.afs.human import SimulatedHuman
from app.afs.nse_model import ModelCache
from app.afs.preferences import COST_RANGE, PreferenceModel, draw_preferences
from app.afs.streams import series_seed, stream
from app.experiments.power import TARGET_POWER, EffectEstimate, estimate_effect
from app.study.bot import ParticipantBot
from app.study.context import SessionContext
from app.study.counterbalance import assign_order
from app.study.machine import Outcome, answer_step, current_step, new_session
from app.study.protocol import Protocol

if TYPE_CHECKING:
    from app.experiments.dry_run_study import DryRunStudy

#: The objective measures planned for: column of the results -> what it is.
MEASURES = {"mean_penalty": "NSE penalty per run", "nse_occurrences": "NSEs per run (mild + "
            "severe)", "mean_severe": "severe NSEs per run"}
#: The ratings questionnaire whose items D is read from (self-report protocols).
RATINGS = "format_ratings"
_NOW = "2026-01-01T00:00:00+00:00"  # a fixed clock: the dry run's records carry no real time
_CLOCK = datetime.fromisoformat(_NOW)


class PlannedParticipant(ParticipantBot):
    """A simulated participant with their own D: skips learning queries with 1 - psi(f) and
    rates each format with their psi and C."""

    def __init__(self, protocol: Protocol, preferences: PreferenceModel, seed: int) -> None:
        mdp = protocol.domain.load()
        human = SimulatedHuman(mdp, preferences, stream(seed, "human"),
                               ties=protocol.queries.about_the_same)
        super().__init__(mdp, human, stream(seed, "participant"))
        self.preferences = preferences
        self._format: str | None = None  # the format of the last query (its ratings follow)

    def answer(self, step: dict[str, Any]) -> dict[str, Any]:
        kind = step["kind"]
        if kind == "query":
            self._format = step["query"]["format"]
            psi = self.preferences.psi[self._format]
            if step["query"]["skippable"] and step["phase"] == "condition" and (
                    self.rng.random() >= psi):
                return {"skip": True}
        if kind == "questionnaire" and step["questionnaire"]["id"] == RATINGS and self._format:
            return {"answers": {item["id"]: self._rating(item)
                                for item in step["questionnaire"]["items"]}}
        return super().answer(step)

    def _rating(self, item: dict[str, Any]) -> float:
        low, high, unit = float(item["min"]), float(item["max"]), float(item["step"])
        if item["id"] == "psi":
            value = 100.0 * self.preferences.psi[self._format]
        elif item["id"] == "effort":
            share = (self.preferences.cost[self._format] - COST_RANGE[0]) / (
                COST_RANGE[1] - COST_RANGE[0])
            value = low + share * (high - low)
        else:
            return float(low + unit * int(self.rng.integers(0, round((high - low) / unit) + 1)))
        return float(min(high, max(low, low + unit * round((value - low) / unit))))


@dataclass
class DryRun:
    """What a dry run produced."""

    protocol: str
    results: pd.DataFrame  # one row per participant and condition
    effects: dict[str, EffectEstimate | None]
    seconds: float
    steps: int
    records: int
    stats: dict[str, Any] = field(default_factory=dict)


def dry_run(protocol: Protocol, participants: int, seed: int = 0,
            progress: Callable[[int], None] | None = None,
            study: DryRunStudy | None = None) -> DryRun:
    """Walk ``participants`` simulated participants through ``protocol``'s step machine.

    Parameters
    ----------
    protocol : Protocol
        A validated protocol (``app.study.protocol.load_protocol``).
    participants : int
        How many (at least 2, for the rANOVA).
    seed : int
        Base seed; participant i's seed is ``series_seed(seed, protocol.id, i)``.
    progress : callable, optional
        Called with the number of participants done after each.
    study : DryRunStudy, optional
        Where every participant and answer is also stored, as a real study's are (for its
        exports and report).

    Returns
    -------
    DryRun
    """
    if participants < 2:
        raise ValueError(f"--participants: need at least 2 for the rANOVA, got {participants}")
    start = time.perf_counter()
    ctx = SessionContext(protocol, protocol.domain.load(), ModelCache())
    orders = protocol.condition_orders()
    counts = [0] * len(orders)
    rows: list[dict[str, Any]] = []
    steps = records = 0
    for i in range(participants):
        order_index = assign_order(orders, counts)
        counts[order_index] += 1
        participant_seed = series_seed(seed, protocol.id, i)
        preferences = draw_preferences(participant_seed, tuple(protocol.formats))
        state, walked, written = _walk(ctx, list(orders[order_index]), participant_seed,
                                       PlannedParticipant(protocol, preferences,
                                                          participant_seed),
                                       study=study, index=i, order_index=order_index)
        steps, records = steps + walked, records + written
        rows += _rows(i + 1, state, preferences)
        if progress:
            progress(i + 1)
    results = pd.DataFrame(rows)
    effects = {m: _effect(results, m) for m in MEASURES}
    return DryRun(protocol.id, results, effects, time.perf_counter() - start, steps, records)


def _walk(ctx: SessionContext, order: list[str], seed: int, bot: PlannedParticipant,
          study: DryRunStudy | None = None, index: int = 0, order_index: int = 0
          ) -> tuple[dict[str, Any], int, int]:
    """One participant from the first step to done: (final state, steps, records); with
    ``study``, stored there as participant ``index`` of order ``order_index``."""
    first = state = new_session(ctx, order, seed, _NOW)
    outcomes: list[Outcome] = []
    steps = records = 0
    while True:
        step = current_step(ctx, state).model_dump(mode="json")
        if step["kind"] == "done":
            if study is not None:
                study.store(index, order_index, order, first, outcomes, _CLOCK)
            return state, steps, records
        outcome = answer_step(ctx, state, step["step_id"], bot.answer(step), _NOW)
        if study is not None:
            outcomes.append(outcome)
        state = outcome.state
        steps, records = steps + 1, records + len(outcome.records)


def _rows(participant: int, state: dict[str, Any], preferences: PreferenceModel
          ) -> list[dict[str, Any]]:
    out = []
    for position, condition in enumerate(state["order"]):
        result = state["results"][condition]
        history = state["learners"][condition]["history"]
        out.append({
            "participant": participant, "condition": condition, "position": position,
            "strategy": result["strategy"], "mean_penalty": result["mean_penalty"],
            "mean_mild": result["mean_mild"], "mean_severe": result["mean_severe"],
            "nse_occurrences": result["mean_mild"] + result["mean_severe"],
            "queries": result["queries"], "iterations": result["iterations"],
            "answered": sum(r["n_answered"] for r in history),
            "effort": sum(preferences.cost[r["format"]] for r in history if r["n_answered"]),
            **{f"psi_{f}": preferences.psi[f] for f in preferences.formats},
            **{f"cost_{f}": preferences.cost[f] for f in preferences.formats}})
    return out


def _effect(results: pd.DataFrame, measure: str) -> EffectEstimate | None:
    table = results.pivot(index="participant", columns="condition", values=measure)
    return estimate_effect(table.to_numpy())


def report_markdown(run: DryRun) -> str:
    """The dry run's report: per condition means, and the power of the planned rANOVA."""
    n = run.results["participant"].nunique()
    lines = [f"# Dry run of `{run.protocol}`: {n} simulated participants", "",
             f"Walked through the study's step machine in {run.seconds:.1f} s ({run.steps} "
             f"steps, {run.records} records). Each participant has their own psi and C per "
             "format (psi ~ U(0.2, 0.95), C ~ U(1, 10)), skips a learning query with "
             "probability 1 - psi and reports psi and C in the format ratings.", "",
             "## Per condition (mean ± standard error over participants)", "",
             "| condition | " + " | ".join(MEASURES) + " | queries | effort |",
             "|---|" + "---|" * (len(MEASURES) + 2)]
    grouped = run.results.groupby("condition", sort=False)
    for condition, g in grouped:
        cells = [f"{g[m].mean():.2f} ± {g[m].std(ddof=1) / np.sqrt(len(g)):.2f}"
                 for m in (*MEASURES, "queries", "effort")]
        lines.append(f"| {condition} | " + " | ".join(cells) + " |")
    lines += ["", f"## Power of the planned rANOVA across conditions (alpha 0.05, target "
              f"{TARGET_POWER:.0%})", "",
              "lambda_1 is the noncentrality one participant adds (bias-corrected); the "
              "participants needed assume sphericity.", "",
              "| measure | F | p | partial eta² | lambda_1 | power at n | participants for "
              "80% |", "|---|---|---|---|---|---|---|"]
    for measure, label in MEASURES.items():
        e = run.effects[measure]
        if e is None:
            lines.append(f"| {label} | - | - | - | - | - | no variance within participants |")
            continue
        needed = "not reached" if e.n_for_power is None else str(e.n_for_power)
        lines.append(f"| {label} | {e.F:.2f} | {e.p:.3g} | {e.partial_eta2:.3f} | "
                     f"{e.lambda_1:.3f} | {e.power_at_n:.2f} | {needed} |")
    return "\n".join(lines) + "\n"


def finished_at() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")
