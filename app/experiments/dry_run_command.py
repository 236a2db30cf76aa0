"""``afs-study dry-run``: simulate a study's participants before recruiting, with power.

Writes into ``--out``: what a real study of the protocol would give, and the power estimate:

* ``exports/``: every export of the study (the CSV tables, ``codebook.md``, ``provenance.json``)
  as the experimenter's ``exports.zip`` holds them;
* ``report/``: the study's report (report.md, report.html, analysis.json, anova.csv,
  descriptives.csv, posthoc.csv, figures/) as ``report.zip`` holds it;
* ``power.json`` and ``power.md``: per objective measure the rANOVA, its effect size and the
  participants needed for 80% power;
* ``simulated_participants.csv``: per participant and condition the objective measures with
  the participant's drawn psi and C;
* ``study.db``: the study's database (``afs-study export`` / ``analyze`` with
  ``--database-url sqlite:///DIR/study.db --study 1``).
"""

from __future__ import annotations

import argparse
import json
import time

from app.experiments.command import check_output_dir
from app.experiments.dry_run_study import DryRunStudy
from app.experiments.planner import _CLOCK, dry_run, finished_at, report_markdown
from app.study.protocol import load_protocol


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--protocol", required=True, metavar="NAME",
                        help="a shipped protocol's name or a protocol file")
    parser.add_argument("--participants", required=True, type=int, metavar="N",
                        help="simulated participants (at least 2)")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="base seed (default 0)")
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="output directory (must not exist, or be empty)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    out = check_output_dir(args.out)
    if args.seed < 0:
        raise ValueError(f"--seed: must be at least 0, got {args.seed}")
    if args.participants < 2:
        raise ValueError(f"--participants: need at least 2 for the rANOVA, got "
                         f"{args.participants}")
    protocol = load_protocol(args.protocol)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    with DryRunStudy(out / "study.db", protocol, args.seed, _CLOCK) as study:
        result = dry_run(protocol, args.participants, seed=args.seed, study=study)
        study.write_exports(out / "exports")
        study.write_report(out / "report")
    seconds = time.perf_counter() - start
    result.results.to_csv(out / "simulated_participants.csv", index=False)
    (out / "power.md").write_text(report_markdown(result))
    (out / "power.json").write_text(json.dumps({
        "protocol": result.protocol, "participants": args.participants, "seed": args.seed,
        "seconds": round(result.seconds, 2), "steps": result.steps, "records": result.records,
        "finished_at": finished_at(),
        "measures": {m: None if e is None else e.to_dict() for m, e in result.effects.items()},
    }, indent=2) + "\n")
    print(f"{args.participants} participants of {result.protocol}: walked in "
          f"{result.seconds:.1f} s, stored, exported and reported in {seconds:.1f} s; wrote "
          f"exports/, report/, power.md, power.json, simulated_participants.csv and study.db "
          f"to {out}")
    return 0
