"""An idle server process's memory: RSS, PSS and USS of each worker once it is warm.

Starts ``afs-study serve`` (``soak.start_server``) on the given database with a study of the
protocol, asks each worker for a step so that it loads the study, waits ``--settle`` seconds and
prints each worker's resident set (RSS: every page it maps, shared libraries included), its
proportional share (PSS: a page shared by n processes counts 1/n) and what is its alone (USS),
and which of the heavy libraries a worker has imported, and the RSS of the host's report
process (``app.api.report_runner``: one per host, a child of the worker that started it),
which holds the analysis libraries. The target is an idle worker's RSS under 200 MB.
``--code DIR`` measures another checkout of the code (e.g. an earlier commit's ``git
archive``), run with the same interpreter.

    .venv/bin/python benchmarks/worker_memory.py --database-url postgresql://.../afs_memory
"""

from __future__ import annotations

import argparse
import os
import secrets
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
import psutil
from soak import start_server, warm_up, worker_pids

TARGET_RSS_MB = 200.0
HEAVY = ("pandas", "matplotlib", "pingouin", "statsmodels", "seaborn", "pybullet", "PIL")
_IMPORTED = ("import json, sys; from app.api.asgi import warm_up; from app.api.main import "
             "create_app; app = create_app(sys.argv[1], 'x' * 40); warm_up(app); "
             "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--database-url", required=True)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--protocol", default="kinova_delivery")
    parser.add_argument("--settle", type=float, default=5)
    parser.add_argument("--code", default=None, help="the checkout to measure (default: this)")
    args = parser.parse_args()
    if args.code:
        os.environ["PYTHONPATH"] = str(Path(args.code).resolve())
    token = secrets.token_urlsafe(32)
    with tempfile.TemporaryDirectory() as folder:
        server, url = start_server(args.database_url, args.workers, Path(folder), token)
        try:
            auth = {"Authorization": f"Bearer {token}"}
            study = httpx.post(f"{url}/api/studies", json={"protocol": args.protocol},
                               headers=auth, timeout=60).raise_for_status().json()
            created = httpx.post(f"{url}/api/studies/{study['id']}/participants",
                                 json={"count": 4}, headers=auth, timeout=60)
            warm_up(url, [p["token"] for p in created.raise_for_status().json()],
                    8 * args.workers)
            time.sleep(args.settle)
            print(f"idle workers of {args.code or 'this checkout'} ({args.workers} on "
                  f"{args.database_url.split('@')[-1]}):")
            worst = 0.0
            for pid in worker_pids(server.pid):
                info = psutil.Process(pid).memory_full_info()
                rss, pss, uss = (v / 2**20 for v in (info.rss, info.pss, info.uss))
                worst = max(worst, rss)
                print(f"  worker {pid}: RSS {rss:6.1f} MB  PSS {pss:6.1f} MB  USS {uss:6.1f} MB")
                for child in psutil.Process(pid).children():  # its report process
                    print(f"    its report process {child.pid}: RSS "
                          f"{child.memory_info().rss / 2**20:6.1f} MB")
        finally:
            server.terminate()
            server.wait(60)
    loaded = subprocess.run([sys.executable, "-c", _IMPORTED, args.database_url], check=True,
                            capture_output=True, text=True, env=os.environ).stdout
    heavy = [m for m in HEAVY if f'"{m}"' in loaded.splitlines()[-1]]
    print(f"  heavy libraries a worker imports: {', '.join(heavy) or 'none'}")
    met = worst < TARGET_RSS_MB
    print(f"  largest idle RSS {worst:.1f} MB: target (< {TARGET_RSS_MB:g} MB) "
          f"{'met' if met else 'missed'}")
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
