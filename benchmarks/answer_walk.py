"""The walk of one answer from the route to the commit, measured: every function of ``app/``
that the answer passes through (a call whose arguments hold the posted body, its model, its
typed answer or its records), in order, with the form the answer has there; how often a
learner's saved state is read in that request; and the largest modules of ``app/``.

    .venv/bin/python benchmarks/answer_walk.py

It runs one participant of ``vase_pilot`` on a temporary SQLite database to the middle of a
learning round and traces the next answer (``sys.setprofile``), from the route function down.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path
from typing import Any

from app.afs.learner_config import SavedLearner
from app.api import service
from app.api.routes import steps as step_routes
from app.api.runtime import Runtime
from app.db.engine import make_engine, run_migrations, session_factory
from app.study.bodies import ClientTiming
from app.study.bot import ParticipantBot

ROOT = Path(__file__).resolve().parents[1]
APP = str(ROOT / "app")
#: The names an answer goes by as it is handed on.
CARRIERS = ("body", "answer", "records", "record")


def _walk_to_learning(db: Any, runtime: Runtime, token: str, bot: ParticipantBot,
                      ends_round: bool) -> None:
    """Answer until the participant is on a learning query whose answer ends its round (the
    learner observes and retrains in the request) or, with ``ends_round`` False, does not."""
    while True:
        step = service.get_step(db, runtime, token)
        if step.kind == "query" and step.phase == "condition":
            state = service.find_participant(db, token).state
            left = (len(state["learners"][step.condition]["pending"]["queries"])
                    - len(state["batch_answers"]))
            if (left == 1) == ends_round:
                return
        service.post_step(db, runtime, token, step.step_id, bot.answer(step.model_dump(
            mode="json")))


def _form(value: Any) -> str:
    if isinstance(value, list):
        return f"list[{type(value[0]).__name__}]" if value else "list"
    return type(value).__name__


def trace(call: Any) -> tuple[list[tuple[str, str, bool]], int]:
    """The hops of the answer during ``call()`` (each with whether the engine, ``app/afs``,
    called it) and the number of saved-learner reads."""
    hops: list[tuple[str, str, bool]] = []
    reads = [0]
    original = SavedLearner.from_state.__func__

    def counting(cls: type, state: Any) -> SavedLearner:
        reads[0] += 1
        return original(cls, state)

    def profile(frame: Any, event: str, arg: Any) -> None:
        if event != "call" or not frame.f_code.co_filename.startswith(APP):
            return
        names = frame.f_code.co_varnames[:frame.f_code.co_argcount
                                         + frame.f_code.co_kwonlyargcount]
        carried = [frame.f_locals[n] for n in names if n in CARRIERS and n in frame.f_locals]
        if isinstance(frame.f_locals.get("self"), ClientTiming):  # a body turning itself typed
            carried.insert(0, frame.f_locals["self"])
        if carried:
            where = Path(frame.f_code.co_filename).relative_to(ROOT)
            by_engine = frame.f_back.f_code.co_filename.startswith(f"{APP}/afs/")
            hops.append((f"{where}:{frame.f_code.co_qualname}", _form(carried[0]), by_engine))

    SavedLearner.from_state = classmethod(counting)  # type: ignore[method-assign]
    sys.setprofile(profile)
    try:
        call()
    finally:
        sys.setprofile(None)
        SavedLearner.from_state = classmethod(original)  # type: ignore[method-assign]
    return hops, reads[0]


def largest_modules(n: int = 5) -> list[tuple[int, str]]:
    sizes = [(len(p.read_text(encoding="utf-8").splitlines()), str(p.relative_to(ROOT)))
             for p in (ROOT / "app").rglob("*.py")]
    return sorted(sizes, reverse=True)[:n]


def main_line(hops: list[tuple[str, str, bool]]) -> list[tuple[str, str]]:
    """The hops not called by the engine (its own internals, such as a retraining learner's,
    are the engine's business), each once."""
    return list(dict.fromkeys((hop, form) for hop, form, by_engine in hops if not by_engine))


def walk(ends_round: bool) -> None:
    with tempfile.TemporaryDirectory() as folder:
        url = f"sqlite:///{folder}/walk.db"
        run_migrations(url)
        db = session_factory(make_engine(url))()
        runtime = Runtime()
        study = service.create_study(db, runtime, "vase_pilot")
        token = service.add_participants(db, runtime, study)[0].token
        bot = ParticipantBot.for_protocol(runtime.context(study).protocol, seed=3)
        _walk_to_learning(db, runtime, token, bot, ends_round)
        step = service.get_step(db, runtime, token)
        body = bot.answer(step.model_dump(mode="json"))
        hops, reads = trace(lambda: step_routes.post_step(token, step.step_id, db, runtime,
                                                          body))
        db.close()
    what = "the answer that ends a learning round" if ends_round else "a learning answer"
    print(f"{what} ({step.query.format}): {len(hops)} calls carry the answer")
    line = main_line(hops)
    print(f"  main line, {len(line)} hops:")
    for i, (hop, form) in enumerate(line, 1):
        print(f"  {i:2d}. {hop}  [{form}]")
    forms = list(dict.fromkeys(form for _, form, _ in hops))
    print(f"  forms of the answer: {' -> '.join(forms)}")
    print(f"  SavedLearner.from_state calls in the request: {reads}")


def main() -> None:
    walk(ends_round=False)
    walk(ends_round=True)
    print("largest modules of app/:")
    for lines, path in largest_modules():
        print(f"  {lines:4d}  {path}")


if __name__ == "__main__":
    main()
