"""Time of a dry run: N simulated participants through a protocol's step machine.

Run: ``.venv/bin/python benchmarks/dry_run.py [--protocol kinova_delivery] [--participants 30]``.

Prints the wall-clock and CPU time of the whole dry run against the target (30 participants of
``kinova_delivery`` in under 3 minutes) and the power figures of the planned rANOVA. On a
machine shared with other work the CPU time shows the code's own cost.
"""

from __future__ import annotations

import argparse
import time

from app.experiments.planner import MEASURES, dry_run
from app.study.protocol import load_protocol

TARGET_SECONDS = 180.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--protocol", default="kinova_delivery")
    parser.add_argument("--participants", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    protocol = load_protocol(args.protocol)
    cpu = time.process_time()
    run = dry_run(protocol, args.participants, seed=args.seed)
    cpu = time.process_time() - cpu
    verdict = "meets" if run.seconds < TARGET_SECONDS else "MISSES"
    print(f"{args.participants} participants of {args.protocol}: wall {run.seconds:.1f} s, "
          f"CPU {cpu:.1f} s ({run.seconds / args.participants:.2f} s wall per participant, "
          f"{run.steps} steps); {verdict} the {TARGET_SECONDS:.0f} s target")
    for measure, label in MEASURES.items():
        e = run.effects[measure]
        if e is None:
            print(f"  {label}: no variance within participants")
        else:
            print(f"  {label}: F({e.k - 1}, {(e.n - 1) * (e.k - 1)}) = {e.F:.2f}, p = {e.p:.3g}, "
                  f"partial eta2 = {e.partial_eta2:.3f}, lambda_1 = {e.lambda_1:.3f}, power at "
                  f"n = {e.power_at_n:.2f}, participants for 80% = {e.n_for_power}")


if __name__ == "__main__":
    main()
