"""The paper's statistical analysis of a study's scores (paper, "Analysis").

For every measure, across the learning conditions (and, for the training ratings, across the
feedback formats):

- the mean, SD, SE = SD / sqrt(n) and the 95% t interval of the mean per level;
- a one-way repeated-measures ANOVA with F, degrees of freedom, p and the generalised eta
  squared (:mod:`omnibus`): the uncorrected p as the paper reports it, Mauchly's test, and the
  Greenhouse-Geisser correction, which decides significance when Mauchly's test rejects
  sphericity;
- when the effect is significant, the pairwise comparisons (:mod:`posthoc`): Tukey on the
  rANOVA's error term (default, as the paper) or Holm-corrected paired t tests, each with its
  df, the 95% interval of the difference and Cohen's d_z with its 95% interval
  (:mod:`effect_sizes`). Tukey's pooled error assumes sphericity, so when Mauchly's test rejects
  it the comparisons are Holm-corrected paired t tests whatever was chosen, and the test says so;
- across conditions, an order-effect test: the same rANOVA with the position in the
  participant's condition order (``order_position``) as the factor, on the same participants.

Participants enter a test only with a score at every level of it (complete cases, as
``AnovaRM`` and ``ez`` require); several scores of one participant at one level are averaged
(``aggregate_func="mean"``). Withdrawn and test participants are left out unless included
(:mod:`inclusion`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from app.analysis.effect_sizes import mean_ci
from app.analysis.inclusion import Inclusion, filter_frame
from app.analysis.measure_names import MEASURES, infer_tlx_scale, measure_scale
from app.analysis.omnibus import ALPHA, Anova, rm_anova
from app.analysis.posthoc import DEFAULT_POSTHOC, HOLM, POSTHOC_METHODS, Pairwise
from app.analysis.posthoc import pairwise_comparisons as _pairwise

__all__ = ["ALPHA", "Analysis", "Anova", "Descriptive", "Pairwise", "Test", "analyze",
           "apa_anova", "format_p"]

#: The order measures are reported in (others follow alphabetically).
MEASURE_ORDER = ("nse_penalty", "mild_nse", "severe_nse", "task_cost", "nasa_tlx",
                 "nasa_tlx_weighted", "rosas_competence", "rosas_warmth", "rosas_discomfort",
                 "trust", "trust_change", "alignment_critical_states", "alignment_formats",
                 "psi_rating", "effort", "closing_speed", "closing_safety",
                 "closing_multi_vs_single")
_TIMING_ORDER = {"before": 0, None: 1, "after": 2}

MEASURE_TITLES = {
    "nse_penalty": "NSE penalty (H1)", "mild_nse": "Mild NSEs", "severe_nse": "Severe NSEs",
    "task_cost": "Task cost", "nasa_tlx": "NASA-TLX workload",
    "nasa_tlx_weighted": "NASA-TLX workload (weighted)",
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
class Descriptive:
    level: str | None
    n: int
    mean: float
    sd: float
    se: float
    ci_low: float  # 95% t interval of the mean
    ci_high: float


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
    posthoc_method: str | None = None  # the method the comparisons used
    participants: list[int] = field(default_factory=list)  # who entered the test
    excluded: list[int] = field(default_factory=list)  # participants with incomplete data
    note: str = ""
    posthoc_note: str = ""
    order: Anova | None = None  # the order-effect test (conditions only)
    # by position; levels are order_position values (0 = first), as in the exports
    order_descriptives: list[Descriptive] = field(default_factory=list)
    order_note: str = ""
    scale: str = ""  # the measure's scale, for axis labels
    timing_shown: bool = True  # False when the measure is asked at one timing only

    @property
    def key(self) -> str:
        return f"{self.family}_{self.measure}" + (f"_{self.timing}" if self.timing else "")

    @property
    def name(self) -> str:
        """The measure's name, without the timing."""
        return MEASURE_TITLES.get(self.measure, self.measure.replace("_", " "))

    @property
    def title(self) -> str:
        return self.name + (f" ({self.timing})" if self.timing and self.timing_shown else "")

    @property
    def axis_label(self) -> str:
        return f"{self.name} ({self.scale})" if self.scale else self.name

    @property
    def description(self) -> str:
        return MEASURES.get(self.measure, "")

    @property
    def significant(self) -> bool:
        return self.anova is not None and self.anova.significant

    def apa(self) -> str:
        """The result as the paper writes it: F(3, 87) = 3.73, p = 0.014, eta2_G = 0.030."""
        return apa_anova(self.anova) if self.anova is not None else (self.note or "no test")

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        for name, anova in (("anova", self.anova), ("order", self.order)):
            if anova is not None:
                out[name].update(p_decision=anova.p_decision, df1_gg=anova.df1_gg,
                                 df2_gg=anova.df2_gg, significant=anova.significant,
                                 apa=apa_anova(anova))
        out.update(key=self.key, title=self.title, description=self.description,
                   significant=self.significant, apa=self.apa())
        return _finite(out)


@dataclass
class Analysis:
    tests: list[Test]
    n_participants: int
    source: str = ""
    posthoc: str = DEFAULT_POSTHOC  # the method asked for (a test may have had to use Holm)
    inclusion: Inclusion = field(default_factory=Inclusion)
    left_out: dict[str, list[int]] = field(default_factory=dict)  # reason -> participants
    notes: list[str] = field(default_factory=list)
    #: The participants table (``participants_table.describe_participants``) and where the
    #: data came from (``participants_table.provenance``), when the analysis has them.
    participants: dict[str, Any] | None = None
    provenance: dict[str, Any] | None = None

    def family(self, name: str) -> list[Test]:
        return [t for t in self.tests if t.family == name]

    def get(self, measure: str, family: str = "conditions", timing: str | None = None) -> Test:
        for t in self.tests:
            if (t.family, t.measure, t.timing) == (family, measure, timing):
                return t
        raise KeyError(f"no test of {measure!r} ({family}, timing {timing!r})")

    def to_dict(self) -> dict[str, Any]:
        return {"source": self.source, "n_participants": self.n_participants, "alpha": ALPHA,
                "posthoc": self.posthoc, "include_withdrawn": self.inclusion.include_withdrawn,
                "include_test": self.inclusion.include_test, "left_out": self.left_out,
                "notes": self.notes, "participants": self.participants,
                "provenance": self.provenance, "tests": [t.to_dict() for t in self.tests]}


def format_p(p: float) -> str:
    return "p < 0.001" if p < 0.001 else f"p = {p:.3f}"


def apa_anova(a: Anova) -> str:
    """The rANOVA as the paper writes it: F(3, 87) = 3.73, p = 0.014, eta2_G = 0.030.

    When the Greenhouse-Geisser correction decided significance, its df (epsilon x df) and p
    replace the uncorrected ones and epsilon follows.
    """
    if a.corrected:
        return (f"F({a.df1_gg:.2f}, {a.df2_gg:.2f}) = {a.F:.2f}, {format_p(a.p_gg)}, "
                f"η²G = {a.ng2:.3f} (Greenhouse-Geisser, ε = {a.epsilon:.2f})")
    return f"F({a.df1}, {a.df2}) = {a.F:.2f}, {format_p(a.p)}, η²G = {a.ng2:.3f}"


def analyze(scores: pd.DataFrame, conditions: Sequence[str] | None = None,
            formats: Sequence[str] | None = None, source: str = "",
            posthoc: str = DEFAULT_POSTHOC, include_withdrawn: bool = False,
            include_test: bool = False, tlx_scale: int | None = None,
            left_out: Mapping[str, Sequence[int]] | None = None) -> Analysis:
    """Every test of the paper's analysis on a score table (``measures.SCORE_COLUMNS``).

    Parameters
    ----------
    scores : DataFrame
        One row per participant and measure (and condition or format, and timing): the
        ``scores`` export, or ``score_answers`` of the long export.
    conditions, formats : sequence of str, optional
        The order to report levels in (default: order of first appearance).
    source : str
        Where the scores come from, for the report.
    posthoc : {"tukey", "holm"}
        The pairwise comparisons after a significant effect (default Tukey, as the paper).
    include_withdrawn, include_test : bool
        Keep rows of withdrawn / test participants (``status``, ``is_test`` columns); both
        are left out by default.
    tlx_scale : {7, 100}, optional
        The protocol's TLX scale, for axis labels (inferred from the scores when omitted).
    left_out : mapping, optional
        Participants already left out upstream (an export), by reason; reported with those
        this function leaves out.

    Returns
    -------
    Analysis
    """
    if posthoc not in POSTHOC_METHODS:
        raise ValueError(f"unknown post hoc method {posthoc!r}; expected one of "
                         f"{list(POSTHOC_METHODS)}")
    inclusion = Inclusion(include_withdrawn=include_withdrawn, include_test=include_test)
    scores, dropped, notes = filter_frame(scores, inclusion)
    scores = scores.copy()
    scores["value"] = pd.to_numeric(scores["value"]).astype(float)
    if pd.api.types.is_integer_dtype(scores["participant"]):
        scores["participant"] = scores["participant"].astype("int64")  # not pandas' Int64
    for column in ("condition", "format", "timing", "phase"):
        scores[column] = scores[column].astype(object).where(scores[column].notna(), None)
    if tlx_scale is None:
        tlx_scale = infer_tlx_scale(scores.loc[scores["measure"] == "nasa_tlx", "value"])
    by_condition = scores["condition"].notna()
    by_format = ~by_condition & (scores["phase"] == "training") & scores["format"].notna()
    tests = []
    for family, factor, mask, order in (("conditions", "condition", by_condition, conditions),
                                        ("formats", "format", by_format, formats),
                                        ("descriptive", None, ~by_condition & ~by_format, None)):
        part = scores[mask]
        groups = part.groupby(["measure", part["timing"].fillna("")], sort=False)
        for (measure, timing), rows in groups:
            test = _test(family, factor, measure, timing or None, rows, order, posthoc)
            test.scale = measure_scale(measure, tlx_scale)
            tests.append(test)
    timings: dict[tuple[str, str], set] = {}
    for t in tests:
        timings.setdefault((t.family, t.measure), set()).add(t.timing)
    for t in tests:
        t.timing_shown = len(timings[(t.family, t.measure)]) > 1
    tests.sort(key=_report_order)
    merged = {reason: sorted(set(dropped.get(reason, [])) | set((left_out or {}).get(reason, [])))
              for reason in ("withdrawn", "test")}
    return Analysis(tests, int(scores["participant"].nunique()), source, posthoc, inclusion,
                    {k: v for k, v in merged.items() if v}, notes)


def _report_order(t: Test) -> tuple:
    family = ("conditions", "formats", "descriptive").index(t.family)
    rank = MEASURE_ORDER.index(t.measure) if t.measure in MEASURE_ORDER else len(MEASURE_ORDER)
    return family, rank, t.measure, _TIMING_ORDER.get(t.timing, 1)


def _test(family: str, factor: str | None, measure: str, timing: str | None,
          rows: pd.DataFrame, order: Sequence[str] | None, posthoc: str) -> Test:
    if factor is None:
        values = rows.groupby("participant")["value"].mean()
        return Test(family, None, measure, timing, [], len(values),
                    [_describe(None, values)], participants=[int(p) for p in values.index],
                    note="one score per participant; descriptive only")
    present = list(dict.fromkeys(rows[factor]))
    levels = [lv for lv in order if lv in present] if order else []
    levels += [lv for lv in present if lv not in levels]
    table = _cells(rows, factor)
    complete = table.reindex(columns=levels).dropna()
    excluded = sorted(int(p) for p in table.index.difference(complete.index))
    test = Test(family, factor, measure, timing, levels, len(complete),
                [_describe(lv, complete[lv]) for lv in levels],
                participants=[int(p) for p in complete.index], excluded=excluded)
    if len(levels) < 2:
        test.note = "a single level; descriptive only"
        return test
    if len(complete) < 2:
        test.note = "fewer than two participants with complete data"
        return test
    test.anova = rm_anova(_long(complete))
    if test.anova is None:
        test.note = "no variance within participants; F is undefined"
    elif test.anova.sphericity is None and len(levels) > 2:
        test.note = ("Mauchly's test could not be computed (too few participants for the "
                     "number of levels); sphericity was not tested and p is uncorrected")
    if test.anova is not None and test.anova.significant:
        test.posthoc_method = posthoc
        if posthoc != HOLM and test.anova.corrected:
            test.posthoc_method = HOLM
            test.posthoc_note = ("Mauchly's test rejected sphericity, which Tukey's pooled error "
                                 "term assumes: the comparisons are Holm-corrected paired t "
                                 "tests instead")
        test.posthoc = _pairwise(complete, test.anova, test.posthoc_method)
    if family == "conditions":
        _order_effect(test, rows, complete)
    return test


def _cells(rows: pd.DataFrame, column: str) -> pd.DataFrame:
    """Participants x values of ``column``: the mean score of each cell."""
    return rows.pivot_table(index="participant", columns=column, values="value",
                            aggfunc="mean")


def _long(complete: pd.DataFrame) -> pd.DataFrame:
    return complete.reset_index().melt(id_vars="participant", var_name="level",
                                       value_name="value")


def _order_effect(test: Test, rows: pd.DataFrame, complete: pd.DataFrame) -> None:
    """The rANOVA by position in the condition order, on the test's participants."""
    if "order_position" not in rows:
        test.order_note = "no order_position in the data; no order effect test"
        return
    used = rows[rows["participant"].isin(complete.index) & rows["order_position"].notna()]
    positions = sorted({int(p) for p in used["order_position"]})
    if len(positions) < 2:
        test.order_note = "a single position in the condition order; no order effect test"
        return
    used = used.assign(order_position=used["order_position"].astype(int))
    by_position = _cells(used, "order_position").reindex(columns=positions).dropna()
    if len(by_position) < len(complete):
        test.order_note = (f"{len(complete) - len(by_position)} participant(s) without a score "
                           "at every position left out of the order effect test")
    test.order_descriptives = [_describe(str(p), by_position[p]) for p in positions]
    if len(by_position) < 2:
        test.order_note = "fewer than two participants with a score at every position"
        return
    test.order = rm_anova(_long(by_position))
    if test.order is None:
        test.order_note = "no variance within participants across positions"


def _describe(level: str | None, values: pd.Series) -> Descriptive:
    n = int(values.count())
    sd = float(values.std(ddof=1)) if n > 1 else math.nan
    low, high = mean_ci(values.dropna().to_numpy(dtype=float))
    return Descriptive(level, n, float(values.mean()) if n else math.nan, sd,
                       sd / math.sqrt(n) if n > 1 else math.nan, low, high)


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
