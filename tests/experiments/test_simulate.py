"""``afs-study simulate`` end to end: files, columns, reproducibility, bad options."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from app.cli import main
from app.experiments.runner import TIME_COLUMNS
from app.experiments.spec import DEFAULTS, PAPER_METHODS
from tests.shared import shared_folder

REQUIRED_COLUMNS = ["domain", "method", "variant", "budget", "trial", "penalty", "mild",
                    "severe", "cost", "train_penalty", "queries_total", "budget_used",
                    "iterations", "wall_time",
                    *(f"queries_{f}" for f in ("approval", "annotated_approval", "correction",
                                               "annotated_correction", "ranking", "dam"))]
PLOTS = ["penalty_vs_budget.png", "kld_stopping.png", "clustering.png", "variants.png",
         "format_utility.png"]


def _simulate(out: Path, *options: str) -> int:
    return main(["simulate", "--no-progress", "--out", str(out), *options])


@pytest.fixture(scope="module")
def quick(tmp_path_factory) -> Path:
    """``simulate --quick``'s output, made once per run (tests/shared.py); read only."""
    def build(folder: Path) -> None:
        assert _simulate(folder / "quick", "--quick", "--jobs", "2") == 0

    return shared_folder(tmp_path_factory, "simulate-quick", build) / "quick"


def _results(out: Path) -> pd.DataFrame:
    return pd.read_csv(out / "results.csv").drop(columns=list(TIME_COLUMNS))


def test_quick_run_writes_every_table_plot_and_the_config(quick):
    results = pd.read_csv(quick / "results.csv")
    assert set(REQUIRED_COLUMNS) <= set(results.columns)
    config = json.loads((quick / "config.json").read_text())
    spec = config["parameters"]
    runs = len(PAPER_METHODS) + len(spec["settings"]) - 1  # variants run for AFS only
    assert len(results) == len(spec["domains"]) * runs * len(spec["budgets"]) * spec["trials"]
    assert set(results["domain"]) == set(DEFAULTS["domains"])
    assert set(results["method"]) == set(PAPER_METHODS)
    assert {"main", "stopping=kld", "kcenters K=2", "utility=numerator"} <= set(
        results["variant"])
    summary = pd.read_csv(quick / "summary.csv")
    assert {"n", "penalty_mean", "penalty_se", "cost_mean", "budget_used_mean"} <= set(
        summary.columns)
    assert (summary["n"] == spec["trials"]).all()
    assert "| domain | method |" in (quick / "summary.md").read_text()
    for plot in PLOTS:
        assert (quick / plot).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", plot
    assert config["git"].keys() == {"commit", "dirty"} and config["package"]["version"]
    assert config["command"].startswith("afs-study simulate --domains")
    assert not list(quick.parent.glob(".*partial"))


def test_learning_stops_at_each_budget_and_queries_add_up(quick):
    results = pd.read_csv(quick / "results.csv")
    learners = results[~results["method"].isin(["naive", "oracle"])]
    by_budget = learners[learners["stopping"] == "budget"]
    assert (by_budget["budget_used"] >= by_budget["budget"]).all()
    query_columns = [c for c in results.columns
                     if c.startswith("queries_") and c != "queries_total"]
    assert (results[query_columns].sum(axis=1) == results["queries_total"]).all()
    # A larger budget continues the same run: iterations never decrease along the budgets.
    keys = ["domain", "method", "variant", "trial"]
    assert (learners.sort_values([*keys, "budget"]).groupby(keys)["iterations"]
            .apply(lambda s: s.is_monotonic_increasing)).all()


def test_afs_penalty_at_the_largest_budget_is_below_naive_on_every_domain(quick):
    summary = pd.read_csv(quick / "summary.csv")
    top = summary[(summary["budget"] == summary["budget"].max()) & (summary["variant"] == "main")]
    penalty = top.pivot(index="domain", columns="method", values="penalty_mean")
    assert (penalty["afs"] < penalty["naive"]).all(), penalty[["afs", "naive"]]


def test_same_seed_gives_the_same_results_whatever_the_jobs_and_chunks(quick, tmp_path):
    """One process running both trials of a domain in one task (one model cache for both)
    gives the rows of the quick run, which ran them on two processes, one trial per task."""
    subset = ["--quick", "--domains", "vase", "delivery", "--methods", "afs", "ri", "naive",
              "--trials", "2", "--stopping", "budget", "kld", "--clustering", "kmeans",
              "--clusters", "3", "--utility", "paper"]
    assert _simulate(tmp_path / "a", *subset, "--jobs", "1", "--trials-per-task", "2") == 0
    a = _results(tmp_path / "a")
    # domains x trials x budgets x (three methods, and AFS with KLD stopping: a variant)
    assert len(a) == 2 * 2 * 4 * (3 + 1)
    config = json.loads((quick / "config.json").read_text())
    spec = config["parameters"]
    assert spec["jobs"] == 2
    assert config["runtime"]["tasks"] == len(spec["domains"]) * spec["trials"]  # 1 trial each
    keys = ["domain", "method", "variant", "budget", "trial"]
    same = _results(quick).merge(a[keys], on=keys).sort_values(keys).reset_index(drop=True)
    pd.testing.assert_frame_equal(same, a.sort_values(keys).reset_index(drop=True))
    # Another seed, another run: one of those (domain, method, trial) runs differs.
    one = ["--quick", "--domains", "vase", "--methods", "afs", "--trials", "1",
           "--stopping", "budget", "--clustering", "kmeans", "--clusters", "3",
           "--utility", "paper"]
    assert _simulate(tmp_path / "c", *one, "--seed", "1") == 0
    c = _results(tmp_path / "c")
    seed_0 = a.merge(c[keys], on=keys).sort_values(keys).reset_index(drop=True)
    assert len(seed_0) == len(c) == 4
    assert not seed_0[["penalty", "queries_total"]].equals(
        c.sort_values(keys).reset_index(drop=True)[["penalty", "queries_total"]])


@pytest.mark.parametrize(("options", "named"), [
    (["--domains", "mars"], "--domains"),
    (["--methods", "afs", "magic"], "--methods"),
    (["--budgets", "100", "0"], "--budgets"),
    (["--budgets", "-5"], "--budgets"),
    (["--trials", "0"], "--trials"),
    (["--clustering", "dbscan"], "--clustering"),
    (["--stopping", "never"], "--stopping"),
    (["--jobs", "0"], "--jobs"),
    (["--preferences", "{bad}"], "--preferences"),
    (["--preferences", "{missing}"], "--preferences"),
    (["--preferences", "{no_dam}"], "--preferences"),
    (["--preferences", "{broken}"], "--preferences"),
])
def test_a_bad_option_ends_with_one_line_naming_it_and_writes_nothing(options, named, tmp_path,
                                                                      capsys):
    files = {"bad": tmp_path / "bad.yaml", "missing": tmp_path / "missing.yaml",
             "no_dam": tmp_path / "no_dam.json", "broken": tmp_path / "broken.yaml"}
    files["broken"].write_text("psi: [0.5\ncost: {approval: 2}\n")
    files["bad"].write_text("psi: {approval: 2.0}\ncost: {approval: 1}\n")
    files["no_dam"].write_text(json.dumps({"psi": {"approval": 0.5}, "cost": {"approval": 2}}))
    options = [o.format(**files) for o in options]
    before = set(tmp_path.iterdir())
    out = tmp_path / "runs" / "out"
    assert _simulate(out, *options) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("afs-study simulate: error: " + named)
    assert set(tmp_path.iterdir()) == before  # no output directory, not even its parent


def test_an_existing_output_directory_is_refused(tmp_path, capsys):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "keep.txt").write_text("x")
    assert _simulate(tmp_path / "out", "--quick", "--domains", "vase") == 2
    assert "--out" in capsys.readouterr().err
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["keep.txt"]


@pytest.mark.parametrize("backend", ["threading", "multiprocessing"])
def test_other_joblib_backends_give_the_same_rows(backend):
    from dataclasses import replace

    from joblib import parallel_config

    from app.experiments.runner import run_experiment
    from app.experiments.spec import spec_from_options

    spec = spec_from_options({"domains": ["vase"], "methods": ["afs", "naive"], "trials": 2,
                              "budgets": [40, 80], "jobs": 2, "episodes": 20})

    def rows(output):  # NaN (model_fit of naive) compares equal in a frame, not in a dict
        return pd.DataFrame(output.rows).drop(columns=list(TIME_COLUMNS))

    expected = rows(run_experiment(replace(spec, jobs=1), progress=False))
    with parallel_config(backend=backend):  # multiprocessing returns all at the end, as Ray's
        pd.testing.assert_frame_equal(rows(run_experiment(spec, progress=False)), expected)


def test_a_dask_cluster_gives_the_same_results_csv_as_the_local_run(tmp_path):
    pytest.importorskip("distributed")
    from dataclasses import replace

    from distributed import Client, LocalCluster
    from joblib import parallel_config

    from app.experiments.command import write_outputs
    from app.experiments.runner import run_experiment
    from app.experiments.spec import spec_from_options

    spec = spec_from_options({"domains": ["vase", "delivery"], "methods": ["afs", "ri", "naive"],
                              "trials": 2, "budgets": [40, 80], "jobs": 2, "episodes": 20,
                              "trials_per_task": 1})
    write_outputs(spec, run_experiment(replace(spec, jobs=1), progress=False), tmp_path / "local")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        with parallel_config(backend="dask"):
            output = run_experiment(spec, progress=False)
        assert len(client.scheduler_info()["workers"]) == 2
    write_outputs(spec, output, tmp_path / "dask")
    pd.testing.assert_frame_equal(_results(tmp_path / "dask"), _results(tmp_path / "local"))


def test_setting_options_run_as_variants_of_afs(tmp_path):
    out = tmp_path / "variants"
    assert _simulate(out, "--domains", "vase", "--methods", "afs", "naive", "--trials", "1",
                     "--budgets", "40", "--episodes", "10", "--features", "paper", "action",
                     "--queries", "primary", "learned", "--phat", "prior", "feedback",
                     "--temperature", "1", "0.1", "--all-nse-label", "safe", "none",
                     "--query-actions", "all", "moving", "--utility", "paper",
                     "normalized") == 0
    results = pd.read_csv(out / "results.csv")
    assert set(results["variant"]) == {
        "main", "features=action", "query_policy=learned", "phat=feedback", "temperature=0.1",
        "all_nse_label=none", "query_actions=moving", "utility=normalized"}
    assert set(results[results["variant"] != "main"]["method"]) == {"afs"}
    assert (results.loc[results["variant"] == "temperature=0.1", "temperature"] == 0.1).all()
    summary = (out / "summary.md").read_text()
    assert "## Share of queries per format" in summary
    config = json.loads((out / "config.json").read_text())
    assert "--all-nse-label safe none" in config["command"]


def test_varied_preferences_give_each_trial_its_own_participant_and_report_effort(tmp_path):
    out = tmp_path / "varied"
    methods = ["afs", "random_format", "correction_only"]
    assert _simulate(out, "--domains", "vase", "--methods", *methods, "--trials", "2",
                     "--budgets", "60", "--episodes", "5", "--preferences", "varied") == 0
    results = pd.read_csv(out / "results.csv")
    assert set(results["method"]) == set(methods)
    assert ((results["effort"] >= 0) & (results["effort"] <= results["budget_used"])).all()
    # correction_only asks in one format; the two trials' participants differ in its cost,
    # so their numbers of rounds differ although the budget is the same
    corr = results[results["method"] == "correction_only"]
    assert (corr["queries_total"] == corr["queries_correction"]).all()
    assert corr["iterations"].nunique() == 2
    assert "Preferences varied" in (out / "summary.md").read_text()
    config = json.loads((out / "config.json").read_text())
    assert "--preferences varied" in config["command"]
    assert config["parameters"]["varied_preferences"] is True
