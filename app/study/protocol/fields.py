"""The protocol's field types that carry their own checks, and the check for a name given
twice in a list of sections (conditions, questionnaires, items)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Any
from urllib.parse import urlparse

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, StringConstraints

from app.afs.clustering import make_clusterer
from app.afs.domains import DOMAIN_NAMES
from app.afs.formats import FORMAT_NAMES
from app.afs.strategies import STRATEGY_NAMES
from app.study.questionnaires import PLACEMENT, QUESTIONNAIRE_IDS, SLOTS


def one_of(kind: str, names: Sequence[str]):
    def check(value: str) -> str:
        if value not in names:
            raise ValueError(f"unknown {kind} {value!r}; expected one of {list(names)}")
        return value
    return AfterValidator(check)


def check_clustering(value: str) -> str:
    make_clusterer(value, 1)  # raises ValueError naming the known algorithms
    return value


def check_url(value: str | None) -> str | None:
    if value is not None:
        parts = urlparse(value)
        if parts.scheme not in ("http", "https") or not parts.netloc:
            raise ValueError(f"expected an http(s) URL, got {value!r}")
    return value


def unique_names(values: list[str]) -> list[str]:
    seen = {v for i, v in enumerate(values) if v in values[:i]}
    if seen:
        raise ValueError(f"listed more than once: {sorted(seen)}")
    return values


#: Identifiers end up in columns of 60 characters or more (a condition in ``steps.condition``).
Identifier = Annotated[str, StringConstraints(pattern=r"^[a-z][a-z0-9_]*$", max_length=60)]
def enum_schema(names: Sequence[str]) -> Any:
    """The names in the JSON schema too (API clients, the console's editor)."""
    return Field(json_schema_extra={"enum": list(names)})


FormatName = Annotated[str, one_of("format", FORMAT_NAMES), enum_schema(FORMAT_NAMES)]
StrategyName = Annotated[str, one_of("strategy", STRATEGY_NAMES), enum_schema(STRATEGY_NAMES)]
DomainName = Annotated[str, one_of("domain", DOMAIN_NAMES), enum_schema(DOMAIN_NAMES)]
#: A shipped questionnaire's id or one of the protocol's own (``custom_questionnaires``; that
#: an id names one is checked with the whole protocol).
QuestionnaireId = Annotated[str, StringConstraints(pattern=r"^[a-z][a-z0-9_]*$", max_length=60),
                            Field(json_schema_extra={"examples": list(QUESTIONNAIRE_IDS)})]
Text = Annotated[str, StringConstraints(strip_whitespace=True, min_length=1)]


def scheduled(slot: str) -> Any:
    """A list of questionnaire ids for ``slot``: each once, a shipped one only where it can be
    asked (a protocol's own may be asked anywhere)."""
    def check(ids: list[str]) -> list[str]:
        unique_names(ids)
        misplaced = [f"{q!r} cannot be asked here (it belongs in "
                     f"{' or '.join(slot_path(p) for p in PLACEMENT[q])})"
                     for q in ids if q in PLACEMENT and slot not in PLACEMENT[q]]
        if misplaced:
            raise ValueError("; ".join(misplaced))
        return ids
    return Annotated[list[QuestionnaireId], AfterValidator(check)]


def slot_path(slot: str) -> str:
    return f"training.{slot}" if slot == "after_format" else f"questionnaires.{slot}"


AfterConsent, AfterFormat, BeforeCondition, AfterCondition, Closing = (
    scheduled(slot) for slot in SLOTS)


class StrictModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class FirstSeen:
    """Where each name of a list was first seen, so a later one is reported as a duplicate
    (conditions, questionnaires, items: one wording for all, at the later one's path)."""

    def __init__(self, list_path: str, what: str) -> None:
        self.list_path = list_path
        self.what = what
        self.first: dict[str, int] = {}

    def duplicate(self, name: str, index: int, field: str) -> str | None:
        """The problem of ``name`` at ``index`` if the list had it before (it is noted
        otherwise); ``field`` is the offending field's path."""
        first = self.first.setdefault(name, index)
        if first == index:
            return None
        return (f"{field}: duplicate {self.what} {name!r} (also "
                f"{self.list_path}.{first})")
