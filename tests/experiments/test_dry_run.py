"""``afs-study dry-run``: simulated participants through a protocol's step machine."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from app.afs.preferences import draw_preferences
from app.analysis.exports import EXPORT_NAMES
from app.cli import main
from app.experiments.planner import PlannedParticipant, _walk, dry_run
from app.study.context import SessionContext
from app.study.protocol import load_protocol


@pytest.fixture(scope="module")
def pilot_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("dry") / "pilot"
    assert main(["dry-run", "--protocol", "vase_pilot", "--participants", "3", "--out",
                 str(out)]) == 0
    return out


def test_the_dry_run_writes_one_row_per_participant_and_condition_and_the_power(pilot_run):
    protocol = load_protocol("vase_pilot")
    results = pd.read_csv(pilot_run / "simulated_participants.csv")
    assert len(results) == 3 * len(protocol.conditions)
    assert set(results["condition"]) == set(protocol.condition_names)
    assert results.groupby("participant")["condition"].nunique().eq(
        len(protocol.conditions)).all()
    # counterbalanced: the first three participants start with three different conditions
    assert results[results["position"] == 0]["condition"].nunique() == 3
    assert ((results["effort"] >= 0) & (results["answered"] <= results["queries"])).all()
    power = json.loads((pilot_run / "power.json").read_text())
    assert set(power["measures"]) == {"mean_penalty", "nse_occurrences", "mean_severe"}
    for estimate in power["measures"].values():
        if estimate is not None:
            assert 0 <= estimate["partial_eta2"] <= 1 and estimate["n"] == 3
    assert "participants for 80%" in (pilot_run / "power.md").read_text()


def test_the_dry_run_writes_the_exports_and_the_report_of_a_real_study(pilot_run):
    exports, report = pilot_run / "exports", pilot_run / "report"
    names = {f"{n}.csv" for n in EXPORT_NAMES} | {"codebook.md", "provenance.json"}
    assert {p.name for p in exports.iterdir()} == names
    # the same files the experimenter's export and report give for the study in study.db
    url = f"sqlite:///{pilot_run / 'study.db'}"
    again = pilot_run.parent / "again"
    assert main(["export", "--study", "1", "--database-url", url, "--out", str(again)]) == 0
    for name in names - {"codebook.md", "provenance.json"}:  # those two carry the export time
        assert (again / name).read_text() == (exports / name).read_text(), name
    participants = pd.read_csv(exports / "participants.csv")
    assert len(participants) == 3 and participants["outcome"].eq("completed").all()
    results = pd.read_csv(exports / "condition_results.csv")
    simulated = pd.read_csv(pilot_run / "simulated_participants.csv")
    merged = results.merge(simulated, on=["participant", "condition"])
    assert len(merged) == len(simulated)
    np.testing.assert_allclose(merged["nse_penalty"], merged["mean_penalty"])
    assert json.loads((exports / "provenance.json").read_text())["protocol"] == "vase_pilot"
    for name in ("report.md", "report.html", "analysis.json", "anova.csv",
                 "descriptives.csv", "posthoc.csv"):
        assert (report / name).is_file(), name
    analysis = json.loads((report / "analysis.json").read_text())
    assert analysis["n_participants"] == 3
    assert "NSE penalty" in (report / "report.md").read_text()
    assert any((report / "figures").glob("*.png"))


def test_the_same_seed_gives_the_same_study_and_another_seed_another() -> None:
    protocol = load_protocol("vase_pilot")
    a, b = dry_run(protocol, 2, seed=1), dry_run(protocol, 2, seed=1)
    pd.testing.assert_frame_equal(a.results, b.results)
    c = dry_run(protocol, 2, seed=2)
    assert not a.results[["psi_approval", "cost_approval"]].equals(
        c.results[["psi_approval", "cost_approval"]])


def test_a_participant_reports_their_own_psi_and_skips_as_often_as_psi_says() -> None:
    protocol = load_protocol("kinova_delivery")  # self-reported psi and C
    ctx = SessionContext(protocol, protocol.domain.load())
    prefs = draw_preferences(5, tuple(protocol.formats))
    state, steps, _ = _walk(ctx, list(protocol.condition_names), 5,
                            PlannedParticipant(protocol, prefs, 5))
    assert steps > 0
    reported = state["preferences"]["psi"]
    for f in protocol.formats:  # the item's scale has steps of 10%
        assert abs(reported[f] - prefs.psi[f]) <= 0.05 + 1e-9
    # learning queries are answered with probability psi(f) of their format
    asked = [(r["format"], len(r["states"]), r["n_answered"])
             for learner in state["learners"].values() for r in learner["history"]]
    expected = sum(n * prefs.psi[f] for f, n, _ in asked)
    spread = np.sqrt(sum(n * prefs.psi[f] * (1 - prefs.psi[f]) for f, n, _ in asked))
    assert abs(sum(a for _, _, a in asked) - expected) <= 3 * spread
    costs = [prefs.cost[f] for f in protocol.formats]
    reported_cost = [state["preferences"]["cost"][f] for f in protocol.formats]
    assert np.argsort(costs, kind="stable").tolist() == np.argsort(reported_cost,
                                                                   kind="stable").tolist()


def test_bad_options_end_with_one_line_and_write_nothing(tmp_path, capsys) -> None:
    out = tmp_path / "x"
    assert main(["dry-run", "--protocol", "nope", "--participants", "3", "--out",
                 str(out)]) == 2
    assert "unknown protocol" in capsys.readouterr().err
    assert main(["dry-run", "--protocol", "vase_pilot", "--participants", "1", "--out",
                 str(out)]) == 2
    assert "--participants" in capsys.readouterr().err
    assert not out.exists()
