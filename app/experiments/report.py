"""Tables and plots of an experiment: results.csv, summary.csv, summary.md and PNG figures.

Plots are drawn on ``matplotlib.figure.Figure`` objects (the Agg canvas, no global backend or
pyplot state). Each plot is made when the run holds the data for it: the KLD figure needs both
stopping rules, the clustering figure more than one (clustering, K) pair.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from app.afs.formats import FORMAT_NAMES
from app.experiments.spec import METHOD_NAMES, ExperimentSpec, Setting

SETTING_COLUMNS = [f.name for f in fields(Setting)]
GROUP_KEYS = ["domain", "method", "variant", *SETTING_COLUMNS, "delta", "budget"]
SUMMARY_METRICS = ["penalty", "mild", "severe", "cost", "goal_rate", "train_penalty",
                   "train_cost", "queries_total", *(f"queries_{f}" for f in FORMAT_NAMES),
                   "budget_used", "effort", "iterations", "model_fit", "wall_time"]
_DPI = 90
_METHOD_STYLE = {"naive": {"linestyle": "--", "color": "0.4"},
                 "oracle": {"linestyle": ":", "color": "0.1"}}


def summarise(results: pd.DataFrame) -> pd.DataFrame:
    """Mean and standard error (over trials) of each metric per (domain, method, variant, B)."""
    grouped = results.groupby(GROUP_KEYS, sort=False)
    summary = grouped.size().rename("n").to_frame()
    for metric in SUMMARY_METRICS:
        summary[f"{metric}_mean"] = grouped[metric].mean()
        summary[f"{metric}_se"] = grouped[metric].std(ddof=1) / np.sqrt(summary["n"])
    return summary.reset_index()


def write_tables(results: pd.DataFrame, summary: pd.DataFrame, out: Path,
                 spec: ExperimentSpec) -> None:
    results.to_csv(out / "results.csv", index=False)
    summary.to_csv(out / "summary.csv", index=False)
    (out / "summary.md").write_text(summary_markdown(summary, spec))


def summary_markdown(summary: pd.DataFrame, spec: ExperimentSpec) -> str:
    """The summary as Markdown tables: penalty per budget, everything at the largest budget."""
    top = max(spec.budgets)
    budgets = list(spec.budgets)
    main = summary[summary["variant"] == "main"]
    lines = [f"# Simulated experiments: {spec.trials} trials, seed {spec.seed}", "",
             "Mean ± standard error over trials. Penalty and cost are measured on the test "
             "maps (test1-3, averaged) where a domain has them, else on the train map; "
             "`train penalty` is on the train map the robot learned on; `effort` is the "
             "participant's C(f) summed over the rounds they answered."
             + (" Preferences varied: each trial's participant has their own psi and C "
                "(psi ~ U(0.2, 0.95), C ~ U(1, 10) per format)." if spec.varied_preferences
                else ""), ""]
    lines += ["## Average NSE penalty per budget", ""]
    lines += _table(["domain", "method", *[f"B={b:g}" for b in budgets]],
                    [[d, m, *[_cell(g[g["budget"] == b], "penalty") for b in budgets]]
                     for (d, m), g in main.groupby(["domain", "method"], sort=False)])
    lines += ["", f"## At the largest budget (B={top:g})", ""]
    at_top = summary[summary["budget"] == top]
    rows = [[r["domain"], r["method"], r["variant"], _pm(r, "penalty"), _pm(r, "cost"),
             _pm(r, "mild"), _pm(r, "severe"), _pm(r, "train_penalty"),
             _pm(r, "budget_used", 0), _pm(r, "effort", 0), _pm(r, "queries_total", 0)]
            for _, r in at_top.iterrows()]
    lines += _table(["domain", "method", "variant", "penalty", "task cost", "mild NSEs",
                     "severe NSEs", "train penalty", "budget used", "effort", "queries"], rows)
    lines += ["", f"## Share of queries per format (B={top:g}, main setting)", "",
              "Queries asked in each format as a share of all queries, pooled over trials "
              "(answered or not); `-`: a format the domain's preference model does not offer.",
              ""]
    lines += _table(["domain", "method", *FORMAT_NAMES],
                    [[r["domain"], r["method"], *_shares(r, spec.preferences[r["domain"]])]
                     for _, r in at_top[at_top["variant"] == "main"].iterrows()
                     if r["queries_total_mean"] > 0])
    variants = summary[summary["variant"] != "main"]
    if len(variants):
        lines += ["", "## Variants of the main setting (penalty per budget)", ""]
        keys = ["domain", "method", "variant"]
        both = summary[summary["method"].isin(variants["method"].unique())]
        lines += _table([*keys, *[f"B={b:g}" for b in budgets]],
                        [[*k, *[_cell(g[g["budget"] == b], "penalty") for b in budgets]]
                         for k, g in both.groupby(keys, sort=False)])
    return "\n".join(lines) + "\n"


def _shares(row: pd.Series, preferences) -> list[str]:
    total = row["queries_total_mean"]
    return [f"{100 * row[f'queries_{f}_mean'] / total:.0f}%" if f in preferences.formats
            else "-" for f in FORMAT_NAMES]


def _cell(rows: pd.DataFrame, metric: str) -> str:
    return _pm(rows.iloc[0], metric) if len(rows) else ""


def _pm(row: pd.Series, metric: str, digits: int = 2) -> str:
    mean, se = row[f"{metric}_mean"], row[f"{metric}_se"]
    return f"{mean:.{digits}f} ± {se:.{digits}f}" if not pd.isna(se) else f"{mean:.{digits}f}"


def _table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return out + ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]


# -- plots -----------------------------------------------------------------------------------
def write_plots(summary: pd.DataFrame, traces: pd.DataFrame, out: Path,
                spec: ExperimentSpec) -> list[str]:
    """Draw every plot the data supports; returns the file names written."""
    written = []
    for name, draw in (("penalty_vs_budget.png", _penalty_vs_budget),
                       ("kld_stopping.png", _kld_stopping),
                       ("clustering.png", _clustering), ("variants.png", _variants)):
        fig = draw(summary, spec)
        if fig is not None:
            fig.savefig(out / name, dpi=_DPI)
            written.append(name)
    if len(traces):
        _format_utility(traces, spec).savefig(out / "format_utility.png", dpi=_DPI)
        written.append("format_utility.png")
    return written


def _grid(n: int, width: float = 4.2, height: float = 3.2) -> tuple[Figure, list]:
    ncols = min(3, n)
    nrows = math.ceil(n / ncols)
    fig = Figure(figsize=(width * ncols, height * nrows + 0.8), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig, list(axes[:n])


def _penalty_vs_budget(summary: pd.DataFrame, spec: ExperimentSpec) -> Figure:
    """Paper, Fig. "Average penalty incurred when querying with different ... techniques"."""
    main = summary[summary["variant"] == "main"]
    fig, axes = _grid(len(spec.domains))
    for ax, domain in zip(axes, spec.domains, strict=True):
        for method, rows in main[main["domain"] == domain].groupby("method", sort=False):
            style = _METHOD_STYLE.get(method, {"color": f"C{METHOD_NAMES.index(method)}"})
            ax.errorbar(rows["budget"], rows["penalty_mean"], yerr=rows["penalty_se"].fillna(0),
                        marker="o", markersize=3, capsize=2, label=method, **style)
        ax.set(title=domain, xlabel="budget B", ylabel="avg NSE penalty")
        ax.set_xticks(list(spec.budgets))
    _legend(fig, axes)
    return fig


def _legend(fig: Figure, axes: list, title: str | None = None) -> None:
    """One legend below the panels with every label of every panel."""
    entries: dict[str, object] = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            entries.setdefault(label, handle)
    labels = list(entries)
    fig.legend(list(entries.values()), labels, loc="outside lower center",
               ncols=min(len(labels), 8), fontsize="small", title=title)


def _only_changing(summary: pd.DataFrame, spec: ExperimentSpec, *free: str) -> pd.DataFrame:
    """Rows whose setting equals the main one except in the ``free`` columns."""
    fixed = asdict(spec.main)
    mask = np.ones(len(summary), dtype=bool)
    for column, value in fixed.items():
        if column not in free:
            mask &= (summary[column] == value).to_numpy()
    return summary[mask & summary["method"].isin(spec.variant_methods).to_numpy()]


def _kld_stopping(summary: pd.DataFrame, spec: ExperimentSpec) -> Figure | None:
    """Paper, Fig. "... budget B=400, and KL divergence (KLD) as the stopping criterion"."""
    top = max(spec.budgets)
    rows = _only_changing(summary, spec, "stopping")
    rows = rows[rows["budget"] == top]
    if rows["stopping"].nunique() < 2:
        return None
    method = rows["method"].iloc[0]
    rows = rows[rows["method"] == method]
    fig = Figure(figsize=(1.6 + 1.5 * len(spec.domains), 3.6), layout="constrained")
    ax = fig.subplots()
    width = 0.38
    for k, (rule, label) in enumerate((("budget", f"budget B={top:g}"),
                                       ("kld", f"KLD, δ={spec.delta:g} (cap B={top:g})"))):
        part = rows[rows["stopping"] == rule].set_index("domain").reindex(list(spec.domains))
        x = np.arange(len(spec.domains)) + (k - 0.5) * width
        bars = ax.bar(x, part["penalty_mean"], width, yerr=part["penalty_se"].fillna(0),
                      capsize=2, label=label)
        ax.bar_label(bars, labels=[f"B used {u:.0f}" for u in part["budget_used_mean"]],
                     fontsize="x-small", padding=2)
    ax.set_xticks(np.arange(len(spec.domains)), list(spec.domains))
    ax.set(ylabel="avg NSE penalty", title=f"{method}: stopping by budget vs KL divergence")
    ax.legend(fontsize="small")
    return fig


def _clustering(summary: pd.DataFrame, spec: ExperimentSpec) -> Figure | None:
    """Paper, appendix Fig.: AFS with KMeans and KCenters for several K."""
    top = max(spec.budgets)
    rows = _only_changing(summary, spec, "clustering", "n_clusters")
    rows = rows[(rows["budget"] == top) & (rows["method"] == "afs")]
    if len(rows.groupby(["clustering", "n_clusters"])) < 2:
        return None
    fig, axes = _grid(len(spec.domains), width=3.6, height=3.0)
    for ax, domain in zip(axes, spec.domains, strict=True):
        for k, (algorithm, part) in enumerate(
                rows[rows["domain"] == domain].groupby("clustering", sort=False)):
            part = part.sort_values("n_clusters")
            ax.errorbar(part["n_clusters"] + 0.04 * (2 * k - 1), part["penalty_mean"],
                        yerr=part["penalty_se"].fillna(0), marker="os"[k % 2], capsize=2,
                        linestyle=("-", "--")[k % 2], label=algorithm)
        ax.set(title=domain, xlabel="number of clusters K", ylabel=f"avg NSE penalty, B={top:g}")
        ax.set_xticks(sorted(rows["n_clusters"].unique()))
    _legend(fig, axes)
    return fig


def _variants(summary: pd.DataFrame, spec: ExperimentSpec) -> Figure | None:
    """Penalty per budget of every setting the variant methods ran (e.g. the Eq. 4 ablation)."""
    rows = summary[summary["method"].isin(spec.variant_methods)]
    if rows["variant"].nunique() < 2:
        return None
    fig, axes = _grid(len(spec.domains))
    for ax, domain in zip(axes, spec.domains, strict=True):
        for (method, variant), part in rows[rows["domain"] == domain].groupby(
                ["method", "variant"], sort=False):
            ax.errorbar(part["budget"], part["penalty_mean"], yerr=part["penalty_se"].fillna(0),
                        marker="o", markersize=3, capsize=2, label=f"{method} ({variant})")
        ax.set(title=domain, xlabel="budget B", ylabel="avg NSE penalty")
        ax.set_xticks(list(spec.budgets))
    _legend(fig, axes)
    return fig


def _format_utility(traces: pd.DataFrame, spec: ExperimentSpec) -> Figure:
    """Paper, Fig. "Feedback utility of each format across iterations" (one AFS run).

    A format not yet answered (n_f = 0) has a huge exploration bonus (Eq. 4 with epsilon); the
    y axis stops above the other values and such points are drawn on its upper edge.
    """
    domains = [d for d in spec.domains if d in set(traces["domain"])]
    fig, axes = _grid(len(domains), width=4.6, height=3.2)
    for ax, domain in zip(axes, domains, strict=True):
        rows = traces[traces["domain"] == domain]
        ceiling = 1.15 * float(rows["utility"].quantile(0.9))
        for fmt, part in rows.groupby("format", sort=False):
            color = f"C{FORMAT_NAMES.index(fmt)}"
            shown = part["utility"].clip(upper=ceiling)
            ax.plot(part["iteration"], shown, color=color, linewidth=1, label=fmt)
            chosen = part["chosen"].to_numpy()
            ax.scatter(part["iteration"][chosen], shown[chosen], s=14, edgecolors=color,
                       zorder=3, facecolors=[color if r else "none"
                                             for r in part["received"][chosen]])
        ax.set_ylim(top=ceiling * 1.02)
        ax.set(title=f"{domain}: AFS, trial 0", xlabel="iteration t",
               ylabel="feedback utility (Eq. 4)")
    _legend(fig, axes, title="dots: format asked (filled: feedback received); values above "
                             "the axis (formats never answered) drawn at the top")
    return fig
