"""Wall time of ``afs-study simulate``: the full setting with ``--jobs 2``, and ``--quick``.

Run: ``.venv/bin/python benchmarks/simulate.py [--jobs 2] [--skip-full] [--keep DIR]``.

Each run is the real command in a fresh process (``python -m app.cli simulate``), timed from
start to exit. From its results.csv the script also prints the learner iterations executed (one
learning run per trial serves every budget, so these are the iterations of the largest budget)
and the time per iteration: the run's wall time times the number of jobs (core time), divided
by the iterations, and the mean of the learning runs' own times per iteration.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

REFERENCE = ("naive", "oracle")


def run(name: str, options: list[str], out: Path, jobs: int) -> None:
    command = [sys.executable, "-m", "app.cli", "simulate", "--no-progress", "--jobs", str(jobs),
               "--out", str(out), *options]
    start = time.perf_counter()
    subprocess.run(command, check=True, cwd=Path(__file__).resolve().parents[1])
    wall = time.perf_counter() - start
    results = pd.read_csv(out / "results.csv")
    learning = results[~results["method"].isin(REFERENCE)]
    executed = learning[learning["budget"] == learning["budget"].max()]
    iterations = int(executed["iterations"].sum())
    own = 1000 * executed["wall_time"].sum() / max(iterations, 1)
    print(f"{name:<6} wall {wall:7.1f} s ({wall / 60:5.2f} min) with --jobs {jobs}; "
          f"{len(executed)} learning runs, {iterations} learner iterations executed "
          f"({int(learning['iterations'].sum())} over all budgets); "
          f"{1000 * wall * jobs / max(iterations, 1):.2f} core-ms per iteration, "
          f"{own:.2f} ms per iteration inside the runs", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--skip-full", action="store_true", help="only time --quick")
    parser.add_argument("--keep", type=Path, help="write the runs' outputs under this directory")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        base = args.keep or Path(scratch)
        run("quick", ["--quick"], base / "quick", args.jobs)
        if not args.skip_full:
            run("full", [], base / "full", args.jobs)


if __name__ == "__main__":
    main()
