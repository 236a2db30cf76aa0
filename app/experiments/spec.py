"""What a simulated experiment runs: domains, methods, budgets, trials and settings, validated.

Everything is checked here, before anything is computed or written, so that a bad option ends
with one line naming it. Errors are ``ValueError`` messages that start with the option
(``"--budgets: ..."``); the CLI prints them as ``afs-study simulate: error: ...``.

Settings and variants
---------------------
The setting options (:data:`AXES`, and ``--clustering`` with ``--clusters``) take one or more
values. The first value of each is the *main setting*, which every selected method runs. Each
further value is a *variant* of the main setting that only the ``--variant-methods`` (AFS by
default) run: one per extra value, and one per extra (clustering, K) pair of the grid
``--clustering`` x ``--clusters`` (the paper varies both together, Fig. "Effect of
Clustering"). The main setting reproduces the paper's simulations: budget stopping, KMeans with
K = 3, Eq. 4 as printed, the paper's features, primary-policy queries offering every action of
the published MDP, p-hat with the prior, a simulated human of temperature 1 whose least harmful
correction in an all-NSE state is labelled acceptable.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from app.afs.domains import DOMAIN_NAMES, domain_instances
from app.afs.domains.base import FEATURE_SETS
from app.afs.formats import QUERY_ACTIONS
from app.afs.learner_config import (
    PHAT_SOURCES,
    QUERY_POLICIES,
    SETTING_FIELDS,
    SIMULATION_CONFIG,
    LearnerConfig,
)
from app.afs.preferences import (
    KINOVA_PREFERENCES,
    SIMULATION_PREFERENCES,
    PreferenceModel,
    draw_preferences,
)
from app.afs.selection import UTILITY_VARIANTS
from app.afs.simulation import HumanSpec
from app.afs.strategies import REFERENCE_AGENTS, STRATEGY_NAMES, StrategyOptions
from app.afs.streams import series_seed

METHOD_NAMES = (*STRATEGY_NAMES, *REFERENCE_AGENTS)
#: The paper's methods (the default): the baselines added since run on request.
PAPER_METHODS = ("afs", "afs_random_states", "afs_fixed_dam", "cost_sensitive", "most_probable",
                 "ri", *REFERENCE_AGENTS)
#: ``--preferences varied``: each trial's simulated participant has their own psi and C,
#: drawn by ``app.afs.preferences.draw_preferences`` from the trial's seed.
VARIED = "varied"
STOPPING_RULES = ("budget", "kld")
CLUSTERINGS = ("kmeans", "kcenters")
UTILITIES = UTILITY_VARIANTS
#: What a correction or demonstration in a state where every action has an NSE is labelled:
#: acceptable (the paper's mapping), or nothing (the human marks it least harmful).
ALL_NSE_LABELS = ("safe", "none")

#: Setting options that vary one at a time: option name -> (Setting field, allowed values or
#: None for a positive number). ``--clustering`` / ``--clusters`` form a grid instead.
AXES: dict[str, tuple[str, tuple[str, ...] | None]] = {
    "stopping": ("stopping", STOPPING_RULES),
    "utility": ("utility", UTILITIES),
    "features": ("features", FEATURE_SETS),
    "queries": ("query_policy", QUERY_POLICIES),
    "query_actions": ("query_actions", QUERY_ACTIONS),
    "phat": ("phat", PHAT_SOURCES),
    "temperature": ("temperature", None),
    "all_nse_label": ("all_nse_label", ALL_NSE_LABELS),
}

#: ``--quick``: every domain, method and plot, few trials (small enough for CI).
QUICK: dict[str, Any] = {"trials": 2, "stopping": ("budget", "kld"),
                         "clustering": ("kmeans", "kcenters"), "clusters": (3, 2),
                         "utility": ("paper", "numerator")}
DEFAULTS: dict[str, Any] = {"domains": DOMAIN_NAMES, "methods": PAPER_METHODS,
                            "budgets": (100.0, 200.0, 300.0, 400.0), "trials": 100,
                            "stopping": (SIMULATION_CONFIG.stopping,),
                            "delta": SIMULATION_CONFIG.delta, "clustering": ("kmeans",),
                            "clusters": (3,), "utility": ("paper",),
                            "features": (SIMULATION_CONFIG.features,),
                            "queries": (SIMULATION_CONFIG.query_policy,),
                            "query_actions": (SIMULATION_CONFIG.query_actions,),
                            "phat": (SIMULATION_CONFIG.phat,), "temperature": (1.0,),
                            "all_nse_label": ("safe",), "variant_methods": ("afs",),
                            "seed": 0, "jobs": 1, "episodes": 100}


@dataclass(frozen=True)
class Setting:
    """The parts of a run that the variants change."""

    stopping: str = SIMULATION_CONFIG.stopping
    clustering: str = "kmeans"
    n_clusters: int = 3
    utility: str = "paper"
    features: str = SIMULATION_CONFIG.features
    query_policy: str = SIMULATION_CONFIG.query_policy
    query_actions: str = SIMULATION_CONFIG.query_actions
    phat: str = SIMULATION_CONFIG.phat
    temperature: float = 1.0
    all_nse_label: str = "safe"

    def label(self, main: Setting) -> str:
        """``"main"``, or what differs from ``main``: ``"kcenters K=2"``, ``"stopping=kld"``."""
        parts = []
        if (self.clustering, self.n_clusters) != (main.clustering, main.n_clusters):
            parts.append(f"{self.clustering} K={self.n_clusters}")
        for f in fields(self):
            if f.name in ("clustering", "n_clusters"):
                continue
            value = getattr(self, f.name)
            if value != getattr(main, f.name):
                parts.append(f"{f.name}={value:g}" if isinstance(value, float)
                             else f"{f.name}={value}")
        return ", ".join(parts) or "main"

    def options(self) -> StrategyOptions:
        return StrategyOptions(n_clusters=self.n_clusters, clustering=self.clustering,
                               utility=self.utility)

    def learner_config(self, budget: float, delta: float, seed: int) -> LearnerConfig:
        return replace(SIMULATION_CONFIG, budget=budget, delta=delta, seed=seed,
                       **{f: getattr(self, f) for f in SETTING_FIELDS})

    def human(self) -> HumanSpec:
        return HumanSpec(temperature=self.temperature,
                         flag_least_harmful=self.all_nse_label == "none")

    def columns(self) -> dict[str, Any]:
        """The setting as results.csv columns."""
        return asdict(self)


@dataclass(frozen=True)
class ExperimentSpec:
    """A validated experiment; build it with :func:`spec_from_options`."""

    domains: tuple[str, ...]
    methods: tuple[str, ...]
    budgets: tuple[float, ...]
    trials: int
    stopping: tuple[str, ...]
    delta: float
    clustering: tuple[str, ...]
    clusters: tuple[int, ...]
    utility: tuple[str, ...]
    variant_methods: tuple[str, ...]
    seed: int
    jobs: int
    episodes: int
    preferences: Mapping[str, PreferenceModel] = field(repr=False)
    preferences_file: str | None = None
    quick: bool = False
    trials_per_task: int | None = None
    features: tuple[str, ...] = ("paper",)
    queries: tuple[str, ...] = ("primary",)
    query_actions: tuple[str, ...] = ("all",)
    phat: tuple[str, ...] = ("prior",)
    temperature: tuple[float, ...] = (1.0,)
    all_nse_label: tuple[str, ...] = ("safe",)
    varied_preferences: bool = False

    def preferences_for(self, domain: str, seed: int) -> PreferenceModel:
        """D of the trial with ``seed`` on ``domain``: the domain's model, or with varied
        preferences the trial's own participant, drawn over the same formats."""
        model = self.preferences[domain]
        return draw_preferences(seed, model.formats) if self.varied_preferences else model

    @property
    def main(self) -> Setting:
        return Setting(clustering=self.clustering[0], n_clusters=self.clusters[0],
                       **{f: getattr(self, name)[0] for name, (f, _) in AXES.items()})

    @property
    def settings(self) -> tuple[Setting, ...]:
        """The main setting first, then the variants (see the module docstring)."""
        main = self.main
        out = [main]
        for name, (f, _) in AXES.items():
            out += [replace(main, **{f: v}) for v in getattr(self, name)[1:]]
        out += [replace(main, clustering=c, n_clusters=k)
                for c in self.clustering for k in self.clusters]
        return tuple(dict.fromkeys(out))

    def runs(self) -> tuple[tuple[str, Setting], ...]:
        """Every (method, setting) pair that runs, for each domain and trial."""
        main, *variants = self.settings
        runs = [(m, main) for m in self.methods]
        runs += [(m, s) for s in variants for m in self.methods if m in self.variant_methods]
        return tuple(runs)

    def trial_seed(self, domain: str, trial: int) -> int:
        """The seed of trial ``trial`` on ``domain``, shared by every method and setting.

        Derived from (seed, domain name, trial) only, so a run of a subset of the domains,
        methods or trials reproduces the same trials (common random numbers across methods).
        """
        return series_seed(self.seed, domain, trial)

    def evaluation_maps(self, domain: str) -> tuple[str, ...]:
        """Where penalties are reported: the test maps when the domain has them, else train."""
        tests = tuple(i for i in domain_instances(domain) if i != "train")
        return tests or ("train",)

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["preferences"] = {d: p.to_dict() for d, p in self.preferences.items()}
        data["settings"] = [{"variant": s.label(self.main), **asdict(s)} for s in self.settings]
        data["evaluation_maps"] = {d: list(self.evaluation_maps(d)) for d in self.domains}
        return data


def spec_from_options(options: Mapping[str, Any]) -> ExperimentSpec:
    """Validate raw option values (strings or lists of strings, None = not given).

    ``options`` keys are the long option names with underscores (``variant_methods``). With
    ``quick`` true, options not given take the ``QUICK`` values, then the ``DEFAULTS``.

    Raises
    ------
    ValueError
        Starting with the offending option, e.g. ``"--budgets: must be positive, got -5"``.
    """
    quick = bool(options.get("quick"))

    def given(name: str) -> Any:
        value = options.get(name)
        if value is not None:
            return value
        return QUICK.get(name, DEFAULTS[name]) if quick else DEFAULTS[name]

    domains = _names("--domains", given("domains"), DOMAIN_NAMES)
    methods = _names("--methods", given("methods"), METHOD_NAMES)
    variant_methods = _names("--variant-methods", given("variant_methods"), METHOD_NAMES)
    budgets = tuple(sorted({_number("--budgets", b, positive=True)
                            for b in _as_list(given("budgets"))}))
    axes = {name: (_positive_numbers(_option(name), given(name)) if allowed is None
                   else _choices(_option(name), given(name), allowed))
            for name, (_, allowed) in AXES.items()}
    clustering = _choices("--clustering", given("clustering"), CLUSTERINGS)
    clusters = tuple(dict.fromkeys(_integer("--clusters", k, minimum=1)
                                   for k in _as_list(given("clusters"))))
    trials = _integer("--trials", given("trials"), minimum=1)
    episodes = _integer("--episodes", given("episodes"), minimum=1)
    seed = _integer("--seed", given("seed"), minimum=0)
    jobs = _integer("--jobs", given("jobs"))
    if jobs == 0 or jobs < -1:
        raise ValueError(f"--jobs: must be a positive number of processes or -1 (all cores), "
                         f"got {jobs}")
    delta = _number("--delta", given("delta"))
    if delta < 0:
        raise ValueError(f"--delta: must be non-negative, got {delta:g}")
    per_task = options.get("trials_per_task")
    per_task = None if per_task is None else _integer("--trials-per-task", per_task, minimum=1)
    preferences_file = options.get("preferences")
    varied = preferences_file == VARIED
    preferences = _preferences(None if varied else preferences_file, domains, methods)
    spec = ExperimentSpec(
        domains=domains, methods=methods, budgets=budgets, trials=trials,
        delta=delta, clustering=clustering, clusters=clusters,
        variant_methods=variant_methods, seed=seed, jobs=jobs, episodes=episodes,
        preferences=preferences, preferences_file=None if preferences_file is None
        else str(preferences_file), quick=quick, trials_per_task=per_task,
        varied_preferences=varied, **axes)
    if len(spec.settings) > 1 and not set(methods) & set(variant_methods):
        raise ValueError(f"--variant-methods: variants of the main setting run only for "
                         f"{list(variant_methods)}, none of which is in --methods")
    return spec


def _option(name: str) -> str:
    return "--" + name.replace("_", "-")


def _positive_numbers(option: str, values: Any) -> tuple[float, ...]:
    """Positive numbers in the order given (the first is the main setting)."""
    chosen = _as_list(values)
    if not chosen:
        raise ValueError(f"{option}: give at least one positive number")
    return tuple(dict.fromkeys(_number(option, v, positive=True) for v in chosen))


def _as_list(value: Any) -> list[Any]:
    if isinstance(value, str) or not isinstance(value, Sequence):
        return [value]
    return list(value)


def _names(option: str, values: Any, known: Sequence[str]) -> tuple[str, ...]:
    """Names from ``known`` (in ``known``'s order) or ``all``."""
    chosen = [str(v) for v in _as_list(values)]
    if not chosen:
        raise ValueError(f"{option}: give at least one of {', '.join(known)} or all")
    unknown = [v for v in chosen if v not in known and v != "all"]
    if unknown:
        raise ValueError(f"{option}: unknown name {unknown[0]!r}; expected one of "
                         f"{', '.join(known)} or all")
    return tuple(known) if "all" in chosen else tuple(k for k in known if k in chosen)


def _choices(option: str, values: Any, known: Sequence[str]) -> tuple[str, ...]:
    """Values from ``known`` in the order given (the first is the main setting)."""
    chosen = [str(v) for v in _as_list(values)]
    bad = [v for v in chosen if v not in known]
    if bad or not chosen:
        raise ValueError(f"{option}: unknown value {bad[0] if bad else ''!r}; expected "
                         f"{' or '.join(known)}")
    return tuple(dict.fromkeys(chosen))


def _number(option: str, value: Any, positive: bool = False) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{option}: expected a number, got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"{option}: expected a finite number, got {value!r}")
    if positive and number <= 0:
        raise ValueError(f"{option}: must be positive, got {number:g}")
    return number


def _integer(option: str, value: Any, minimum: int | None = None) -> int:
    try:
        number = int(str(value))
    except ValueError:
        raise ValueError(f"{option}: expected an integer, got {value!r}") from None
    if minimum is not None and number < minimum:
        raise ValueError(f"{option}: must be at least {minimum}, got {number}")
    return number


def _preferences(path: str | Path | None, domains: Sequence[str],
                 methods: Sequence[str]) -> dict[str, PreferenceModel]:
    """psi and C per domain: the file's for every domain, else the maps README's values.

    Without a file the grid domains use the public code's six formats
    (``SIMULATION_PREFERENCES``) and ``delivery`` the robot-arm study's four
    (``KINOVA_PREFERENCES``), as in the paper.
    """
    if path is None:
        chosen = {d: KINOVA_PREFERENCES if d == "delivery" else SIMULATION_PREFERENCES
                  for d in domains}
    else:
        try:
            model = PreferenceModel.from_file(path)
        except ValueError as exc:  # one line, also for a YAML parser's multi-line message
            raise ValueError(f"--preferences: {' '.join(str(exc).split())}") from None
        chosen = {d: model for d in domains}
    fixed = {"afs_fixed_dam": StrategyOptions().fixed_format, "correction_only": "correction"}
    for method, fmt in fixed.items():
        for domain, model in chosen.items():
            if method in methods and fmt not in model.formats:
                raise ValueError(f"--preferences: {method} always asks in {fmt!r}, "
                                 f"which the preference model for {domain} does not offer")
    return chosen
