"""The ``afs-study`` command line."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

#: command -> (the module that adds its arguments and runs it, its help).
COMMANDS = {
    "demo": ("app.afs.demo", "a quick simulated AFS run that prints what the robot learned"),
    "simulate": ("app.experiments.command",
                 "the paper's simulated experiments: results, summary tables, plots"),
    "dry-run": ("app.experiments.dry_run_command",
                "walk simulated participants through a protocol: the study's exports and "
                "report, and the power of its objective measures"),
    "render": ("app.render.command", "pre-render every robot clip a study of a domain can show"),
    "serve": ("app.api.serve",
              "run the study server (SQLite by default, PostgreSQL via --database-url)"),
    "migrate": ("app.db.migrate",
                "bring the database to the newest schema (once, before the hosts start)"),
    "export": ("app.analysis.export_command",
               "write a study's exports (long, wide, per query, ...) and codebook"),
    "analyze": ("app.analysis.analyze_command",
                "the paper's analysis of a study or an exported CSV: report, box plots"),
}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser; with ``only``, just that command's module is imported (and its arguments).

    A command module brings its libraries (pandas, plotting, rendering), so none is imported
    before it is asked for: ``serve`` then holds none it does not use, nor do its workers, which
    are started by re-importing this module (multiprocessing's spawn)."""
    parser = argparse.ArgumentParser(prog="afs-study", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    for name, (module, text) in COMMANDS.items():
        sub = commands.add_parser(name, help=text)
        if only in (None, name):
            importlib.import_module(module).add_arguments(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(argv[0] if argv and argv[0] in COMMANDS else None)
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except ValueError as exc:
        print(f"afs-study {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
