"""``afs-study export --study ID --out DIR [--include-withdrawn] [--include-test]``: every export
of a study, and its codebook."""

from __future__ import annotations

import argparse

from app.analysis.exports import EXPORT_NAMES


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = ("Write every export of a study as CSV (" + ", ".join(EXPORT_NAMES)
                          + ") and codebook.md into a directory.")
    parser.add_argument("--study", type=int, required=True, help="the study's id")
    parser.add_argument("--out", required=True, help="directory to write into")
    parser.add_argument("--database-url", default=None,
                        help="SQLAlchemy URL; default: AFS_DATABASE_URL or the server's SQLite "
                             "file (var/afs-study.db)")
    add_inclusion_arguments(parser)
    parser.set_defaults(run=run)


def add_inclusion_arguments(parser: argparse.ArgumentParser) -> None:
    """``--include-withdrawn`` and ``--include-test`` (export and analyze share them)."""
    parser.add_argument("--include-withdrawn", action="store_true",
                        help="include withdrawn participants (left out by default)")
    parser.add_argument("--include-test", action="store_true",
                        help="include test participants, the experimenter's previews (left "
                             "out by default)")


def run(args: argparse.Namespace) -> int:
    from app.analysis.exports import StudyExport

    with open_study(args.database_url, args.study) as (session, study):
        written = StudyExport(session, study, include_withdrawn=args.include_withdrawn,
                              include_test=args.include_test).write(args.out)
    for path in written:
        print(path)
    return 0


class open_study:  # noqa: N801 - used as a context manager, like open()
    """``with open_study(url, id) as (session, study)``: the study, or ValueError if absent."""

    def __init__(self, database_url: str | None, study_id: int) -> None:
        self.database_url = database_url
        self.study_id = study_id

    def __enter__(self):
        from app.config import Settings
        from app.db import crud
        from app.db.engine import make_engine, session_factory

        url = self.database_url or Settings().resolved_database_url()
        self.engine = make_engine(url)
        self.session = session_factory(self.engine)()
        study = crud.get_study(self.session, self.study_id)
        if study is None:
            self.__exit__()
            raise ValueError(f"no study with id {self.study_id} in {url}")
        return self.session, study

    def __exit__(self, *exc) -> None:
        self.session.close()
        self.engine.dispose()
