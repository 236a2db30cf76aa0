"""The analysis report: Markdown and HTML with a box plot per measure (:mod:`plots`).

``write_report`` writes into a directory ``report.md`` (figures as ``figures/<key>.png``),
``report.html`` (self-contained: the figures are embedded), ``analysis.json`` (every number) and
``anova.csv``, ``descriptives.csv``, ``posthoc.csv`` (:mod:`tables`). ``report_html_body`` is
what the console's report page shows.
"""

from __future__ import annotations

import base64
import json
from pathlib import Path

import numpy as np
import pandas as pd
from jinja2 import Environment
from markupsafe import Markup

from app.analysis.participants_table import FLOW, participants_markdown, provenance_line
from app.analysis.plots import figures
from app.analysis.posthoc import HOLM, TUKEY
from app.analysis.statistics import ALPHA, Analysis, Test, apa_anova, format_p
from app.analysis.tables import anova_table, descriptives_table, posthoc_table

__all__ = ["figures", "method_text", "report_html", "report_html_body", "report_markdown",
           "write_report"]

FAMILY_TITLES = {"conditions": "Across learning conditions",
                 "formats": "Across feedback formats (training phase)",
                 "descriptive": "Descriptive only"}
METHOD_NAMES = {TUKEY: "Tukey", HOLM: "Holm"}


def method_text(analysis: Analysis) -> str:
    """The report's Method paragraph, for the post hoc method and participants of ``analysis``."""
    chosen = ("Tukey HSD on the rANOVA's error term (df = (n - 1)(k - 1); the default, as in "
              "the paper; the 95% intervals of the differences are Tukey's simultaneous ones)"
              if analysis.posthoc == TUKEY else
              "Holm-corrected paired t tests (df = n - 1; the 95% intervals of the differences "
              "are each pair's own, not adjusted)")
    return (
        "Scores per participant: NASA-TLX workload is the mean of the six subscales (raw TLX; "
        "the weighted TLX is a second measure when the protocol asks the pairwise comparisons), "
        "each RoSAS factor the mean of its six items, single-item measures the answer itself; "
        "the NSE penalty and mild/severe NSE counts are those of the learned policy on the true "
        "NSEs (mean of 100 rollouts). Each measure was compared across levels with a one-way "
        "repeated-measures ANOVA (pingouin `rm_anova`): F with its degrees of freedom, p and the "
        "generalised eta squared. Mauchly's test checked sphericity; when it rejected it "
        f"(p < {ALPHA}) the Greenhouse-Geisser correction decided significance (df x epsilon "
        "and its p are reported); otherwise the uncorrected p did, as in the paper. When the "
        f"effect was significant (p < {ALPHA}), every pair of levels was compared by {chosen}. "
        "Tukey's pooled error term assumes sphericity, so where Mauchly's test rejected it the "
        "comparisons are Holm-corrected paired t tests. Effect sizes of the comparisons are "
        "Cohen's d_z (mean of the paired differences / their SD) with exact 95% intervals from "
        "the noncentral t distribution. Order effects: for each measure across conditions, the "
        "same rANOVA with the position in the participant's condition order as the factor, on "
        "the same participants. Only participants with a score at every level enter a test; M, "
        "SE (SD / sqrt(n)) and the 95% t interval of the mean are over those participants. "
        f"{analysis.inclusion.describe()} Box plots: box = quartiles, line = "
        "median, diamond = mean, dots = participants (each drawn once), brackets = significant "
        "pairwise differences.")


def _detail(t: Test) -> str:
    """What follows the APA line: n, sphericity, exclusions, notes."""
    parts = []
    if t.anova:
        a = t.anova
        parts.append(f"n = {t.n}")
        if a.mauchly_p is not None:
            parts.append(f"Mauchly W = {a.mauchly_w:.2f}, {format_p(a.mauchly_p)}")
        if a.corrected:
            parts.append(f"uncorrected F({a.df1}, {a.df2}), {format_p(a.p)}")
        elif a.p_gg is not None and a.epsilon is not None and len(t.levels) > 2:
            parts.append(f"Greenhouse-Geisser ε = {a.epsilon:.2f}, {format_p(a.p_gg)}")
    text = f" ({'; '.join(parts)})" if parts else ""
    if t.excluded:
        text += f". Excluded for incomplete data: {', '.join(map(str, t.excluded))}"
    for note in (t.note if t.anova else "", t.posthoc_note):
        if note:
            text += f". {note[0].upper()}{note[1:]}"
    return text


def _order(t: Test) -> str:
    if t.order is not None:
        return apa_anova(t.order)
    return t.order_note


def _order_line(t: Test) -> str:
    """The order-effect test with the means by position, for a test's own section."""
    text = _order(t)
    if t.order is not None and t.order_descriptives:
        means = ", ".join(_num(d.mean) for d in t.order_descriptives)
        text += f"; M by position, first to last: {means}"
        if t.order_note:
            text += f" ({t.order_note})"
    return text


def _num(x: float | None) -> str:
    return "" if x is None or not np.isfinite(x) else f"{x:.2f}"


def _ci(low: float | None, high: float | None) -> str:
    return f"[{_num(low)}, {_num(high)}]" if _num(low) else ""


def _pairs(t: Test) -> str:
    hits = [f"{c.a} vs {c.b} ({format_p(c.p)})" for c in t.posthoc if c.p < ALPHA]
    if t.posthoc and not hits:
        return "none"
    if hits:
        return f"{METHOD_NAMES.get(t.posthoc_method, '')}: " + "; ".join(hits)
    return ""


_HTML = """<h1>{{ title }}</h1>
{% if analysis.provenance %}<p class="report-meta">{{ provenance_line(analysis.provenance)
 | replace("`", "") }}</p>{% endif %}
{% if analysis.participants %}{% set p = analysis.participants %}
<h2>Participants</h2>
<table class="report-flow"><thead><tr><th>Flow</th><th>N</th></tr></thead><tbody>
{% for key, label in flow_rows %}<tr><td>{{ label }}</td><td>{{ p.flow[key] }}</td></tr>
{% endfor %}</tbody></table>
<p>Described: the {{ p.n }} participants neither declined, screened out nor timed out.
{% if p.age %} Age: M = {{ num(p.age.mean) }}{% if p.age.sd is not none %}, SD =
 {{ num(p.age.sd) }}{% endif %}, range {{ p.age.min|int }}-{{ p.age.max|int }}
 (n = {{ p.age.n }}).{% endif %}</p>
{% for item, heading in (("gender", "Gender"), ("robot_experience",
 "Prior experience with robots")) if p[item] %}
<table class="report-demographics"><thead><tr><th>{{ heading }}</th><th>n</th><th>%</th></tr>
</thead><tbody>{% for r in p[item] %}<tr><td>{{ r.answer }}</td><td>{{ r.n }}</td>
<td>{{ "%.1f"|format(100 * r.share) }}</td></tr>{% endfor %}</tbody></table>
{% endfor %}{% endif %}
<p class="report-meta">{{ analysis.n_participants }} participants{% if analysis.source %};
 data: {{ analysis.source }}{% endif %}. {{ analysis.inclusion.describe() }}
{%- for reason, ids in analysis.left_out.items() %} Left out as {{ reason }}:
 {{ ids|join(', ') }}.{% endfor %}{% for note in analysis.notes %} Note: {{ note }}.{% endfor %}
</p>
<h2>Method</h2>
<p>{{ method | replace("`", "") }}</p>
<h2>Summary</h2>
<table class="report-summary">
<thead><tr><th>Factor</th><th>Measure</th><th>n</th><th>Result</th>
<th>Post hoc (p &lt; {{ alpha }})</th><th>Order effect</th></tr></thead>
<tbody>{% for t in analysis.tests if t.factor %}
<tr class="{{ 'significant' if t.significant else '' }}"><td>{{ t.factor }}</td>
<td><a href="#{{ t.key }}">{{ t.title }}</a></td><td>{{ t.n }}</td><td>{{ t.apa() }}</td>
<td>{{ pairs(t) }}</td><td>{{ order(t) }}</td></tr>{% endfor %}
</tbody></table>
{% for family, tests in families %}
<h2>{{ family_titles[family] }}</h2>
{% for t in tests %}
<section class="report-test" id="{{ t.key }}">
<h3>{{ t.title }}</h3>
{% if t.description %}<p class="report-desc">{{ t.description }}</p>{% endif %}
<p class="report-result"><strong>{{ t.apa() }}</strong>{{ detail(t) }}.</p>
{% if t.factor == 'condition' and order(t) %}<p class="report-order">Order effect (position
 in the condition order): {{ order_line(t) }}.</p>{% endif %}
<div class="report-row">
<table class="report-desc-table"><thead><tr><th>{{ t.factor or '' }}</th><th>n</th><th>M</th>
<th>SE</th><th>95% CI</th><th>SD</th></tr></thead><tbody>
{% for d in t.descriptives %}<tr><td>{{ d.level or 'all' }}</td><td>{{ d.n }}</td>
<td>{{ num(d.mean) }}</td><td>{{ num(d.se) }}</td><td>{{ ci(d.ci_low, d.ci_high) }}</td>
<td>{{ num(d.sd) }}</td></tr>{% endfor %}
</tbody></table>
{% if images.get(t.key) %}<img class="report-figure" alt="box plot of {{ t.title }}"
 src="{{ images[t.key] }}">{% endif %}
</div>
{% if t.posthoc %}
<table class="report-posthoc"><thead><tr><th>A</th><th>B</th><th>M(A) - M(B)</th>
<th>95% CI</th><th>SE</th><th>t(df)</th><th>p ({{ method_names[t.posthoc_method] }})</th>
<th>d_z [95% CI]</th></tr></thead><tbody>
{% for c in t.posthoc %}<tr class="{{ 'significant' if c.p < alpha else '' }}">
<td>{{ c.a }}</td><td>{{ c.b }}</td><td>{{ num(c.diff) }}</td><td>{{ ci(c.ci_low, c.ci_high) }}</td>
<td>{{ num(c.se) }}</td><td>{{ num(c.t) }} ({{ c.df }})</td><td>{{ fmt(c.p) }}</td>
<td>{{ num(c.d_z) }} {{ ci(c.d_z_ci_low, c.d_z_ci_high) }}</td></tr>{% endfor %}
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


def report_html_body(analysis: Analysis, images: dict[str, str], title: str) -> str:
    """The report as an HTML fragment; ``images`` maps a test's key to an image URL."""
    families = [(f, analysis.family(f)) for f in FAMILY_TITLES if analysis.family(f)]
    return _env.from_string(_HTML).render(
        title=title, analysis=analysis, families=families, family_titles=FAMILY_TITLES,
        method=method_text(analysis), images=images, alpha=ALPHA, fmt=format_p, num=_num,
        ci=_ci, pairs=_pairs, order=_order, order_line=_order_line, detail=_detail,
        method_names=METHOD_NAMES, provenance_line=provenance_line, flow_rows=FLOW)


def report_html(analysis: Analysis, pngs: dict[str, bytes], title: str) -> str:
    """A self-contained HTML page (figures embedded as data URLs)."""
    images = {k: "data:image/png;base64," + base64.b64encode(v).decode() for k, v in pngs.items()}
    body = report_html_body(analysis, images, title)
    return _env.from_string(_PAGE).render(title=title, body=Markup(body))


def report_markdown(analysis: Analysis, title: str, figure_dir: str = "figures") -> str:
    """The report as Markdown, the figures linked from ``figure_dir``."""
    meta = (f"{analysis.n_participants} participants"
            + (f"; data: {analysis.source}" if analysis.source else "") + ". "
            + analysis.inclusion.describe()
            + "".join(f" Left out as {reason}: {', '.join(map(str, ids))}."
                      for reason, ids in analysis.left_out.items())
            + "".join(f" Note: {note}." for note in analysis.notes))
    lines = [f"# {title}", ""]
    if analysis.provenance:
        lines += [provenance_line(analysis.provenance), ""]
    lines += [meta, ""]
    if analysis.participants:
        lines += participants_markdown(analysis.participants)
    lines += ["## Method", "", method_text(analysis), "",
             "## Summary", "", "| factor | measure | n | result | post hoc | order effect |",
             "|---|---|---|---|---|---|"]
    lines += [f"| {t.factor} | {t.title} | {t.n} | {t.apa()} | {_pairs(t)} | {_order(t)} |"
              for t in analysis.tests if t.factor]
    for family, title_ in FAMILY_TITLES.items():
        tests = analysis.family(family)
        if tests:
            lines += ["", f"## {title_}"]
            for t in tests:
                lines += _markdown_test(t, figure_dir)
    return "\n".join(lines) + "\n"


def _markdown_test(t: Test, figure_dir: str) -> list[str]:
    lines = ["", f"### {t.title}", ""]
    if t.description:
        lines += [f"_{t.description}_", ""]
    lines += [f"**{t.apa()}**{_detail(t)}.", ""]
    if t.factor == "condition" and _order(t):
        lines += [f"Order effect (position in the condition order): {_order_line(t)}.", ""]
    lines += [f"| {t.factor or ''} | n | M | SE | 95% CI | SD |", "|---|---|---|---|---|---|"]
    lines += [f"| {d.level or 'all'} | {d.n} | {_num(d.mean)} | {_num(d.se)} | "
              f"{_ci(d.ci_low, d.ci_high)} | {_num(d.sd)} |" for d in t.descriptives]
    if t.posthoc:
        method = METHOD_NAMES[t.posthoc_method]
        lines += ["", f"| A | B | M(A) - M(B) | 95% CI | SE | t(df) | p ({method}) | "
                      "d_z [95% CI] |", "|---|---|---|---|---|---|---|---|"]
        lines += [f"| {c.a} | {c.b} | {_num(c.diff)} | {_ci(c.ci_low, c.ci_high)} | "
                  f"{_num(c.se)} | {_num(c.t)} ({c.df}) | {format_p(c.p)} | {_num(c.d_z)} "
                  f"{_ci(c.d_z_ci_low, c.d_z_ci_high)} |" for c in t.posthoc]
    if t.n > 0:
        lines += ["", f"![{t.title}]({figure_dir}/{t.key}.png)"]
    return lines


def write_report(analysis: Analysis, scores: pd.DataFrame, out_dir: str | Path,
                 title: str = "Analysis") -> list[Path]:
    """Write the report files into ``out_dir``.

    Parameters
    ----------
    analysis : Analysis
        The result of :func:`app.analysis.statistics.analyze`.
    scores : DataFrame
        The scores it was computed from (for the figures).
    out_dir : str or Path
        Created if missing.
    title : str
        The report's first heading.

    Returns
    -------
    list of Path
        Every file written.
    """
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
             "anova.csv": anova_table(analysis).to_csv(index=False),
             "descriptives.csv": descriptives_table(analysis).to_csv(index=False),
             "posthoc.csv": posthoc_table(analysis).to_csv(index=False)}
    for name, text in files.items():
        path = out / name
        path.write_text(text, encoding="utf-8")
        written.append(path)
    return written
