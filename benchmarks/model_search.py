"""What the NSE model's search chooses, and the training fit, against the previous space.

Run: ``.venv/bin/python benchmarks/model_search.py [--seeds 3] [--budget 200]
[--search-growth 2|none]``.

For each domain and seed an AFS learner (paper features) is answered by the simulated human;
at every retraining the search's winner and the share of distinct training rows given their
label (``majority_agreement``, ties to the more severe label) are recorded. The same runs are
made with the previous space of fully grown trees only (``PURE_TREES_SPACE``, 8 candidates),
so "before" and "after" use the same features, learners and answers up to what the model
changes. Printed: the mean and lowest final fit per domain, and how often each value of each
searched parameter won, and how many of the fits searched (``--search-growth``: the learner's
schedule, ``LearnerConfig``'s by default; ``none`` searches at every fit).
"""

from __future__ import annotations

import argparse
from collections import Counter
from typing import Any

import numpy as np

from app.afs.domains import DOMAIN_NAMES, load_domain
from app.afs.learner import LearnerConfig
from app.afs.nse_model import (
    DEFAULT_N_ITER,
    DEFAULT_PARAM_DISTRIBUTIONS,
    PURE_TREES_SPACE,
    majority_agreement,
)
from app.afs.preferences import KINOVA_PREFERENCES, SIMULATION_PREFERENCES
from app.afs.simulation import HumanSpec
from app.afs.strategies import make_learner
from app.afs.streams import stream

SPACES = {"before (pure trees)": (PURE_TREES_SPACE, 8),
          "after (searched)": (DEFAULT_PARAM_DISTRIBUTIONS, DEFAULT_N_ITER)}


def run(domain: str, seed: int, budget: float, space: dict[str, Any], n_iter: int,
        search_growth: float | None) -> tuple[list[float], list[dict[str, Any]]]:
    mdp = load_domain(domain)
    prefs = KINOVA_PREFERENCES if domain == "delivery" else SIMULATION_PREFERENCES
    learner = make_learner("afs", mdp, prefs, LearnerConfig(budget=budget, seed=seed,
                                                             search_growth=search_growth))
    learner.model.param_distributions, learner.model.n_iter = space, n_iter
    human = HumanSpec().make(mdp, prefs, stream(seed, "human"))
    fits, winners = [], []
    while not learner.done:
        batch = learner.propose()
        if learner.observe(human.respond(batch.queries))["received"]:
            fits.append(majority_agreement(learner.model, learner.features[learner.observed],
                                           learner.p[learner.observed]))
            if learner.model.search_results_:
                winners.append(learner.model.best_params_)
    return fits, winners


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--budget", type=float, default=200.0)
    parser.add_argument("--domains", nargs="+", default=list(DOMAIN_NAMES))
    parser.add_argument("--search-growth", default=LearnerConfig().search_growth,
                        type=lambda v: None if v == "none" else float(v))
    args = parser.parse_args()
    for label, (space, n_iter) in SPACES.items():
        print(f"== {label}: {n_iter} candidates per fit, budget {args.budget:g}, "
              f"{args.seeds} seeds")
        wins: dict[str, Counter] = {name: Counter() for name in space}
        n_fits = n_retrainings = 0
        for domain in args.domains:
            final, every = [], []
            for seed in range(args.seeds):
                fits, winners = run(domain, seed, args.budget, space, n_iter,
                                    args.search_growth)
                n_retrainings += len(fits)
                final.append(fits[-1])
                every += fits
                n_fits += len(winners)
                for w in winners:
                    for name in space:
                        wins[name][repr(w.get(name))] += 1
            print(f"  {domain:17s} final fit mean {np.mean(final):.3f} (lowest "
                  f"{np.min(final):.3f}); every fit mean {np.mean(every):.3f}")
        print(f"  winners over {n_fits} searches ({n_retrainings} fits, search growth "
              f"{args.search_growth}):")
        for name, counter in wins.items():
            shares = ", ".join(f"{v} {n / n_fits:.0%}" for v, n in counter.most_common())
            print(f"    {name}: {shares}")


if __name__ == "__main__":
    main()
