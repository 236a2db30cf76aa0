"""The paper's statistical analysis of a study's scores (paper, "Analysis").

For every measure, across the learning conditions (and, for the training ratings, across the
feedback formats): a one-way repeated-measures ANOVA with F, degrees of freedom, p and the
generalised eta squared (pingouin ``rm_anova``; the Greenhouse-Geisser corrected p and Mauchly's
test of sphericity are reported beside the uncorrected p the paper gives), Tukey post-hoc
comparisons when the effect is significant, and the mean and standard error per level.

Participants enter a test only with a score at every level of it (complete cases, as
``AnovaRM`` and ``ez`` require); several scores of one participant at one level are averaged
(``aggregate_func="mean"``). Means and standard errors are over the participants of the test;
SE = SD / sqrt(n).

Tukey's HSD for repeated measures uses the rANOVA's error term: for levels a and b,
t = (M_a - M_b) / sqrt(2 MS_error / n) and p = P(Q > sqrt(2) |t|) for the studentized range Q
with k levels and the error's degrees of freedom ((n - 1)(k - 1)). This is ``pingouin.
pairwise_tukey`` with the within-participant error in place of the between-groups one (and what
R's ``emmeans`` gives with its Tukey adjustment on ``aov(y ~ condition + Error(subject /
condition))``); the between-subjects Tukey would treat the repeated scores as independent.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import pandas as pd
import pingouin as pg
from scipy.stats import studentized_range

from app.analysis.measures import MEASURES

ALPHA = 0.05

#: The order measures are reported in (others follow alphabetically).
MEASURE_ORDER = ("nse_penalty", "mild_nse", "severe_nse", "task_cost", "nasa_tlx",
                 "rosas_competence", "rosas_warmth", "rosas_discomfort", "trust", "trust_change",
                 "alignment_critical_states", "alignment_formats", "psi_rating", "effort",
                 "closing_speed", "closing_safety", "closing_multi_vs_single")
_TIMING_ORDER = {"before": 0, None: 1, "after": 2}


@dataclass
class Descriptive:
    level: str | None
    n: int
    mean: float
    sd: float
    se: float


@dataclass
class Anova:
    """One within-participant factor; ``p`` is uncorrected (as the paper reports it)."""

    F: float
    df1: int
    df2: int
    p: float
    ng2: float  # generalised eta squared
    p_gg: float | None = None  # Greenhouse-Geisser corrected p
    epsilon: float | None = None  # Greenhouse-Geisser epsilon
    sphericity: bool | None = None  # Mauchly's test not significant
    mauchly_w: float | None = None
    mauchly_p: float | None = None
    ss_effect: float = 0.0
    ss_error: float = 0.0
    ms_error: float = 0.0


@dataclass
class Pairwise:
    """A Tukey post-hoc comparison: diff = mean_a - mean_b."""

    a: str
    b: str
    mean_a: float
    mean_b: float
    diff: float
    se: float
    t: float
    p_tukey: float


@dataclass
class Test:
    """One measure across the levels of one factor (or a measure without a factor)."""

    family: str  # conditions | formats | descriptive
    factor: str | None  # condition | format | None
    measure: str
    timing: str | None
    levels: list[str]
    n: int
    descriptives: list[Descriptive]
    anova: Anova | None = None
    posthoc: list[Pairwise] = field(default_factory=list)
    excluded: list[int] = field(default_factory=list)  # participants with incomplete data
    note: str = ""
    timing_shown: bool = True  # False when the measure is asked at one timing only

    @property
    def key(self) -> str:
        return f"{self.family}_{self.measure}" + (f"_{self.timing}" if self.timing else "")

    @property
    def title(self) -> str:
        name = MEASURE_TITLES.get(self.measure, self.measure.replace("_", " "))
        return name + (f" ({self.timing})" if self.timing and self.timing_shown else "")

    @property
    def description(self) -> str:
        return MEASURES.get(self.measure, "")

    @property
    def significant(self) -> bool:
        return self.anova is not None and self.anova.p < ALPHA

    def apa(self) -> str:
        """The result as the paper writes it: F(3, 87) = 3.73, p = 0.014, eta2_G = 0.030."""
        if self.anova is None:
            return self.note or "no test"
        a = self.anova
        return f"F({a.df1}, {a.df2}) = {a.F:.2f}, {format_p(a.p)}, η²G = {a.ng2:.3f}"

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out.update(key=self.key, title=self.title, description=self.description,
                   significant=self.significant, apa=self.apa())
        return _finite(out)


MEASURE_TITLES = {
    "nse_penalty": "NSE penalty (H1)", "mild_nse": "Mild NSEs", "severe_nse": "Severe NSEs",
    "task_cost": "Task cost", "nasa_tlx": "NASA-TLX workload",
    "rosas_competence": "RoSAS competence", "rosas_warmth": "RoSAS warmth",
    "rosas_discomfort": "RoSAS discomfort", "trust": "Trust", "trust_change": "Trust change",
    "alignment_critical_states": "Alignment: critical states",
    "alignment_formats": "Alignment: feedback formats", "psi_rating": "Likelihood of answering",
    "effort": "Effort C(f)", "closing_speed": "Closing: learning speed",
    "closing_safety": "Closing: safety", "closing_multi_vs_single": "Closing: several formats "
                                                                    "vs one",
    "pilot_intelligent_feedback": "Pilot: intelligent format choice",
    "pilot_critical_states": "Pilot: critical states", "pilot_improved": "Pilot: improved",
}


@dataclass
class Analysis:
    tests: list[Test]
    n_participants: int
    source: str = ""

    def family(self, name: str) -> list[Test]:
        return [t for t in self.tests if t.family == name]

    def get(self, measure: str, family: str = "conditions", timing: str | None = None) -> Test:
        for t in self.tests:
            if (t.family, t.measure, t.timing) == (family, measure, timing):
                return t
        raise KeyError(f"no test of {measure!r} ({family}, timing {timing!r})")

    def to_dict(self) -> dict[str, Any]:
        return {"source": self.source, "n_participants": self.n_participants, "alpha": ALPHA,
                "tests": [t.to_dict() for t in self.tests]}

    def anova_table(self) -> pd.DataFrame:
        rows = []
        for t in self.tests:
            a = t.anova
            rows.append({"family": t.family, "factor": t.factor, "measure": t.measure,
                         "timing": t.timing, "n": t.n, "k": len(t.levels),
                         "F": a and a.F, "df1": a and a.df1, "df2": a and a.df2, "p": a and a.p,
                         "ng2": a and a.ng2, "p_gg": a and a.p_gg, "epsilon": a and a.epsilon,
                         "mauchly_w": a and a.mauchly_w, "mauchly_p": a and a.mauchly_p,
                         "significant": t.significant, "note": t.note})
        return pd.DataFrame(rows)

    def descriptives_table(self) -> pd.DataFrame:
        return pd.DataFrame([{"family": t.family, "measure": t.measure, "timing": t.timing,
                              **asdict(d)} for t in self.tests for d in t.descriptives])

    def posthoc_table(self) -> pd.DataFrame:
        columns = ["family", "measure", "timing", *Pairwise.__dataclass_fields__]
        return pd.DataFrame([{"family": t.family, "measure": t.measure, "timing": t.timing,
                              **asdict(c)} for t in self.tests for c in t.posthoc],
                            columns=columns)


def format_p(p: float) -> str:
    return "p < 0.001" if p < 0.001 else f"p = {p:.3f}"


def analyze(scores: pd.DataFrame, conditions: Sequence[str] | None = None,
            formats: Sequence[str] | None = None, source: str = "") -> Analysis:
    """Every test of the paper's analysis on a score table (``measures.SCORE_COLUMNS``).

    Parameters
    ----------
    scores : DataFrame
        One row per participant and measure (and condition or format, and timing): the
        ``scores`` export, or ``score_answers`` of the long export.
    conditions, formats : sequence of str, optional
        The order to report levels in (default: order of first appearance).
    """
    scores = scores.copy()
    scores["value"] = pd.to_numeric(scores["value"]).astype(float)
    if pd.api.types.is_integer_dtype(scores["participant"]):
        scores["participant"] = scores["participant"].astype("int64")  # not pandas' Int64
    for column in ("condition", "format", "timing", "phase"):
        scores[column] = scores[column].astype(object).where(scores[column].notna(), None)
    by_condition = scores["condition"].notna()
    by_format = ~by_condition & (scores["phase"] == "training") & scores["format"].notna()
    tests = []
    for family, factor, mask, order in (("conditions", "condition", by_condition, conditions),
                                        ("formats", "format", by_format, formats),
                                        ("descriptive", None, ~by_condition & ~by_format, None)):
        part = scores[mask]
        groups = part.groupby(["measure", part["timing"].fillna("")], sort=False)
        for (measure, timing), rows in groups:
            tests.append(_test(family, factor, measure, timing or None, rows, order))
    timings: dict[tuple[str, str], set] = {}
    for t in tests:
        timings.setdefault((t.family, t.measure), set()).add(t.timing)
    for t in tests:
        t.timing_shown = len(timings[(t.family, t.measure)]) > 1
    tests.sort(key=_report_order)
    return Analysis(tests, int(scores["participant"].nunique()), source)


def _report_order(t: Test) -> tuple:
    family = ("conditions", "formats", "descriptive").index(t.family)
    rank = MEASURE_ORDER.index(t.measure) if t.measure in MEASURE_ORDER else len(MEASURE_ORDER)
    return family, rank, t.measure, _TIMING_ORDER.get(t.timing, 1)


def _test(family: str, factor: str | None, measure: str, timing: str | None,
          rows: pd.DataFrame, order: Sequence[str] | None) -> Test:
    if factor is None:
        values = rows.groupby("participant")["value"].mean()
        return Test(family, None, measure, timing, [], len(values),
                    [_describe(None, values)], note="one score per participant; descriptive only")
    present = list(dict.fromkeys(rows[factor]))
    levels = [lv for lv in order if lv in present] if order else []
    levels += [lv for lv in present if lv not in levels]
    table = rows.pivot_table(index="participant", columns=factor, values="value",
                             aggfunc="mean")[levels]
    complete = table.dropna()
    excluded = sorted(int(p) for p in table.index.difference(complete.index))
    descriptives = [_describe(lv, complete[lv]) for lv in levels]
    test = Test(family, factor, measure, timing, levels, len(complete), descriptives,
                excluded=excluded)
    if len(levels) < 2:
        test.note = "a single level; descriptive only"
    elif len(complete) < 2:
        test.note = "fewer than two participants with complete data"
    else:
        long = complete.reset_index().melt(id_vars="participant", var_name="level",
                                           value_name="value")
        test.anova = rm_anova(long)
        if test.anova is None:
            test.note = "no variance within participants; F is undefined"
        elif test.anova.p < ALPHA:
            test.posthoc = tukey_rm(complete, test.anova)
    return test


def _describe(level: str | None, values: pd.Series) -> Descriptive:
    n = int(values.count())
    sd = float(values.std(ddof=1)) if n > 1 else math.nan
    return Descriptive(level, n, float(values.mean()) if n else math.nan, sd,
                       sd / math.sqrt(n) if n > 1 else math.nan)


def rm_anova(long: pd.DataFrame) -> Anova | None:
    """One-way rANOVA of ``value`` by ``level`` within ``participant`` (complete, balanced data).

    None when there is no variance within participants (the error sum of squares is zero).
    """
    n, k = long["participant"].nunique(), long["level"].nunique()
    if n < k:
        # The contrasts' covariance is singular: Mauchly's test and epsilon are undefined
        # (pingouin computes them anyway and fails or returns W = 0); the F test is not.
        return _anova_without_sphericity(long)
    with warnings.catch_warnings():
        # pingouin 0.5-0.7 uses pandas idioms that pandas 3 deprecates; the results are exact.
        warnings.simplefilter("ignore", DeprecationWarning)
        warnings.simplefilter("ignore", FutureWarning)
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            table = pg.rm_anova(data=long, dv="value", within="level", subject="participant",
                                detailed=True, correction=True)
        except (ZeroDivisionError, np.linalg.LinAlgError):
            # pingouin always runs Mauchly's test, which fails with very few participants
            # for the number of levels; the F test itself is still defined.
            return _anova_without_sphericity(long)
    table.columns = [str(c).replace("-", "_") for c in table.columns]
    effect, error = table.iloc[0], table.iloc[1]
    if not error["SS"] > 1e-12 * max(1.0, float(effect["SS"])):
        return None
    return Anova(F=float(effect["F"]), df1=int(effect["DF"]), df2=int(error["DF"]),
                 p=float(effect["p_unc"]), ng2=float(effect["ng2"]),
                 p_gg=_get(effect, "p_GG_corr"), epsilon=_get(effect, "eps"),
                 sphericity=None if pd.isna(effect.get("sphericity")) else
                 bool(effect["sphericity"]),
                 mauchly_w=_get(effect, "W_spher"), mauchly_p=_get(effect, "p_spher"),
                 ss_effect=float(effect["SS"]), ss_error=float(error["SS"]),
                 ms_error=float(error["MS"]))


def _anova_without_sphericity(long: pd.DataFrame) -> Anova | None:
    """F, df and p from statsmodels' AnovaRM; eta2_G = SS_effect / SS_total, which is its
    definition for a design whose only factor is manipulated within participants (Bakeman
    2005; what pingouin reports for such a design)."""
    from statsmodels.stats.anova import AnovaRM

    values = long["value"].to_numpy(dtype=float)
    total = float(((values - values.mean()) ** 2).sum())
    levels = long.groupby("level")["value"]
    ss_effect = float((levels.count() * (levels.mean() - values.mean()) ** 2).sum())
    subjects = long.groupby("participant")["value"]
    ss_subject = float((subjects.count() * (subjects.mean() - values.mean()) ** 2).sum())
    ss_error = total - ss_effect - ss_subject
    if not ss_error > 1e-12 * max(1.0, ss_effect):
        return None
    row = AnovaRM(long, "value", "participant", within=["level"]).fit().anova_table.iloc[0]
    df2 = int(row["Den DF"])
    return Anova(F=float(row["F Value"]), df1=int(row["Num DF"]), df2=df2, p=float(row["Pr > F"]),
                 ng2=ss_effect / total, ss_effect=ss_effect, ss_error=ss_error,
                 ms_error=ss_error / df2)


def tukey_rm(complete: pd.DataFrame, anova: Anova) -> list[Pairwise]:
    """Tukey HSD between every pair of levels (columns of ``complete``) on the rANOVA's error."""
    levels = list(complete.columns)
    n, k = len(complete), len(levels)
    se = math.sqrt(2.0 * anova.ms_error / n)
    out = []
    for i in range(k):
        for j in range(i + 1, k):
            a, b = levels[i], levels[j]
            mean_a, mean_b = float(complete[a].mean()), float(complete[b].mean())
            t = (mean_a - mean_b) / se
            p = float(studentized_range.sf(math.sqrt(2.0) * abs(t), k, anova.df2))
            out.append(Pairwise(str(a), str(b), mean_a, mean_b, mean_a - mean_b, se, t,
                                min(max(p, 0.0), 1.0)))
    return out


def _get(row: pd.Series, name: str) -> float | None:
    value = row.get(name)
    return None if value is None or pd.isna(value) else float(value)


def _finite(value: Any) -> Any:
    """NaN and infinities as None, so the result is valid JSON."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value
