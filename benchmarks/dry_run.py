"""Time of a dry run: N simulated participants through a protocol's step machine, stored,
exported and reported as a real study's.

Run: ``.venv/bin/python benchmarks/dry_run.py [--protocol kinova_delivery] [--participants 30]``.

Runs ``afs-study dry-run`` into a temporary directory and prints the wall-clock and CPU time of
the whole command (walk, database, exports, report, power) against the target (30 participants
of ``kinova_delivery`` in under 3 minutes), the walk's own time, the load of the machine, and
the power figures of the planned rANOVA. On a machine shared with other work the CPU time
shows the code's own cost.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from app.cli import main as cli
from app.experiments.planner import MEASURES

TARGET_SECONDS = 180.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--protocol", default="kinova_delivery")
    parser.add_argument("--participants", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "dry"
        wall, cpu = time.perf_counter(), time.process_time()
        assert cli(["dry-run", "--protocol", args.protocol, "--participants",
                    str(args.participants), "--seed", str(args.seed), "--out", str(out)]) == 0
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        power = json.loads((out / "power.json").read_text())
    verdict = "meets" if wall < TARGET_SECONDS else "MISSES"
    print(f"{args.participants} participants of {args.protocol}: wall {wall:.1f} s, CPU "
          f"{cpu:.1f} s (walk {power['seconds']:.1f} s wall, {power['steps']} steps); load "
          f"average {load:.1f} on {os.cpu_count()} CPUs at the start; {verdict} the "
          f"{TARGET_SECONDS:.0f} s target")
    for measure, label in MEASURES.items():
        e = power["measures"][measure]
        if e is None:
            print(f"  {label}: no variance within participants")
        else:
            print(f"  {label}: F({e['k'] - 1}, {(e['n'] - 1) * (e['k'] - 1)}) = {e['F']:.2f}, "
                  f"p = {e['p']:.3g}, partial eta2 = {e['partial_eta2']:.3f}, lambda_1 = "
                  f"{e['lambda_1']:.3f}, power at n = {e['power_at_n']:.2f}, participants "
                  f"for 80% = {e['n_for_power']}")


if __name__ == "__main__":
    main()
