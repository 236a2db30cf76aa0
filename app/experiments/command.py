"""``afs-study simulate``: the paper's simulated evaluation, with tables and plots.

Validates every option first (a bad one ends with one line naming it and nothing written),
runs the trials (``runner``), then writes the outputs (``report``) into a temporary directory
next to ``--out`` that is renamed to ``--out`` only when everything is written.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import shutil
import subprocess
import tempfile
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

import pandas as pd

from app.experiments.report import summarise, write_plots, write_tables
from app.experiments.runner import TIME_COLUMNS, ExperimentOutput, run_experiment
from app.experiments.spec import (
    CLUSTERINGS,
    DEFAULTS,
    METHOD_NAMES,
    QUICK,
    STOPPING_RULES,
    UTILITIES,
    ExperimentSpec,
    spec_from_options,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = __doc__
    d = DEFAULTS
    parser.add_argument("--domains", nargs="+", metavar="NAME",
                        help="vase, vase_unavoidable, navigation, push, delivery or all "
                             "(default all)")
    parser.add_argument("--methods", nargs="+", metavar="NAME",
                        help=f"{', '.join(METHOD_NAMES)} or all (default all)")
    parser.add_argument("--budgets", nargs="+", metavar="B",
                        help="query budgets; one run per trial serves all of them "
                             f"(default {' '.join(f'{b:g}' for b in d['budgets'])})")
    parser.add_argument("--trials", metavar="N", help=f"trials per domain (default {d['trials']})")
    parser.add_argument("--stopping", nargs="+", metavar="RULE",
                        help=f"{' or '.join(STOPPING_RULES)}; extra values are variants run by "
                             "--variant-methods (default budget)")
    parser.add_argument("--delta", metavar="D",
                        help=f"KLD stopping threshold (default {d['delta']})")
    parser.add_argument("--clustering", nargs="+", metavar="ALG",
                        help=f"{' or '.join(CLUSTERINGS)} (default kmeans); with --clusters, "
                             "every extra (algorithm, K) pair is a variant")
    parser.add_argument("--clusters", nargs="+", metavar="K", help="number of clusters (default 3)")
    parser.add_argument("--utility", nargs="+", metavar="EQ4",
                        help=f"{', '.join(UTILITIES)}: Eq. 4 as printed, the ablation with V_f "
                             "in the numerator, or the printed ratio scaled to the exploration "
                             "term with the V_f = 0 guard (default paper)")
    parser.add_argument("--features", nargs="+", metavar="SET",
                        help="paper or action: the NSE model's features as the paper lists "
                             "them, or with the action index (default paper)")
    parser.add_argument("--queries", nargs="+", metavar="POLICY",
                        help="primary or learned: the robot's action shown in Correction and "
                             "DAM (default primary)")
    parser.add_argument("--query-actions", nargs="+", metavar="WHICH",
                        help="all or moving: the actions a query offers (default all, the "
                             "published MDP; moving leaves out moves into a wall)")
    parser.add_argument("--phat", nargs="+", metavar="SOURCE",
                        help="prior or feedback: p's unlabelled entries from the random prior "
                             "(Alg. 2 l.2) or safe, as in the worked example (default prior)")
    parser.add_argument("--temperature", nargs="+", metavar="T",
                        help="the simulated human's softmax temperature (default 1)")
    parser.add_argument("--all-nse-label", nargs="+", metavar="LABEL",
                        help="safe or none: the label of a correction or demonstration in a "
                             "state where every action has an NSE (default safe)")
    parser.add_argument("--variant-methods", nargs="+", metavar="NAME",
                        help="methods that also run the variants (default afs)")
    parser.add_argument("--preferences", metavar="FILE|varied",
                        help="YAML/JSON with psi and cost per format, used for every domain "
                             "(default: the maps README values; delivery: the robot-arm "
                             "study), or 'varied': each trial's participant draws their own "
                             "psi ~ U(0.2, 0.95) and C ~ U(1, 10) per format")
    parser.add_argument("--seed", metavar="S", help=f"base seed (default {d['seed']})")
    parser.add_argument("--jobs", metavar="J",
                        help="parallel processes, -1 = all cores (default 1)")
    parser.add_argument("--episodes", metavar="N",
                        help=f"rollouts per evaluated map (default {d['episodes']})")
    parser.add_argument("--trials-per-task", metavar="N",
                        help="trials per joblib task sharing one model cache (speed only)")
    parser.add_argument("--out", metavar="DIR", required=True,
                        help="output directory (must not exist, or be empty)")
    parser.add_argument("--quick", action="store_true",
                        help=f"small preset for CI: {QUICK['trials']} trials, every plot")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    out = check_output_dir(args.out)
    spec = spec_from_options(vars(args))
    output = run_experiment(spec, progress=not args.no_progress)
    files = write_outputs(spec, output, out)
    print(f"{len(output.rows)} result rows, {output.wall_time:.1f} s; wrote "
          f"{', '.join(files)} to {out}")
    return 0


def check_output_dir(value: str) -> Path:
    out = Path(value)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ValueError(f"--out: {out} already exists and is not an empty directory")
    return out


def write_outputs(spec: ExperimentSpec, output: ExperimentOutput, out: Path) -> list[str]:
    """Write everything into a temporary sibling of ``out``, then rename it to ``out``."""
    created = [p for p in reversed(out.absolute().parents) if not p.exists()]
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".partial", dir=out.parent))
    try:
        results = pd.DataFrame(output.rows)
        summary = summarise(results)
        write_tables(results, summary, tmp, spec)
        traces = pd.DataFrame(output.traces)
        files = ["results.csv", "summary.csv", "summary.md"]
        if len(traces):
            traces.to_csv(tmp / "format_utility.csv", index=False)
            files.append("format_utility.csv")
        files += write_plots(summary, traces, tmp, spec)
        files.append("config.json")
        (tmp / "config.json").write_text(json.dumps(
            run_record(spec, output, files), indent=2, default=str) + "\n")
        if out.exists():
            out.rmdir()  # empty, checked before the run
        os.rename(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        for parent in reversed(created):
            shutil.rmtree(parent, ignore_errors=True)
        raise
    return files


def run_record(spec: ExperimentSpec, output: ExperimentOutput, files: list[str]) -> dict[str, Any]:
    """config.json: every parameter, the code's version and what the run measured."""
    return {
        "command": command_line(spec),
        "parameters": spec.to_dict(),
        "package": {"name": "afs-study", "version": _version("afs-study")},
        "git": _git_state(),
        "python": platform.python_version(),
        "libraries": {name: _version(name) for name in
                      ("numpy", "scipy", "scikit-learn", "pandas", "joblib", "matplotlib")},
        "finished_at": datetime.now(UTC).isoformat(timespec="seconds"),
        "wall_time_seconds": round(output.wall_time, 2),
        "runtime": output.stats,
        "time_columns": list(TIME_COLUMNS),
        "files": files,
    }


def command_line(spec: ExperimentSpec) -> str:
    """An ``afs-study simulate`` command that repeats the run (all options explicit)."""
    parts = ["afs-study", "simulate", "--domains", *spec.domains, "--methods", *spec.methods,
             "--budgets", *(f"{b:g}" for b in spec.budgets), "--trials", str(spec.trials),
             "--stopping", *spec.stopping, "--delta", f"{spec.delta:g}",
             "--clustering", *spec.clustering, "--clusters", *map(str, spec.clusters),
             "--utility", *spec.utility, "--features", *spec.features,
             "--queries", *spec.queries, "--query-actions", *spec.query_actions,
             "--phat", *spec.phat, "--temperature", *(f"{t:g}" for t in spec.temperature),
             "--all-nse-label", *spec.all_nse_label, "--variant-methods", *spec.variant_methods,
             "--seed", str(spec.seed), "--episodes", str(spec.episodes)]
    if spec.preferences_file:
        parts += ["--preferences", spec.preferences_file]
    return shlex.join([*parts, "--out", "DIR"])


def _version(package: str) -> str | None:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def _git_state() -> dict[str, Any]:
    repo = Path(__file__).resolve().parents[2]

    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(["git", "-C", str(repo), *args], capture_output=True,
                                  text=True, timeout=10, check=True)
        except (OSError, subprocess.SubprocessError):
            return None
        return done.stdout.strip()

    status = git("status", "--porcelain", "--untracked-files=no")
    return {"commit": git("rev-parse", "HEAD"),
            "dirty": None if status is None else bool(status)}
