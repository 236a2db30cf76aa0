"""Time of one learner iteration (observe + retrain + propose) on push and delivery.

Run: ``.venv/bin/python benchmarks/learner_step.py [--runs 5] [--budget 400] [--slow-trees]``.
``--slow-trees`` builds every tree through ``DecisionTreeClassifier._fit``, as the engine does
when the installed scikit-learn has no fast tree path (``app.afs.forest``): the cost of that
fallback.

Each run is a fresh AFS learner with the randomized search on, answered by the simulated human
(the study's settings: only moving actions offered, primary-policy corrections).
An iteration is timed from the moment the answers arrive to the moment the next batch is ready
(``observe`` then ``propose``), as a study server does it. "cold" runs give every learner its own
empty model cache (a first participant); "shared" runs let the learners of one domain share a
cache, as the server and the simulated experiments do. Iterations without feedback involve no
retraining, so figures are also given for the iterations that retrained. The CPU time of the
process is printed too: on a machine shared with other work it shows the code's own cost
when the wall-clock figures include waiting for a core.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import sklearn

from app.afs import forest
from app.afs.domains import load_domain
from app.afs.human import SimulatedHuman
from app.afs.learner import LearnerConfig
from app.afs.nse_model import ModelCache
from app.afs.preferences import KINOVA_PREFERENCES, SIMULATION_PREFERENCES
from app.afs.strategies import make_learner
from app.afs.streams import stream

#: The targets of issue 14 for one iteration.
TARGET_MEDIAN_MS, TARGET_P95_MS = 50.0, 150.0


def time_run(domain: str, seed: int, budget: float, cache: ModelCache | None) -> list[tuple]:
    mdp = load_domain(domain)
    prefs = KINOVA_PREFERENCES if domain == "delivery" else SIMULATION_PREFERENCES
    learner = make_learner("afs", mdp, prefs, LearnerConfig(budget=budget, seed=seed),
                           model_cache=cache)
    human = SimulatedHuman(mdp, prefs, stream(seed, "human"))
    batch = learner.propose()
    samples = []
    while True:
        answers = human.respond(batch.queries)
        start, cpu = time.perf_counter(), time.process_time()
        record = learner.observe(answers)
        if not learner.done:
            batch = learner.propose()
        samples.append((time.perf_counter() - start, record["received"],
                        time.process_time() - cpu))
        if learner.done:
            return samples


def report(label: str, samples: list[tuple]) -> bool:
    """Print the figures; whether all iterations meet the targets."""
    met = True
    for subset, rows in (("all iterations", samples),
                         ("with retraining", [s for s in samples if s[1]])):
        ms = 1000 * np.array([t for t, _, _ in rows])
        cpu = 1000 * np.array([c for _, _, c in rows])
        median, p95 = float(np.median(ms)), float(np.percentile(ms, 95))
        print(f"  {label:<7} {subset:<16} n={len(ms):>4}  median {median:6.1f} ms   "
              f"p95 {p95:6.1f} ms   max {ms.max():6.1f} ms   (CPU: median "
              f"{np.median(cpu):5.1f} ms, p95 {np.percentile(cpu, 95):5.1f} ms)")
        if subset == "all iterations":
            met = met and median < TARGET_MEDIAN_MS and p95 < TARGET_P95_MS
    return met


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--budget", type=float, default=400)
    parser.add_argument("--slow-trees", action="store_true",
                        help="build trees through scikit-learn's public estimator only")
    args = parser.parse_args()
    if args.slow_trees:
        forest.fast_trees_available = lambda: False
    print(f"AFS learner iteration, {args.runs} runs per domain, budget {args.budget:g}; "
          f"scikit-learn {sklearn.__version__}, fast tree path "
          f"{'on' if forest.fast_trees_available() else 'OFF'}")
    met = True
    for domain in ("push", "delivery"):
        print(f"{domain}:")
        cold = [s for seed in range(args.runs) for s in time_run(domain, seed, args.budget, None)]
        met = report("cold", cold) and met
        shared_cache = ModelCache()
        shared = [s for seed in range(args.runs)
                  for s in time_run(domain, 100 + seed, args.budget, shared_cache)]
        met = report("shared", shared) and met
    print(f"targets (all iterations: median < {TARGET_MEDIAN_MS:g} ms, p95 < "
          f"{TARGET_P95_MS:g} ms): {'met' if met else 'NOT met'}")


if __name__ == "__main__":
    main()
