"""``afs-study dry-run``: simulate a study's participants before recruiting, with power."""

from __future__ import annotations

import argparse
import json

from app.experiments.command import check_output_dir
from app.experiments.planner import dry_run, finished_at, report_markdown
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
    protocol = load_protocol(args.protocol)
    result = dry_run(protocol, args.participants, seed=args.seed)
    out.mkdir(parents=True, exist_ok=True)
    result.results.to_csv(out / "participants.csv", index=False)
    (out / "report.md").write_text(report_markdown(result))
    (out / "power.json").write_text(json.dumps({
        "protocol": result.protocol, "participants": args.participants, "seed": args.seed,
        "seconds": round(result.seconds, 2), "steps": result.steps, "records": result.records,
        "finished_at": finished_at(),
        "measures": {m: None if e is None else e.to_dict() for m, e in result.effects.items()},
    }, indent=2) + "\n")
    print(f"{args.participants} participants of {result.protocol} in {result.seconds:.1f} s; "
          f"wrote participants.csv, report.md, power.json to {out}")
    return 0
