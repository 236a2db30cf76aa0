"""The ``afs-study`` command line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from app.afs import demo
from app.analysis import analyze_command, export_command
from app.api import serve
from app.db import migrate as migrate_command
from app.experiments import command as simulate_command
from app.experiments import dry_run_command
from app.render import command as render_command


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="afs-study", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    demo.add_arguments(commands.add_parser(
        "demo", help="a quick simulated AFS run that prints what the robot learned"))
    simulate_command.add_arguments(commands.add_parser(
        "simulate", help="the paper's simulated experiments: results, summary tables, plots"))
    dry_run_command.add_arguments(commands.add_parser(
        "dry-run", help="walk simulated participants through a protocol: the study's "
                        "exports and report, and the power of its objective measures"))
    render_command.add_arguments(commands.add_parser(
        "render", help="pre-render every robot clip a study of a domain can show"))
    serve.add_arguments(commands.add_parser(
        "serve", help="run the study server (SQLite by default, PostgreSQL via --database-url)"))
    migrate_command.add_arguments(commands.add_parser(
        "migrate", help="bring the database to the newest schema (once, before the hosts start)"))
    export_command.add_arguments(commands.add_parser(
        "export", help="write a study's exports (long, wide, per query, ...) and codebook"))
    analyze_command.add_arguments(commands.add_parser(
        "analyze", help="the paper's analysis of a study or an exported CSV: report, box plots"))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except ValueError as exc:
        print(f"afs-study {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
