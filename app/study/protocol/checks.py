"""Validation of a whole protocol: pydantic's problems by field path, then the checks that need
several fields, run on every section that validated on its own."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import (
    TypeAdapter,
    ValidationError,
)

from app.afs.domains.base import TabularMDP
from app.afs.domains.grid import GRID_DOMAINS
from app.study.errors import problem_message
from app.study.protocol.custom import ITEM_TYPES, CustomItem, questionnaire_problems
from app.study.protocol.fields import FirstSeen
from app.study.protocol.schema import (
    MAX_PERMUTED_CONDITIONS,
    ConditionSpec,
    DomainSpec,
    PreferenceSpec,
    Protocol,
    ProtocolError,
    RecruitmentSpec,
    TLXSpec,
    TrainingSpec,
)
from app.study.questionnaires import PLACEMENT

#: The columns of ``participants.csv`` and ``participants_private.csv`` (the codebook's and
#: ``app.analysis.private``'s; a test keeps them equal): a kept join-link parameter becomes a
#: column of the private export beside them, so it may not take one of their names.
PARTICIPANT_COLUMNS = ("participant", "label", "status", "is_test", "order_index",
                       "condition_order", "language", "created_at", "last_activity_at",
                       "steps_answered", "time_on_task_s", "completed", "outcome",
                       "attention_failures", "external_id", "completion_code")


def protocol_from_dict(data: Any, source: str = "protocol",
                       base_dir: str | Path | None = None) -> Protocol:
    """Validate parsed protocol data; ``base_dir`` resolves a relative ``domain.layout``.

    A layout found next to the protocol is recorded by its absolute path, so the returned
    protocol (or its ``model_dump()``) loads the same domain from anywhere.

    Raises
    ------
    ProtocolError
        With every problem found, each as ``<field path>: <message>``.
    """
    if not isinstance(data, Mapping):
        raise ProtocolError([f"expected a mapping of protocol fields, got "
                             f"{type(data).__name__}"], source=source)
    problems: list[str] = []
    try:
        protocol = Protocol.model_validate(data)
    except ValidationError as exc:
        protocol = None
        problems.extend(_pydantic_problems(exc))
        sections = _valid_sections(data)
    else:
        sections = dict(protocol)
        sections["conditions"] = list(enumerate(protocol.conditions))
    problems.extend(p for p in _cross_checks(sections, base_dir) if p not in problems)
    problems.extend(p for p in _check_custom(data) if p not in problems)
    if problems or protocol is None:
        raise ProtocolError(problems, source=source)
    layout = protocol.domain.layout_path(base_dir)
    if layout is not None and layout != protocol.domain.shipped_layout() and str(
            layout) != protocol.domain.layout:  # found next to the protocol: record it fully
        domain = protocol.domain.model_copy(update={"layout": str(layout)})
        protocol = protocol.model_copy(update={"domain": domain})
    return protocol


def _pydantic_problems(exc: ValidationError) -> list[str]:
    problems = []
    for error in exc.errors(include_url=False):
        path = ".".join(str(part) for part in _without_tags(error["loc"])) or "protocol"
        message = problem_message(error)
        value = error.get("input")
        if error["type"] not in ("missing", "extra_forbidden", "value_error") and not isinstance(
                value, Mapping | list) and len(repr(value)) <= 60:
            message += f" (got {value!r})"
        problems.append(f"{path}: {message}")
    return problems


def _without_tags(loc: tuple[Any, ...]) -> tuple[Any, ...]:
    """An item's path without the item type pydantic puts after it (``items.0.likert.points``
    is ``items.0.points``)."""
    return tuple(part for i, part in enumerate(loc)
                 if not (part in ITEM_TYPES and i >= 2 and loc[i - 2] == "items"))


def _valid_sections(data: Mapping[str, Any]) -> dict[str, Any]:
    """Each top-level field that validates on its own (conditions: each valid condition)."""
    sections: dict[str, Any] = {}
    for name, field in Protocol.model_fields.items():
        if name == "conditions":
            raw = data.get(name)
            checked = enumerate(_try(ConditionSpec, c) for c in raw) if isinstance(
                raw, list) else []
            sections[name] = [(i, c) for i, c in checked if c is not None]
        elif name not in data:
            if not field.is_required():
                sections[name] = field.get_default(call_default_factory=True)
        else:
            value = _try(field.annotation, data[name])
            if value is not None:
                sections[name] = value
    return sections


def _try(annotation: Any, value: Any) -> Any:
    try:
        return TypeAdapter(annotation).validate_python(value, strict=True)
    except ValidationError:
        return None


def _cross_checks(s: Mapping[str, Any], base_dir: str | Path | None) -> list[str]:
    """The checks that need more than one field, on the sections that validated."""
    problems: list[str] = []
    formats: list[str] | None = s.get("formats")
    conditions: list[tuple[int, ConditionSpec]] = s.get("conditions", [])
    training: TrainingSpec | None = s.get("training")
    mdp = None
    if "domain" in s:
        mdp, problem = _check_domain(s["domain"], base_dir)
        problems.extend(problem)
    # conditions
    names = FirstSeen("conditions", "condition name")
    for i, c in conditions:
        if duplicate := names.duplicate(c.name, i, f"conditions.{i}.name"):
            problems.append(duplicate)
        if c.strategy == "afs_fixed_dam" and formats is not None and c.fixed_format not in formats:
            problems.append(f"conditions.{i}.fixed_format: {c.fixed_format!r} is not among the "
                            f"offered formats {formats}")
        if mdp is not None:
            eligible = int((~mdp.goal).sum())
            if c.n_critical is not None and c.n_critical > eligible:
                problems.append(f"conditions.{i}.n_critical: {c.n_critical} is more than the "
                                f"number of states that can be queried ({eligible})")
            if c.n_clusters > eligible:
                problems.append(f"conditions.{i}.n_clusters: {c.n_clusters} is more than the "
                                f"number of states that can be queried ({eligible})")
    counterbalancing = s.get("counterbalancing")
    if (counterbalancing is not None and counterbalancing.scheme == "permutation"
            and len(conditions) > MAX_PERMUTED_CONDITIONS):
        problems.append(f"counterbalancing.scheme: 'permutation' of {len(conditions)} "
                        f"conditions gives {math.factorial(len(conditions))} orders; use "
                        f"'latin_square' (at most {MAX_PERMUTED_CONDITIONS} can be permuted)")
    recruitment, completion = s.get("recruitment"), s.get("completion")
    if (recruitment is not None and completion is not None and recruitment.completion_url
            and recruitment.completion_url != completion.url):
        problems.append("recruitment.completion_url: differs from completion.url; give the URL "
                        "once, as completion.url")
    if recruitment is not None:
        problems.extend(_check_keep_parameters(recruitment))
    # instructions
    seen: set[str] = set()
    for i, page in enumerate(s.get("instructions", [])):
        if page.id in seen:
            problems.append(f"instructions.{i}.id: duplicate page id {page.id!r}")
        seen.add(page.id)
    # training and preferences
    if training is not None and formats is not None:
        for f in training.tutorial:
            if f not in formats:
                problems.append(f"training.tutorial.{f}: {f!r} is not among the offered "
                                f"formats {formats}")
    if "preferences" in s:
        problems.extend(_check_preferences(s["preferences"], formats, training))
    # weighted TLX needs both questionnaires scheduled somewhere
    schedule: dict[str, list[str]] = {}
    if training is not None:
        schedule["training.after_format"] = training.after_format
    if "questionnaires" in s:
        q = s["questionnaires"]
        schedule |= {f"questionnaires.{slot}": getattr(q, slot)
                     for slot in ("after_consent", "before_condition", "after_condition",
                                  "closing")}
    if "tlx" in s and training is not None and "questionnaires" in s:
        problems.extend(_check_tlx(s["tlx"], schedule))
    return problems


def _check_keep_parameters(recruitment: RecruitmentSpec) -> list[str]:
    """Each kept parameter names a column of its own: not a participant column, not the ID
    parameter (kept already, as ``external_id``), not another kept one. Names are compared
    without case, as SPSS and Excel compare column names."""
    problems: list[str] = []
    first: dict[str, int] = {}
    for i, name in enumerate(recruitment.keep_parameters):
        path = f"recruitment.keep_parameters.{i}"
        key = name.lower()
        if key in PARTICIPANT_COLUMNS:
            problems.append(f"{path}: {name!r} is the name of a column of participants.csv or "
                            f"participants_private.csv; a kept parameter is exported as a "
                            f"column of its own, so give it another name")
        elif key == recruitment.id_parameter.lower():
            problems.append(f"{path}: {name!r} is recruitment.id_parameter, kept already as "
                            f"external_id")
        elif key in first:
            problems.append(f"{path}: {name!r} is listed already as keep_parameters."
                            f"{first[key]} ({recruitment.keep_parameters[first[key]]!r}); names "
                            f"must differ beyond upper and lower case")
        first.setdefault(key, i)
    return problems


def _check_custom(data: Mapping[str, Any]) -> list[str]:
    """The protocol's own questionnaires, read from the data as given so that one broken item
    hides no other's problem: ids unique among every questionnaire, each item that validates
    on its own checked (``questionnaire_problems``), and every scheduled id known."""
    raw = data.get("custom_questionnaires")
    raw = raw if isinstance(raw, list) else []
    problems: list[str] = []
    ids = FirstSeen("custom_questionnaires", "questionnaire id")
    for i, q in enumerate(raw):
        if not isinstance(q, Mapping):
            continue
        path, qid = f"custom_questionnaires.{i}", q.get("id")
        if isinstance(qid, str):
            duplicate = ids.duplicate(qid, i, f"{path}.id")
            if qid in PLACEMENT:
                problems.append(f"{path}.id: {qid!r} is a shipped questionnaire's id; choose "
                                "another")
            elif duplicate:
                problems.append(duplicate)
        items = q.get("items") if isinstance(q.get("items"), list) else []
        valid = [(j, _try(CustomItem, item)) for j, item in enumerate(items)]
        problems.extend(questionnaire_problems([(j, it) for j, it in valid if it is not None],
                                               path))
    return problems + _unknown_questionnaires(data, [*PLACEMENT, *ids.first])


def _unknown_questionnaires(data: Mapping[str, Any], known: list[str]) -> list[str]:
    """Every scheduled id that names no questionnaire, read from the data as given (so it is
    reported even where its list has other problems)."""
    training = data.get("training")
    lists = {"training.after_format": training.get("after_format")
             if isinstance(training, Mapping) else None}
    schedule = data.get("questionnaires")
    if isinstance(schedule, Mapping):
        lists |= {f"questionnaires.{slot}": ids for slot, ids in schedule.items()}
    return [f"{path}.{j}: unknown questionnaire {qid!r}; expected one of {known}"
            for path, ids in lists.items() if isinstance(ids, list)
            for j, qid in enumerate(ids) if isinstance(qid, str) and qid not in known]


def _check_domain(domain: DomainSpec, base_dir: str | Path | None
                  ) -> tuple[TabularMDP | None, list[str]]:
    if domain.map is not None and domain.layout is not None:
        return None, ["domain: give either 'map' or 'layout', not both"]
    if domain.map is not None and domain.name not in GRID_DOMAINS:
        return None, [f"domain.map: an inline map is for grid domains {list(GRID_DOMAINS)}; "
                      f"{domain.name!r} takes a 'layout'"]
    if domain.layout is not None and domain.name != "delivery":
        return None, [f"domain.layout: a layout file is for 'delivery'; {domain.name!r} takes "
                      "an inline 'map'"]
    field = "map" if domain.map is not None else "layout" if domain.layout else "instance"
    try:
        return domain.load(base_dir), []
    except (ValueError, OSError) as exc:
        return None, [f"domain.{field}: cannot build the {domain.name} domain: {exc}"]


def _check_preferences(spec: PreferenceSpec, formats: list[str] | None,
                       training: TrainingSpec | None) -> list[str]:
    problems = []
    if spec.source == "fixed":
        if spec.psi is None or spec.cost is None:
            problems.extend(f"preferences.{key}: required when source is 'fixed'"
                            for key in ("psi", "cost") if getattr(spec, key) is None)
        elif formats is not None:
            for key in ("psi", "cost"):
                values = getattr(spec, key)
                problems.extend(f"preferences.{key}: no value for the offered format {f!r}"
                                for f in formats if f not in values)
                problems.extend(f"preferences.{key}.{f}: {f!r} is not an offered format"
                                for f in values if f not in formats)
        return problems
    problems.extend(f"preferences.{key}: only used when source is 'fixed' (source is "
                    f"{spec.source!r})" for key in ("psi", "cost")
                    if getattr(spec, key) is not None)
    if training is not None:
        if "format_ratings" not in training.after_format:
            problems.append(f"training.after_format: source {spec.source!r} needs "
                            "'format_ratings' after each format's practice (it gives C, and "
                            "psi for self_report)")
        if spec.source == "response_rate":
            if not training.skippable:
                problems.append("training.skippable: must be true when preferences.source is "
                                "'response_rate' (psi is the fraction of prompts answered)")
            if training.practice_queries < 1:
                problems.append("training.practice_queries: must be at least 1 when "
                                "preferences.source is 'response_rate'")
    return problems


def _check_tlx(tlx: TLXSpec, schedule: Mapping[str, list[str]]) -> list[str]:
    """Where the pairwise comparisons of weighted TLX can be used.

    A TLX page is weighted by the ``nasa_tlx_weights`` answers of the same participant asked in
    the same place: the same format in ``training.after_format``, the same condition and timing
    in ``questionnaires.before_condition`` / ``after_condition``, or ``questionnaires.closing``.
    So the comparisons work only in a list that also has ``nasa_tlx`` (in either order); in a
    list without it their weights would be ignored, which is an error at that list's path. A
    TLX page in a list without the comparisons gives the raw TLX only. ``schedule`` maps each
    list's path to its questionnaire ids.
    """
    if not tlx.weighted:
        return [f"{path}: 'nasa_tlx_weights' is only asked when tlx.weighted is true"
                for path, ids in schedule.items() if "nasa_tlx_weights" in ids]
    where = {qid for ids in schedule.values() for qid in ids}
    problems = []
    if "nasa_tlx" not in where:
        problems.append("tlx.weighted: no 'nasa_tlx' questionnaire is scheduled")
    if "nasa_tlx_weights" not in where:
        problems.append("tlx.weighted: weighted TLX needs 'nasa_tlx_weights' scheduled "
                        "somewhere (the 15 pairwise comparisons)")
    for path, ids in schedule.items():
        if "nasa_tlx_weights" in ids and "nasa_tlx" not in ids:
            problems.append(f"{path}: 'nasa_tlx_weights' is asked here without 'nasa_tlx', so "
                            "its weights cannot be used (the comparisons weight only the TLX "
                            "page of the same list); schedule them in a list that has "
                            "'nasa_tlx'")
    return problems
