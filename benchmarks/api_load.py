"""Latency of the step API under 20 simulated participants at once.

Run against a running server (PostgreSQL for the target figures):

    AFS_ADMIN_TOKEN=secret .venv/bin/afs-study serve --database-url postgresql://... --no-demo &
    AFS_ADMIN_TOKEN=secret .venv/bin/python benchmarks/api_load.py --url http://127.0.0.1:8000

Each participant thread walks its session with the simulated human, timing every request.
"Plain" requests are GET step and answers that do not end a learning round; "retrain" are the
answers that complete a round, so the learner observes, retrains and proposes inside the request.
Participants think before answering (--think, seconds, uniform between 0 and twice the mean;
0 hammers the server with back-to-back requests, a saturation test rather than a study).
The run is bounded: at most --max-steps answers per participant and --seconds in total.
"""

from __future__ import annotations

import argparse
import os
import threading
import time

import httpx
import numpy as np

from app.afs.human import SimulatedHuman
from app.afs.preferences import PreferenceModel
from app.study.bot import ParticipantBot
from app.study.protocol import load_protocol


def walk(url: str, token: str, bot: ParticipantBot, max_steps: int, deadline: float,
         think: float, plain: list[float], retrain: list[float]) -> None:
    with httpx.Client(base_url=url, timeout=60) as client:
        start = time.perf_counter()
        step = client.get(f"/api/session/{token}/step").json()
        plain.append(time.perf_counter() - start)
        for _ in range(max_steps):
            if step["kind"] == "done" or time.monotonic() > deadline:
                return
            body = bot.answer(step)
            time.sleep(bot.rng.uniform(0, 2 * think))
            start = time.perf_counter()
            response = client.post(f"/api/session/{token}/step/{step['step_id']}", json=body)
            elapsed = time.perf_counter() - start
            response.raise_for_status()
            following = response.json()
            ends_round = (step["kind"] == "query" and step["phase"] == "condition"
                          and following.get("query", {}).get("iteration")
                          != step["query"].get("iteration"))
            (retrain if ends_round else plain).append(elapsed)
            step = following


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", default="http://127.0.0.1:8000")
    parser.add_argument("--protocol", default="kinova_delivery")
    parser.add_argument("--participants", type=int, default=20)
    parser.add_argument("--max-steps", type=int, default=400)
    parser.add_argument("--seconds", type=float, default=300)
    parser.add_argument("--think", type=float, default=1.0,
                        help="mean think time before each answer, in seconds")
    args = parser.parse_args()
    auth = {"Authorization": f"Bearer {os.environ['AFS_ADMIN_TOKEN']}"}
    study = httpx.post(f"{args.url}/api/studies", json={"protocol": args.protocol},
                       headers=auth).json()
    created = httpx.post(f"{args.url}/api/studies/{study['id']}/participants",
                         json={"count": args.participants}, headers=auth, timeout=60).json()
    protocol = load_protocol(args.protocol)
    mdp = protocol.domain.load()
    formats = tuple(protocol.formats)
    prefs = PreferenceModel(formats, {f: 1.0 for f in formats}, {f: 1.0 for f in formats})
    plain: list[float] = []
    retrain: list[float] = []
    deadline = time.monotonic() + args.seconds
    threads = []
    for i, p in enumerate(created):
        bot = ParticipantBot(mdp, SimulatedHuman(mdp, prefs, np.random.default_rng(i)),
                             np.random.default_rng(1000 + i))
        threads.append(threading.Thread(target=walk, args=(args.url, p["token"], bot,
                                                           args.max_steps, deadline,
                                                           args.think, plain, retrain)))
    began = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - began
    print(f"{args.participants} participants at once (mean think time {args.think:g} s), "
          f"{len(plain) + len(retrain)} requests in {wall:.1f} s")
    for name, samples in (("plain steps", plain), ("answers that retrain", retrain)):
        ms = 1000 * np.array(samples)
        if len(ms):
            print(f"  {name:<22} n={len(ms):>5}  p50 {np.percentile(ms, 50):7.1f} ms   "
                  f"p95 {np.percentile(ms, 95):7.1f} ms   max {ms.max():7.1f} ms")


if __name__ == "__main__":
    main()
