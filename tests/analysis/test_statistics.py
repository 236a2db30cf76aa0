"""The analysis reproduces the paper's tests; its numbers agree with statsmodels' AnovaRM."""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.stats import studentized_range
from statsmodels.stats.anova import AnovaRM

from app.analysis.measures import score_answers
from app.analysis.omnibus import rm_anova
from app.analysis.pipeline import analyze_csv
from app.analysis.posthoc import tukey_rm
from app.analysis.statistics import analyze
from app.cli import main
from app.study.protocol import load_protocol
from tests.analysis.conftest import PROTOCOL

PROTOCOL_ = load_protocol(PROTOCOL)


def _anovarm(frame: pd.DataFrame, within: str) -> tuple[float, float, float, float]:
    """F, df1, df2, p of statsmodels' AnovaRM on complete cases (it refuses unbalanced data);
    several rows per participant and level (a measure's items) are averaged."""
    n_levels = frame[within].nunique()
    counts = frame.groupby("participant")[within].nunique()
    frame = frame[frame["participant"].isin(counts[counts == n_levels].index)]
    row = AnovaRM(frame, "value", "participant", within=[within],
                  aggregate_func="mean").fit().anova_table.iloc[0]
    return row["F Value"], row["Num DF"], row["Den DF"], row["Pr > F"]


@pytest.mark.parametrize(("measure", "timing"), [("nasa_tlx", None), ("rosas_competence", None),
                                                 ("rosas_warmth", None),
                                                 ("rosas_discomfort", None), ("trust", "after"),
                                                 ("alignment_formats", None)])
def test_the_long_csv_gives_anovarms_f_and_p_across_conditions(export_dir, measure, timing):
    long = pd.read_csv(export_dir / "questionnaires.csv")
    analysis, _ = analyze_csv(export_dir / "questionnaires.csv")
    rows = long[(long["measure"] == measure) & (long["phase"] == "condition")]
    if timing:
        rows = rows[rows["timing"] == timing]
    F, df1, df2, p = _anovarm(rows, "condition")
    test = analysis.get(measure, "conditions", timing if measure == "trust" else
                        rows["timing"].dropna().iloc[0])
    assert test.anova is not None
    assert (test.anova.F, test.anova.p) == (pytest.approx(F, rel=1e-9),
                                            pytest.approx(p, rel=1e-9))
    assert (test.anova.df1, test.anova.df2) == (df1, df2) == (3, 3 * (test.n - 1))
    assert test.n == 4 and test.levels == list(PROTOCOL_.condition_names)


def test_the_long_csv_gives_anovarms_f_and_p_across_formats(export_dir):
    long = pd.read_csv(export_dir / "questionnaires.csv")
    analysis, _ = analyze_csv(export_dir / "questionnaires.csv")
    rows = long[(long["measure"] == "nasa_tlx") & (long["phase"] == "training")]
    F, df1, df2, p = _anovarm(rows, "format")
    test = analysis.get("nasa_tlx", "formats")
    assert test.n == 5  # every participant finished training
    assert (test.anova.F, test.anova.p) == (pytest.approx(F, rel=1e-9), pytest.approx(p, rel=1e-9))
    assert (test.anova.df1, test.anova.df2) == (df1, df2)
    assert test.levels == list(PROTOCOL_.formats)


def test_the_h1_measure_is_tested_from_the_condition_results(export_dir):
    results = pd.read_csv(export_dir / "condition_results.csv")
    analysis, _ = analyze_csv(export_dir / "questionnaires.csv")
    test = analysis.get("nse_penalty", "conditions")
    F, _, _, p = _anovarm(results.rename(columns={"nse_penalty": "value"}), "condition")
    if test.anova is None:  # every learned policy equally good: no variance to test
        assert math.isnan(F) or "variance" in test.note
    else:
        assert (test.anova.F, test.anova.p) == (pytest.approx(F, rel=1e-9),
                                                pytest.approx(p, rel=1e-9))
    for d in test.descriptives:
        values = results[(results["condition"] == d.level)
                         & results["participant"].isin(test_participants(results))]
        assert d.mean == pytest.approx(values["nse_penalty"].mean())
        assert d.se == pytest.approx(values["nse_penalty"].std(ddof=1) / math.sqrt(d.n))


def test_participants(results: pd.DataFrame) -> set[int]:
    counts = results.groupby("participant")["condition"].nunique()
    return set(counts[counts == counts.max()].index)


test_participants.__test__ = False  # a helper, not a test


@pytest.fixture(scope="module")
def study_report(simulated_study, tmp_path_factory) -> tuple[Path, str]:
    """``afs-study analyze --study`` of the simulated study, run once: its folder and what it
    printed (read only)."""
    out = tmp_path_factory.mktemp("study-report") / "report"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["analyze", "--study", str(simulated_study.study_id), "--out", str(out),
                     "--database-url", simulated_study.database_url]) == 0
    return out, printed.getvalue()


def test_the_database_and_the_csv_give_the_same_analysis(study_report, export_dir, tmp_path):
    assert main(["analyze", "--long-csv", str(export_dir / "questionnaires.csv"),
                 "--out", str(tmp_path / "csv")]) == 0
    from_db = json.loads((study_report[0] / "analysis.json").read_text())
    from_csv = json.loads((tmp_path / "csv" / "analysis.json").read_text())
    strip = [{k: t[k] for k in ("key", "levels", "n", "anova", "posthoc", "descriptives")}
             for t in from_db["tests"]]
    assert strip == [{k: t[k] for k in ("key", "levels", "n", "anova", "posthoc",
                                        "descriptives")} for t in from_csv["tests"]]
    scores = pd.read_csv(export_dir / "scores.csv")
    assert main(["analyze", "--long-csv", str(export_dir / "scores.csv"),
                 "--out", str(tmp_path / "scores")]) == 0
    from_scores = json.loads((tmp_path / "scores" / "analysis.json").read_text())
    assert [t["anova"] for t in from_scores["tests"]] == [t["anova"] for t in from_db["tests"]]
    assert len(scores) > 0


def test_the_report_has_every_test_and_a_box_plot_each(study_report):
    out, printed = study_report
    assert "NASA-TLX workload" in printed and "F(3, 9)" in printed
    analysis = json.loads((out / "analysis.json").read_text())
    markdown = (out / "report.md").read_text()
    html = (out / "report.html").read_text()
    for test in analysis["tests"]:
        assert test["apa"] in markdown
        if test["n"]:
            png = out / "figures" / f"{test['key']}.png"
            assert png.read_bytes().startswith(b"\x89PNG")
            assert f"figures/{test['key']}.png" in markdown
    assert html.count("data:image/png;base64,") == len(list((out / "figures").glob("*.png")))
    for name in ("anova.csv", "descriptives.csv", "posthoc.csv"):
        pd.read_csv(out / name)
    families = {t["family"] for t in analysis["tests"]}
    assert {"conditions", "formats", "descriptive"} <= families


def test_rm_anova_and_tukey_on_a_hand_computed_example():
    # 4 participants x 3 conditions: grand mean 5, condition means 3, 5, 7, participant means
    # 4, 5, 5, 6, and residuals +-1 in eight cells. SS_condition = 4 * (4 + 0 + 4) = 32,
    # SS_participant = 3 * (1 + 0 + 0 + 1) = 6, SS_error = 8 on (4 - 1)(3 - 1) = 6 df, so
    # MS_error = 4/3, F = (32 / 2) / (4 / 3) = 12 and eta2_G = 32 / (32 + 6 + 8).
    table = pd.DataFrame({"a": [3, 2, 3, 4], "b": [3, 6, 6, 5], "c": [6, 7, 6, 9]},
                         index=pd.Index([1, 2, 3, 4], name="participant"))
    assert ((table - 5) ** 2).to_numpy().sum() == 32 + 6 + 8
    long = table.reset_index().melt(id_vars="participant", var_name="level", value_name="value")
    anova = rm_anova(long)
    assert abs(anova.F - 12.0) < 1e-9
    assert (anova.df1, anova.df2) == (2, 6)
    assert anova.ng2 == pytest.approx(32 / 46)
    assert anova.ms_error == pytest.approx(4 / 3)
    pairs = {(c.a, c.b): c for c in tukey_rm(table, anova)}
    # a vs c: difference -4, SE = sqrt(2 MS_error / n) = sqrt(2/3); the studentized range is
    # q = 4 / sqrt(MS_error / n) = 4 sqrt(3) with k = 3 means and 6 df.
    ac = pairs[("a", "c")]
    assert ac.diff == pytest.approx(-4.0)
    assert ac.se == pytest.approx(math.sqrt(2 / 3))
    assert ac.p == pytest.approx(studentized_range.sf(4 * math.sqrt(3), 3, 6))
    assert pairs[("a", "b")].p > ac.p
    assert ac.p < 0.01 < pairs[("a", "b")].p


def test_post_hoc_tests_only_when_the_effect_is_significant():
    rng = np.random.default_rng(1)
    rows = []
    for p in range(12):
        base = rng.normal(4, 1)
        for c, shift in (("ri", 0.0), ("afs", 1.5), ("afs_random_states", 0.1)):
            rows.append({"participant": p, "phase": "condition", "condition": c,
                         "order_position": 0, "format": None, "timing": None,
                         "instrument": "nasa_tlx", "measure": "nasa_tlx",
                         "value": base + shift + rng.normal(0, 0.3)})
            rows.append({**rows[-1], "measure": "rosas_warmth", "value": rng.normal(5, 1)})
    analysis = analyze(pd.DataFrame(rows), conditions=["ri", "afs_random_states", "afs"])
    tlx, warmth = analysis.get("nasa_tlx"), analysis.get("rosas_warmth")
    assert tlx.significant and len(tlx.posthoc) == 3
    assert tlx.levels == ["ri", "afs_random_states", "afs"]
    assert {(c.a, c.b) for c in tlx.posthoc if c.p < 0.05} >= {("ri", "afs"),
                                                                      ("afs_random_states",
                                                                       "afs")}
    assert not warmth.significant and warmth.posthoc == []
    assert tlx.apa().startswith("F(2, 22) = ") and "η²G" in tlx.apa()


def test_weighted_tlx_uses_the_pairwise_comparisons():
    items = {"mental": 7, "physical": 1, "temporal": 1, "performance": 1, "effort": 1,
             "frustration": 1}
    rows = [{"participant": 1, "label": None, "phase": "condition", "condition": "afs",
             "order_position": 0, "format": None, "timing": "after", "step_id": 5,
             "instrument": "nasa_tlx", "item": k, "value": v} for k, v in items.items()]
    from app.study.questionnaires import TLX_PAIRS

    # mental wins all five of its comparisons; the others split the rest
    rows += [{**rows[0], "step_id": 6, "instrument": "nasa_tlx_weights", "item": f"{a}_vs_{b}",
              "value": 0 if a == "mental" else 1} for a, b in TLX_PAIRS]
    scores = score_answers(pd.DataFrame(rows))
    weighted = scores[scores["measure"] == "nasa_tlx_weighted"]["value"].item()
    assert weighted == pytest.approx((5 * 7 + 10 * 1) / 15)
    # the raw score is exported beside it, under the measure the long table's items carry
    assert scores[scores["measure"] == "nasa_tlx"]["value"].item() == pytest.approx(2.0)


def test_with_fewer_participants_than_levels_the_f_test_still_runs():
    # 2 participants x 6 formats: Mauchly's test is undefined (pingouin cannot run it), the
    # rANOVA is not; the fallback must agree with pingouin where both work.
    rng = np.random.default_rng(3)
    small = pd.DataFrame([{"participant": p, "level": f"f{j}", "value": rng.normal(j, 1)}
                          for p in range(2) for j in range(6)])
    anova = rm_anova(small)
    F, _, _, p = _anovarm(small.rename(columns={"level": "format"}), "format")
    assert (anova.F, anova.p) == (pytest.approx(F), pytest.approx(p))
    assert anova.p_gg is None and (anova.df1, anova.df2) == (5, 5)
    from app.analysis.omnibus import _anova_without_sphericity

    larger = pd.DataFrame([{"participant": p, "level": f"f{j}", "value": rng.normal(j, 1)}
                           for p in range(9) for j in range(4)])
    full, fallback = rm_anova(larger), _anova_without_sphericity(larger)
    assert fallback.ng2 == pytest.approx(full.ng2)
    assert (fallback.F, fallback.p) == (pytest.approx(full.F), pytest.approx(full.p))
