"""Soak: many simulated participants complete their sessions on a production-like server.

Starts ``afs-study serve`` on PostgreSQL with 4 worker processes (as ``afs-study serve`` runs in
production on a 2-core machine), creates a study and its participants, lets them arrive at
random moments over ``--arrival`` seconds and walk their whole session with the simulated
human (``api_load.walk``: one thread each, a think time before every answer), then reports:

* each worker's resident memory (RSS) at the start (after a warm-up in which the workers load
  the study) and at the end, once every session has ended and the server has been idle for
  ``--settle`` seconds; the target is growth under 50 MB per worker;
* the step latencies as the client saw them: plain steps' p50 and p95 (target p95 < 50 ms) and
  the answers that make the learner retrain (target p95 < 250 ms);
* the machine's load average, since the machine may be shared and its load sets the latencies.

    .venv/bin/python benchmarks/soak.py --database-url postgresql://postgres@127.0.0.1/afs_soak

``--hosts 2`` starts two such servers on the one database (as two app machines behind a
proxy would be) and sends participant i to host i mod 2; the figures then cover every worker
of every host.

The database may hold earlier studies; the soak adds one of its own.
"""

from __future__ import annotations

import argparse
import os
import secrets
import socket
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np
import psutil
from api_load import Sample, machine_pauses, walk

TARGETS = {"growth_mb": 50.0, "plain_p95_ms": 50.0, "retrain_p95_ms": 250.0}


def start_server(database_url: str, workers: int, data_dir: Path,
                 token: str) -> tuple[subprocess.Popen, str]:
    """``afs-study serve`` on a free port; the process and its URL once it answers."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    env = {**os.environ, "AFS_ADMIN_TOKEN": token, "AFS_DATA_DIR": str(data_dir)}
    env.pop("AFS_BASE_URL", None)
    log = open(data_dir / "server.log", "w")  # noqa: SIM115 - lives as long as the server
    server = subprocess.Popen(
        [sys.executable, "-c", "import sys; from app.cli import main; sys.exit(main())",
         "serve", "--port", str(port), "--workers", str(workers), "--no-demo",
         "--database-url", database_url], env=env, stdout=log, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    for _ in range(300):
        if server.poll() is not None:
            raise SystemExit(f"the server stopped: see {data_dir / 'server.log'}")
        try:
            if httpx.get(f"{url}/healthz", timeout=2).status_code == 200 and \
                    len(worker_pids(server.pid)) == workers:
                return server, url
        except httpx.HTTPError:
            pass
        time.sleep(1)
    raise SystemExit("the server did not start in 300 s")


def worker_pids(supervisor: int) -> list[int]:
    """uvicorn's worker processes (spawned children of the supervisor)."""
    children = psutil.Process(supervisor).children()
    return sorted(c.pid for c in children if "spawn_main" in " ".join(c.cmdline()))


def rss_mb(pids: list[int]) -> dict[int, float]:
    out = {}
    for pid in pids:
        try:
            out[pid] = psutil.Process(pid).memory_info().rss / 2**20
        except psutil.NoSuchProcess:
            out[pid] = float("nan")
    return out


def cpu_seconds(pids: list[int]) -> float:
    """User and system CPU time of these processes so far."""
    total = 0.0
    for pid in pids:
        try:
            times = psutil.Process(pid).cpu_times()
        except psutil.NoSuchProcess:
            continue
        total += times.user + times.system
    return total


def warm_up(url: str, tokens: list[str], requests: int) -> None:
    """GET steps on fresh connections, so that every worker loads the study's context."""
    for i in range(requests):
        httpx.get(f"{url}/api/session/{tokens[i % len(tokens)]}/step", timeout=60)


def percentile_ms(samples: list[Sample], retrain: bool, q: float,
                  server: bool = False) -> float:
    """A percentile of the round trips (or, ``server``, of the server's own Server-Timing)."""
    ms = [1000 * (s.server_seconds if server else s.seconds) for s in samples
          if s.retrain == retrain]
    ms = [m for m in ms if m == m]  # a response without the header has NaN
    return float(np.percentile(ms, q)) if ms else float("nan")


def monitor(pids: list[int], stop: threading.Event, every: float) -> None:
    """Print the workers' RSS and the load average every ``every`` seconds while it runs."""
    began = time.perf_counter()
    while not stop.wait(every):
        rss = " ".join(f"{v:6.0f}" for v in rss_mb(pids).values())
        load = " ".join(f"{v:.1f}" for v in os.getloadavg())
        print(f"  {time.perf_counter() - began:6.0f} s  RSS MB [{rss}]  load {load}", flush=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--database-url", required=True, help="PostgreSQL URL")
    parser.add_argument("--workers", type=int, default=4, help="worker processes per host")
    parser.add_argument("--hosts", type=int, default=1, help="servers on the one database")
    parser.add_argument("--protocol", default="kinova_delivery")
    parser.add_argument("--participants", type=int, default=200)
    parser.add_argument("--arrival", type=float, default=600,
                        help="seconds over which participants start their sessions")
    parser.add_argument("--think", type=float, default=1.0,
                        help="mean think time before each answer, in seconds")
    parser.add_argument("--settle", type=float, default=10,
                        help="idle seconds after the last session before the final RSS")
    parser.add_argument("--monitor", type=float, default=60, help="seconds between reports")
    args = parser.parse_args()
    if not args.database_url.startswith("postgresql"):
        raise SystemExit("the soak runs on PostgreSQL (several workers need it)")

    token = secrets.token_urlsafe(32)
    auth = {"Authorization": f"Bearer {token}"}
    with tempfile.TemporaryDirectory() as folder:
        servers = []
        try:
            for h in range(args.hosts):
                (Path(folder) / f"host{h}").mkdir()
                servers.append(start_server(args.database_url, args.workers,
                                            Path(folder) / f"host{h}", token))
            urls = [url for _, url in servers]
            url = urls[0]
            pids = sorted(p for server, _ in servers for p in worker_pids(server.pid))
            launch = rss_mb(pids)
            study = httpx.post(f"{url}/api/studies", json={"protocol": args.protocol},
                               headers=auth, timeout=60).raise_for_status().json()
            created = httpx.post(f"{url}/api/studies/{study['id']}/participants",
                                 json={"count": args.participants}, headers=auth,
                                 timeout=120).raise_for_status().json()
            for host_url in urls:
                warm_up(host_url, [p["token"] for p in created], 8 * args.workers)
            start = rss_mb(pids)
            share, count, longest = machine_pauses(5.0)
            print(f"{args.participants} participants, arriving over {args.arrival:g} s, mean "
                  f"think time {args.think:g} s; {args.hosts} host(s) of {args.workers} "
                  f"workers {pids}; load average "
                  f"{os.getloadavg()[0]:.1f} at the start; a busy loop lost {100 * share:.1f}% "
                  f"of 5 s to {count} pauses over 2 ms (longest {1000 * longest:.0f} ms)",
                  flush=True)
            cpu = cpu_seconds(pids)
            samples, wall, loads = run_sessions(urls, created, args, pids)
            cpu = cpu_seconds(pids) - cpu
            time.sleep(args.settle)
            end = rss_mb(pids)
            alive = sorted(p for server, _ in servers for p in worker_pids(server.pid))
        finally:
            for server, _ in servers:
                server.terminate()
                server.wait(60)
    return report(args, pids, alive, launch, start, end, samples, wall, loads, cpu)


def run_sessions(urls: list[str], created: list[dict], args: argparse.Namespace,
                 pids: list[int]) -> tuple[list[Sample], float, list[float]]:
    """Every participant's session (started at a random moment of the arrival window)."""
    offsets = np.random.default_rng(0).uniform(0, args.arrival, len(created))
    loads: list[float] = []
    stop = threading.Event()
    watcher = threading.Thread(target=monitor, args=(pids, stop, args.monitor), daemon=True)
    watcher.start()

    def session(i: int) -> list[Sample]:
        time.sleep(offsets[i])
        walked = walk(urls[i % len(urls)], created[i]["token"], i, args.protocol, 10_000,
                      float("inf"), args.think)
        loads.append(os.getloadavg()[0])
        return walked

    began = time.perf_counter()
    with ThreadPoolExecutor(max_workers=len(created)) as pool:
        samples = [s for run in [pool.submit(session, i) for i in range(len(created))]
                   for s in run.result()]
    stop.set()
    return samples, time.perf_counter() - began, loads


def report(args: argparse.Namespace, pids: list[int], alive: list[int],
           launch: dict[int, float], start: dict[int, float], end: dict[int, float],
           samples: list[Sample], wall: float, loads: list[float], cpu: float) -> int:
    print(f"{args.participants} sessions completed, {len(samples)} requests in {wall:.0f} s; "
          f"load average {os.getloadavg()[0]:.1f} at the end, "
          f"{np.mean(loads):.1f} on average as sessions ended")
    print(f"  the workers used {cpu:.0f} s of CPU: {1000 * cpu / max(len(samples), 1):.1f} ms "
          "per request on average (what a request costs, whatever the machine's load)")
    if alive != pids:
        print(f"  workers changed during the run: {pids} -> {alive} (a restart resets RSS)")
    print("  worker RSS, MB: at launch / at the start (warmed up) / at the end (idle) / growth")
    growth = {pid: end[pid] - start[pid] for pid in pids}
    for pid in pids:
        print(f"    {pid:>7}  {launch[pid]:7.1f}  {start[pid]:7.1f}  {end[pid]:7.1f}  "
              f"{growth[pid]:+7.1f}")
    figures = {"growth_mb": max(growth.values()),
               "plain_p95_ms": percentile_ms(samples, False, 95),
               "retrain_p95_ms": percentile_ms(samples, True, 95)}
    n_plain = sum(not s.retrain for s in samples)
    for name, retrain, n in (("plain steps", False, n_plain),
                             ("answers that retrain", True, len(samples) - n_plain)):
        print(f"  {name:<22} n={n:>6}  round trip p50 {percentile_ms(samples, retrain, 50):6.1f}"
              f" ms  p95 {percentile_ms(samples, retrain, 95):6.1f} ms;  inside the server p50 "
              f"{percentile_ms(samples, retrain, 50, True):6.1f} ms  p95 "
              f"{percentile_ms(samples, retrain, 95, True):6.1f} ms")
    failed = [name for name, limit in TARGETS.items() if not figures[name] < limit]
    for name in failed:
        print(f"  target missed: {name} {figures[name]:.1f} (limit {TARGETS[name]:g})")
    print("  all targets met" if not failed else f"  {len(failed)} target(s) missed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
