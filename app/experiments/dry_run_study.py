"""A dry run kept as a study: its participants stored, exported and analysed as a real study's.

The simulated participants of ``app.experiments.planner.dry_run`` are written into a SQLite
database of their own by the write functions the server uses (``app.db.crud``): the study with
its protocol snapshot, each participant with their first state, every answer's records and
the state after the last answer (``save_answers``: the rows ``app.api.service.post_step``
writes one answer at a time, in one transaction per participant). What a real study's
experimenter downloads is then computed by the same code from the same tables:

* the exports (``app.analysis.exports.StudyExport.files``: every CSV table, the codebook, the
  provenance), as ``exports.zip`` and ``afs-study export`` give them;
* the report (``app.analysis.pipeline.analyze_study`` and ``app.analysis.report.write_report``:
  report.md / .html, analysis.json, the result tables and the figures), as ``report.zip`` and
  ``afs-study analyze`` give it.

The database stays in the output directory, so ``afs-study export`` and ``afs-study analyze``
(``--database-url sqlite:///DIR/study.db --study 1``) work on it as on a real study's.
"""

from __future__ import annotations

from datetime import datetime
from pathlib import Path
from typing import Any

from sqlalchemy import event

from app.db import crud
from app.db.engine import make_engine, run_migrations, session_factory
from app.study.machine import Outcome
from app.study.protocol import Protocol


class DryRunStudy:
    """The dry run's study in the SQLite database at ``path`` (created; must not exist).

    Parameters
    ----------
    path : Path
        The database file.
    protocol : Protocol
        The protocol walked; its snapshot is the study's, as a real study freezes it.
    seed : int
        The dry run's base seed (the study's seed in the exports' provenance).
    now : datetime
        The study's creation time (the dry run's fixed clock).
    """

    def __init__(self, path: Path, protocol: Protocol, seed: int, now: datetime) -> None:
        if path.exists():
            raise ValueError(f"{path} already exists")
        self.url = f"sqlite:///{path}"
        run_migrations(self.url)
        self.engine = make_engine(self.url)
        # A simulation that is lost in a crash is simply run again: no flush to disk per answer
        # (the server's FULL is for answers a participant was told are saved).
        event.listen(self.engine, "connect", _no_sync)
        self.session = session_factory(self.engine)()
        self.study = crud.create_study(self.session, code="dryrun", protocol_name=protocol.id,
                                       protocol=protocol.model_dump(mode="json"), seed=seed,
                                       now=now)

    def store(self, index: int, order_index: int, order: list[str], first: dict[str, Any],
              outcomes: list[Outcome], now: datetime) -> None:
        """Participant ``index`` (0-based) with their condition order, first state and every
        answer's records; the done step ends the session, as served."""
        participant = crud.add_participant(
            self.session, study=self.study, token=f"dry-run-participant-{index:06d}",
            order_index=order_index, condition_order=order, state=first, now=now,
            label=f"simulated {index + 1}")
        last = outcomes[-1] if outcomes else None
        ended = last.state.get("outcome") if last and last.step.kind == "done" else None
        # One transaction per participant: the rows are those of one save per answer.
        crud.save_answers(self.session, participant=participant,
                          answers=[(o.state, o.records) for o in outcomes] or [(first, [])],
                          now=now, ended=ended)

    def write_exports(self, out: Path) -> list[Path]:
        """Every export file of the study into ``out``."""
        from app.analysis.exports import StudyExport

        return StudyExport(self.session, self.study).write(out)

    def write_report(self, out: Path) -> list[Path]:
        """The study's report (the paper's analysis) into ``out``."""
        from app.analysis.exports import StudyExport
        from app.analysis.pipeline import analyze_study
        from app.analysis.report import write_report

        analysis, scores = analyze_study(StudyExport(self.session, self.study))
        n = len(self.study.participants)
        return write_report(analysis, scores, out, title=f"Analysis of the dry run of "
                            f"{self.study.protocol_name} ({n} simulated participants)")

    def close(self) -> None:
        self.session.close()
        self.engine.dispose()

    def __enter__(self) -> DryRunStudy:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _no_sync(dbapi_connection: Any, _record: Any) -> None:
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA synchronous=OFF")
    cursor.close()
