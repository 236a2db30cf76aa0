"""Tests of the protocol models: the shipped protocols load, bad ones are refused with every
problem by field path."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from app.afs.formats import FORMAT_NAMES
from app.afs.learner import LearnerConfig
from app.afs.strategies import StrategyOptions
from app.study.protocol import (
    PROTOCOL_DIR,
    ConditionSpec,
    Protocol,
    ProtocolError,
    list_protocols,
    load_protocol,
    protocol_from_dict,
)
from app.study.wording import TUTORIALS

MINIMAL = {
    "id": "tiny",
    "title": "A tiny study",
    "domain": {"name": "vase", "map": "######\n#A$ G#\n# V  #\n#    #\n######\n"},
    "formats": ["approval", "dam"],
    "consent": "You agree.",
    "training": {"after_format": ["format_ratings"]},
    "conditions": [{"name": "afs", "strategy": "afs", "budget": 10, "n_critical": 2}],
}


def _problems(data, **kwargs) -> list[str]:
    with pytest.raises(ProtocolError) as info:
        protocol_from_dict(data, **kwargs)
    message = str(info.value)
    for problem in info.value.problems:
        assert problem in message
    return info.value.problems


def _has(problems: list[str], path: str, *words: str) -> bool:
    return any(p.startswith(f"{path}: ") and all(w in p for w in words) for p in problems)


def test_list_protocols_names_the_shipped_ones() -> None:
    assert {"kinova_delivery", "vase_pilot"} <= set(list_protocols())


@pytest.mark.parametrize("name", ["kinova_delivery", "vase_pilot"])
def test_shipped_protocols_load_and_round_trip(name: str) -> None:
    protocol = load_protocol(name)
    assert protocol.id == name
    mdp = protocol.domain.load()
    assert mdp is protocol.domain.load()  # cached
    assert set(protocol.training.tutorial) == set(protocol.formats)
    again = protocol_from_dict(protocol.model_dump(mode="json"))
    assert again == protocol
    assert load_protocol(PROTOCOL_DIR / f"{name}.yaml") == protocol


def test_kinova_delivery_is_the_papers_study() -> None:
    p = load_protocol("kinova_delivery")
    assert p.domain.name == "delivery"
    assert p.formats == ["approval", "correction", "ranking", "dam"]
    assert [c.strategy for c in p.conditions] == ["ri", "afs_random_states", "afs_fixed_dam",
                                                 "afs"]
    assert p.training.practice_queries == 4
    assert p.training.after_format == ["format_ratings", "nasa_tlx"]
    assert p.preferences.source == "self_report"
    assert p.questionnaires.before_condition == ["trust"]
    assert p.questionnaires.after_condition == ["nasa_tlx", "rosas", "trust", "alignment"]
    assert p.questionnaires.closing == ["closing", "attention"]
    assert p.questionnaires.after_consent == ["demographics"]
    checks = [i for q in p.custom_questionnaires for i in q.items if i.attention is not None]
    assert len(checks) == 1
    assert p.counterbalancing.scheme == "latin_square" and len(p.condition_orders()) == 4
    assert p.collect == []
    for page in ("mild", "severe", "fragile"):
        assert page in p.instructions[1].text


def test_vase_pilot_is_the_papers_pilot() -> None:
    p = load_protocol("vase_pilot")
    mdp = p.domain.load()
    assert mdp.name == "vase" and mdp.n_states == 25  # 5 x 5 cells inside the border
    assert set(p.formats) == set(FORMAT_NAMES)
    assert [c.strategy for c in p.conditions] == ["ri", "afs_random_states", "afs"]
    assert p.preferences.source == "response_rate"
    assert p.training.skippable and p.training.practice_queries == 5
    assert "pilot_assessment" in p.questionnaires.after_condition


def test_condition_builds_the_engines_config_and_options() -> None:
    c = ConditionSpec(name="fixed", strategy="afs_fixed_dam", budget=20, n_critical=3,
                      fixed_format="approval", clustering="kcenters", stopping="kld", delta=0.2)
    assert c.learner_config(seed=7) == LearnerConfig(budget=20, n_critical=3, stopping="kld",
                                                     delta=0.2, seed=7)
    assert c.strategy_options({"dam": 2.0}) == StrategyOptions(
        n_clusters=3, clustering="kcenters", fixed_format="approval", betas={"dam": 2.0})
    assert c.strategy_options().betas == {}


def test_defaults_fill_in_and_protocol_tutorial_wins() -> None:
    data = copy.deepcopy(MINIMAL)
    data["training"]["tutorial"] = {"dam": "Show the robot."}
    p = protocol_from_dict(data)
    assert p.training.tutorial == {"approval": TUTORIALS["approval"],
                                   "dam": "Show the robot."}
    assert p.tlx.scale == 7 and not p.tlx.weighted
    assert p.recruitment.id_parameter == "PROLIFIC_PID"
    assert p.counterbalancing.exclude_abandoned


def test_many_problems_are_all_listed_by_path() -> None:
    data = copy.deepcopy(MINIMAL)
    del data["consent"]
    data["colour"] = "red"
    data["formats"] = ["approval", "dam", "thumbs"]
    data["tlx"] = {"scale": 10}
    data["questionnaires"] = {"after_condition": ["sus"], "closing": ["format_ratings"]}
    data["recruitment"] = {"completion_url": "ftp://example.org"}
    data["conditions"] = [
        {"name": "a", "strategy": "afs", "budget": 5},
        {"name": "b", "strategy": "afs_fixed_dam", "budget": 5, "fixed_format": "ranking"},
        {"name": "c", "strategy": "afz", "budget": 0, "stopping": "never"},
        {"name": "a", "strategy": "ri", "budget": 5, "n_critical": 100},
    ]
    problems = _problems(data)
    assert _has(problems, "consent", "required")
    assert _has(problems, "colour", "not permitted")
    assert _has(problems, "formats.2", "unknown format 'thumbs'")
    assert _has(problems, "tlx.scale", "7 or 100")
    assert _has(problems, "questionnaires.after_condition.0", "unknown questionnaire 'sus'")
    assert _has(problems, "questionnaires.closing", "'format_ratings'", "training.after_format")
    assert _has(problems, "recruitment.completion_url", "http")
    assert _has(problems, "conditions.2.strategy", "unknown strategy 'afz'", "expected one of",
                "'afs'")
    assert _has(problems, "conditions.2.budget", "greater than 0")
    assert _has(problems, "conditions.2.stopping", "'budget' or 'kld'")
    # cross-field checks still run on the sections that are valid on their own
    assert _has(problems, "conditions.3.name", "duplicate", "'a'")
    assert _has(problems, "conditions.3.n_critical", "100")
    assert len(problems) == 12


def test_cross_field_problems_are_all_listed() -> None:
    data = copy.deepcopy(MINIMAL)
    data["conditions"].append({"name": "fixed", "strategy": "afs_fixed_dam", "budget": 5,
                               "fixed_format": "ranking"})
    data["training"] = {"tutorial": {"ranking": "Pick one."}, "after_format": []}
    data["preferences"] = {"source": "response_rate", "psi": {"dam": 0.5}}
    data["tlx"] = {"weighted": True}
    data["questionnaires"] = {"closing": ["closing"]}
    problems = _problems(data)
    assert _has(problems, "conditions.1.fixed_format", "'ranking'", "offered formats")
    assert _has(problems, "training.tutorial.ranking", "not among the offered formats")
    assert _has(problems, "preferences.psi", "only used when source is 'fixed'")
    assert _has(problems, "training.after_format", "format_ratings")
    assert _has(problems, "training.skippable", "response_rate")
    assert _has(problems, "tlx.weighted", "nasa_tlx_weights")
    assert _has(problems, "tlx.weighted", "no 'nasa_tlx'")
    assert len(problems) == 7


def test_fixed_preferences_must_cover_the_offered_formats() -> None:
    data = copy.deepcopy(MINIMAL)
    data["preferences"] = {"source": "fixed", "psi": {"approval": 0.5, "ranking": 0.5},
                           "cost": {"approval": 2, "dam": 3}}
    problems = _problems(data)
    assert _has(problems, "preferences.psi", "'dam'")
    assert _has(problems, "preferences.psi.ranking", "not an offered format")
    data["preferences"] = {"source": "fixed", "psi": {"approval": 1.5, "dam": 0.5},
                           "cost": {"approval": 0, "dam": 3}}
    problems = _problems(data)
    assert _has(problems, "preferences.psi.approval", "less than or equal to 1")
    assert _has(problems, "preferences.cost.approval", "greater than 0")
    data["preferences"] = {"source": "fixed", "psi": {"approval": 0.4, "dam": 0.5}}
    assert _has(_problems(data), "preferences.cost", "required")


def test_weights_questionnaire_needs_weighted_tlx() -> None:
    data = copy.deepcopy(MINIMAL)
    data["questionnaires"] = {"after_condition": ["nasa_tlx", "nasa_tlx_weights"]}
    assert _has(_problems(data), "questionnaires.after_condition", "tlx.weighted")
    data["tlx"] = {"weighted": True, "scale": 100}
    assert protocol_from_dict(data).tlx.weighted


def test_domain_problems_name_the_domain_field(tmp_path: Path) -> None:
    data = copy.deepcopy(MINIMAL)
    data["domain"] = {"name": "vase", "map": "#####\n#AX G#\n#####\n"}  # X is no vase cell
    assert _has(_problems(data), "domain.map", "cannot build the vase domain")
    data["domain"] = {"name": "delivery", "layout": "missing.yaml"}
    assert _has(_problems(data, base_dir=tmp_path), "domain.layout", "not found")
    data["domain"] = {"name": "delivery", "map": "#A#"}
    assert _has(_problems(data), "domain.map", "grid domains")
    data["domain"] = {"name": "vase", "instance": "test9"}
    assert _has(_problems(data), "domain.instance", "test9")
    data["domain"] = {"name": "moon"}
    assert _has(_problems(data), "domain.name", "unknown domain 'moon'")


def test_layout_is_found_next_to_the_protocol_and_in_the_package(tmp_path: Path) -> None:
    layout = Path(PROTOCOL_DIR.parent / "app/afs/data/delivery/default.yaml").read_text()
    (tmp_path / "room.yaml").write_text(layout)
    data = copy.deepcopy(MINIMAL)
    data["domain"] = {"name": "delivery", "layout": "room.yaml"}
    data["conditions"][0]["n_critical"] = 3
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(data))
    p = load_protocol(str(path))
    assert Path(p.domain.layout) == (tmp_path / "room.yaml").resolve()
    assert protocol_from_dict(p.model_dump()).domain.load().name == "delivery"
    data["domain"]["layout"] = "default.yaml"  # shipped with the package
    assert protocol_from_dict(data).domain.layout == "default.yaml"


def test_yaml_syntax_error_gives_line_and_column(tmp_path: Path) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text("id: broken\nformats: [approval, dam\nconsent: yes\n")
    with pytest.raises(ProtocolError) as info:
        load_protocol(path)
    assert str(path) in str(info.value)
    assert "not valid YAML: line 3" in info.value.problems[0]


def test_duplicate_yaml_key_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "twice.yaml"
    path.write_text(yaml.safe_dump(MINIMAL) + "seed: 3\nseed: 4\n")
    with pytest.raises(ProtocolError, match="duplicate key 'seed'"):
        load_protocol(path)


def test_unknown_name_and_non_mapping_are_refused() -> None:
    with pytest.raises(ProtocolError, match="unknown protocol 'nope'"):
        load_protocol("nope")
    with pytest.raises(ProtocolError, match="expected a mapping"):
        protocol_from_dict(["id", "x"])


def test_protocol_is_immutable() -> None:
    p = protocol_from_dict(MINIMAL)
    with pytest.raises(ValueError):
        p.seed = 3  # type: ignore[misc]
    assert isinstance(p, Protocol)
