"""The analysis report: Markdown and HTML with a box plot per measure (matplotlib, Agg).

``write_report`` writes into a directory ``report.md`` (figures as ``figures/<key>.png``),
``report.html`` (self-contained: the figures are embedded), ``analysis.json`` (every number) and
``anova.csv``, ``descriptives.csv``, ``posthoc.csv``. ``report_html_body`` is what the console's
report page shows.
"""

from __future__ import annotations

import base64
import io
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402 - after choosing the backend
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from jinja2 import Environment  # noqa: E402
from markupsafe import Markup  # noqa: E402

from app.analysis.statistics import ALPHA, Analysis, Test, format_p  # noqa: E402

FAMILY_TITLES = {"conditions": "Across learning conditions",
                 "formats": "Across feedback formats (training phase)",
                 "descriptive": "Descriptive only"}

METHOD = (
    "Scores per participant: NASA-TLX workload is the mean of the six subscales (raw TLX; "
    "weighted when the protocol asks the pairwise comparisons), each RoSAS factor the mean of "
    "its six items, single-item measures the answer itself; the NSE penalty and mild/severe NSE "
    "counts are those of the learned policy on the true NSEs (mean of 100 rollouts). Each "
    "measure was compared across levels with a one-way repeated-measures ANOVA (pingouin "
    "`rm_anova`): F with its degrees of freedom, the uncorrected p (as in the paper; the "
    "Greenhouse-Geisser corrected p and Mauchly's test are listed too) and the generalised eta "
    f"squared. When p < {ALPHA}, Tukey HSD post-hoc tests on the rANOVA's error term compared "
    "every pair of levels. Only participants with a score at every level enter a test; M and SE "
    "(SD / sqrt(n)) are over those participants. Box plots: box = quartiles, line = median, "
    "diamond = mean, dots = participants.")


def boxplot_png(test: Test, scores: pd.DataFrame) -> bytes:
    """A box plot of ``test``'s scores per level, with every participant's score as a dot."""
    values = _values(test, scores)
    labels = test.levels or ["all"]
    fig, ax = plt.subplots(figsize=(1.4 + 1.25 * len(labels), 3.4), dpi=110)
    data = [values.get(level, np.array([])) for level in labels]
    ax.boxplot(data, tick_labels=[_short(lv) for lv in labels], showmeans=True, widths=0.55,
               meanprops={"marker": "D", "markerfacecolor": "#d62728",
                          "markeredgecolor": "#d62728", "markersize": 5},
               medianprops={"color": "#1f77b4"})
    rng = np.random.default_rng(0)  # jitter only; the same picture every time
    for i, ys in enumerate(data, start=1):
        ax.scatter(i + rng.uniform(-0.12, 0.12, len(ys)), ys, s=12, color="#444", alpha=0.6,
                   zorder=3)
    ax.set_title(test.title, fontsize=10)
    ax.set_ylabel(test.measure, fontsize=8)
    ax.tick_params(axis="x", labelsize=8, rotation=20 if len(labels) > 3 else 0)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    out = io.BytesIO()
    fig.savefig(out, format="png")
    plt.close(fig)
    return out.getvalue()


def _values(test: Test, scores: pd.DataFrame) -> dict[str, np.ndarray]:
    """Per level, the (complete-case) participants' scores the test used."""
    rows = scores[scores["measure"] == test.measure]
    timing = rows["timing"].astype(object).where(rows["timing"].notna(), None)
    rows = rows[timing == test.timing] if test.timing else rows[timing.isna()]
    if test.factor is None:
        return {"all": rows.groupby("participant")["value"].mean().to_numpy()}
    rows = rows[rows[test.factor].isin(test.levels)]
    table = rows.pivot_table(index="participant", columns=test.factor, values="value",
                             aggfunc="mean").reindex(columns=test.levels).dropna()
    return {level: table[level].to_numpy() for level in test.levels}


def _short(level: str) -> str:
    return level.replace("_", "\n", 1) if len(level) > 12 else level


def figures(analysis: Analysis, scores: pd.DataFrame) -> dict[str, bytes]:
    """key -> PNG of every test with data."""
    return {t.key: boxplot_png(t, scores) for t in analysis.tests if t.n > 0}


_HTML = """<h1>{{ title }}</h1>
<p class="report-meta">{{ analysis.n_participants }} participants{% if analysis.source %};
 data: {{ analysis.source }}{% endif %}.</p>
<h2>Method</h2>
<p>{{ method | replace("`", "") }}</p>
<h2>Summary</h2>
<table class="report-summary">
<thead><tr><th>Factor</th><th>Measure</th><th>n</th><th>Result</th><th>GG p</th>
<th>Post hoc (Tukey, p &lt; {{ alpha }})</th></tr></thead>
<tbody>{% for t in analysis.tests if t.factor %}
<tr class="{{ 'significant' if t.significant else '' }}"><td>{{ t.factor }}</td>
<td><a href="#{{ t.key }}">{{ t.title }}</a></td><td>{{ t.n }}</td><td>{{ t.apa() }}</td>
<td>{{ fmt(t.anova.p_gg) if t.anova and t.anova.p_gg is not none else '' }}</td>
<td>{{ pairs(t) }}</td></tr>{% endfor %}
</tbody></table>
{% for family, tests in families %}
<h2>{{ family_titles[family] }}</h2>
{% for t in tests %}
<section class="report-test" id="{{ t.key }}">
<h3>{{ t.title }}</h3>
{% if t.description %}<p class="report-desc">{{ t.description }}</p>{% endif %}
<p class="report-result"><strong>{{ t.apa() }}</strong>{% if t.anova %} (n = {{ t.n }}
{%- if t.anova.p_gg is not none %}; Greenhouse-Geisser {{ fmt(t.anova.p_gg) }},
 ε = {{ "%.2f"|format(t.anova.epsilon) }}{% endif %}
{%- if t.anova.mauchly_p is not none %}; Mauchly W = {{ "%.2f"|format(t.anova.mauchly_w) }},
 {{ fmt(t.anova.mauchly_p) }}{% endif %}){% endif %}
{%- if t.excluded %}. Excluded for incomplete data: {{ t.excluded|join(', ') }}{% endif %}.</p>
<div class="report-row">
<table class="report-desc-table"><thead><tr><th>{{ t.factor or '' }}</th><th>n</th><th>M</th>
<th>SE</th><th>SD</th></tr></thead><tbody>
{% for d in t.descriptives %}<tr><td>{{ d.level or 'all' }}</td><td>{{ d.n }}</td>
<td>{{ num(d.mean) }}</td><td>{{ num(d.se) }}</td><td>{{ num(d.sd) }}</td></tr>{% endfor %}
</tbody></table>
{% if images.get(t.key) %}<img class="report-figure" alt="box plot of {{ t.title }}"
 src="{{ images[t.key] }}">{% endif %}
</div>
{% if t.posthoc %}
<table class="report-posthoc"><thead><tr><th>A</th><th>B</th><th>M(A) - M(B)</th><th>SE</th>
<th>t</th><th>p (Tukey)</th></tr></thead><tbody>
{% for c in t.posthoc %}<tr class="{{ 'significant' if c.p_tukey < alpha else '' }}">
<td>{{ c.a }}</td><td>{{ c.b }}</td><td>{{ num(c.diff) }}</td><td>{{ num(c.se) }}</td>
<td>{{ num(c.t) }}</td><td>{{ fmt(c.p_tukey) }}</td></tr>{% endfor %}
</tbody></table>
{% endif %}
</section>
{% endfor %}{% endfor %}
"""

_PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{{ title }}</title>
<style>
body { font: 14px/1.45 system-ui, sans-serif; margin: 2rem auto; max-width: 1100px;
       color: #222; padding: 0 1rem; }
table { border-collapse: collapse; margin: .5rem 0 1rem; }
th, td { border-bottom: 1px solid #ddd; padding: .25rem .6rem; text-align: left; }
tr.significant td { background: #fff6d6; }
.report-row { display: flex; gap: 1.5rem; align-items: flex-start; flex-wrap: wrap; }
.report-figure { max-width: 100%; }
.report-desc, .report-meta { color: #555; }
</style></head><body>
{{ body }}
</body></html>
"""

_env = Environment(autoescape=True)


def _num(x: float | None) -> str:
    return "" if x is None or not np.isfinite(x) else f"{x:.2f}"


def _pairs(t: Test) -> str:
    hits = [f"{c.a} vs {c.b} ({format_p(c.p_tukey)})" for c in t.posthoc if c.p_tukey < ALPHA]
    if t.posthoc and not hits:
        return "none"
    return "; ".join(hits)


def report_html_body(analysis: Analysis, images: dict[str, str], title: str) -> str:
    """The report as an HTML fragment; ``images`` maps a test's key to an image URL."""
    families = [(f, analysis.family(f)) for f in FAMILY_TITLES if analysis.family(f)]
    return _env.from_string(_HTML).render(
        title=title, analysis=analysis, families=families, family_titles=FAMILY_TITLES,
        method=METHOD, images=images, alpha=ALPHA, fmt=lambda p: format_p(p), num=_num,
        pairs=_pairs)


def report_html(analysis: Analysis, pngs: dict[str, bytes], title: str) -> str:
    """A self-contained HTML page (figures embedded as data URLs)."""
    images = {k: "data:image/png;base64," + base64.b64encode(v).decode() for k, v in pngs.items()}
    body = report_html_body(analysis, images, title)
    return _env.from_string(_PAGE).render(title=title, body=Markup(body))


def report_markdown(analysis: Analysis, title: str, figure_dir: str = "figures") -> str:
    lines = [f"# {title}", "", f"{analysis.n_participants} participants"
             + (f"; data: {analysis.source}" if analysis.source else "") + ".", "",
             "## Method", "", METHOD, "", "## Summary", "",
             "| factor | measure | n | result | GG p | post hoc (Tukey) |",
             "|---|---|---|---|---|---|"]
    for t in analysis.tests:
        if t.factor:
            gg = format_p(t.anova.p_gg) if t.anova and t.anova.p_gg is not None else ""
            lines.append(f"| {t.factor} | {t.title} | {t.n} | {t.apa()} | {gg} | "
                         f"{_pairs(t)} |")
    for family, title_ in FAMILY_TITLES.items():
        tests = analysis.family(family)
        if not tests:
            continue
        lines += ["", f"## {title_}"]
        for t in tests:
            lines += ["", f"### {t.title}", ""]
            if t.description:
                lines += [f"_{t.description}_", ""]
            detail = ""
            if t.anova:
                a = t.anova
                detail = f" (n = {t.n}"
                if a.p_gg is not None:
                    detail += f"; Greenhouse-Geisser {format_p(a.p_gg)}, ε = {a.epsilon:.2f}"
                if a.mauchly_p is not None:
                    detail += f"; Mauchly W = {a.mauchly_w:.2f}, {format_p(a.mauchly_p)}"
                detail += ")"
            if t.excluded:
                detail += f". Excluded for incomplete data: {', '.join(map(str, t.excluded))}"
            lines += [f"**{t.apa()}**{detail}.", "",
                      f"| {t.factor or ''} | n | M | SE | SD |", "|---|---|---|---|---|"]
            lines += [f"| {d.level or 'all'} | {d.n} | {_num(d.mean)} | {_num(d.se)} | "
                      f"{_num(d.sd)} |" for d in t.descriptives]
            if t.posthoc:
                lines += ["", "| A | B | M(A) - M(B) | SE | t | p (Tukey) |",
                          "|---|---|---|---|---|---|"]
                lines += [f"| {c.a} | {c.b} | {_num(c.diff)} | {_num(c.se)} | {_num(c.t)} | "
                          f"{format_p(c.p_tukey)} |" for c in t.posthoc]
            if t.n > 0:
                lines += ["", f"![{t.title}]({figure_dir}/{t.key}.png)"]
    return "\n".join(lines) + "\n"


def write_report(analysis: Analysis, scores: pd.DataFrame, out_dir: str | Path,
                 title: str = "Analysis") -> list[Path]:
    """Write the report files into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    pngs = figures(analysis, scores)
    written = []
    for key, png in pngs.items():
        path = out / "figures" / f"{key}.png"
        path.write_bytes(png)
        written.append(path)
    files = {"report.md": report_markdown(analysis, title),
             "report.html": report_html(analysis, pngs, title),
             "analysis.json": json.dumps(analysis.to_dict(), indent=2),
             "anova.csv": analysis.anova_table().to_csv(index=False),
             "descriptives.csv": analysis.descriptives_table().to_csv(index=False),
             "posthoc.csv": analysis.posthoc_table().to_csv(index=False)}
    for name, text in files.items():
        path = out / name
        path.write_text(text, encoding="utf-8")
        written.append(path)
    return written
