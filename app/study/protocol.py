"""A study is data: the protocol models, loaded from YAML and validated on load.

A protocol (``study_protocols/<name>.yaml``) says everything that happens to a participant: the
domain, the feedback formats offered, the training phase, where psi and C come from, the
conditions (a strategy of ``app.afs.strategies`` with its parameters), the questionnaires, the
counterbalancing scheme and the recruitment settings. The step machine reads it; it never
hard-codes a study.

Validation runs in two passes so that a bad protocol is refused with *every* problem, each with
its field path: pydantic checks each field (types, ranges, known names, a questionnaire in a
slot where it can be asked), then the checks that need several fields run on every section that
passed on its own (a fixed format among the offered formats, the domain actually loads and has
enough states, psi and C can come from where the protocol says, ...).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal
from urllib.parse import urlparse

import yaml
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    StringConstraints,
    TypeAdapter,
    ValidationError,
    model_validator,
)

from app.afs.clustering import make_clusterer
from app.afs.domains import DOMAIN_NAMES, load_domain
from app.afs.domains.base import TabularMDP
from app.afs.domains.grid import GRID_DOMAINS, build_grid_domain
from app.afs.formats import FORMAT_NAMES
from app.afs.learner import LearnerConfig
from app.afs.memo import memoised
from app.afs.strategies import STRATEGY_NAMES, StrategyOptions
from app.resources import resource_dir
from app.study.counterbalance import condition_orders
from app.study.errors import problem_message
from app.study.questionnaires import PLACEMENT, QUESTIONNAIRE_IDS
from app.study.wording import TUTORIALS

#: Where bare protocol names are looked up: ``study_protocols/<name>.yaml`` (``app.resources``).
PROTOCOL_DIR = resource_dir("study_protocols")
#: More conditions than this make "permutation" impractical (n! orders).
MAX_PERMUTED_CONDITIONS = 6

class ProtocolError(ValueError):
    """A protocol that cannot be used; ``problems`` lists every problem, each with its path."""

    def __init__(self, problems: Sequence[str], source: str = "protocol") -> None:
        self.problems = list(problems)
        self.source = source
        n = len(self.problems)
        super().__init__(f"{source}: {n} problem{'s' if n != 1 else ''}:\n"
                         + "\n".join(f"  - {p}" for p in self.problems))


# -- field types that carry their own checks ----------------------------------------------------
def _one_of(kind: str, names: Sequence[str]):
    def check(value: str) -> str:
        if value not in names:
            raise ValueError(f"unknown {kind} {value!r}; expected one of {list(names)}")
        return value
    return AfterValidator(check)


def _check_clustering(value: str) -> str:
    make_clusterer(value, 1)  # raises ValueError naming the known algorithms
    return value


def _check_url(value: str | None) -> str | None:
    if value is not None:
        parts = urlparse(value)
        if parts.scheme not in ("http", "https") or not parts.netloc:
            raise ValueError(f"expected an http(s) URL, got {value!r}")
    return value


def _unique(values: list[str]) -> list[str]:
    seen = {v for i, v in enumerate(values) if v in values[:i]}
    if seen:
        raise ValueError(f"listed more than once: {sorted(seen)}")
    return values


#: Identifiers end up in columns of 60 characters or more (a condition in ``steps.condition``).
Identifier = Annotated[str, StringConstraints(pattern=r"^[a-z][a-z0-9_]*$", max_length=60)]
def _enum(names: Sequence[str]) -> Any:
    """The names in the JSON schema too (API clients, the console's editor)."""
    return Field(json_schema_extra={"enum": list(names)})


FormatName = Annotated[str, _one_of("format", FORMAT_NAMES), _enum(FORMAT_NAMES)]
StrategyName = Annotated[str, _one_of("strategy", STRATEGY_NAMES), _enum(STRATEGY_NAMES)]
DomainName = Annotated[str, _one_of("domain", DOMAIN_NAMES), _enum(DOMAIN_NAMES)]
QuestionnaireId = Annotated[str, _one_of("questionnaire", QUESTIONNAIRE_IDS),
                            _enum(QUESTIONNAIRE_IDS)]
Text = Annotated[str, StringConstraints(strip_whitespace=True, min_length=1)]


def _scheduled(slot: str) -> Any:
    """A list of questionnaire ids for ``slot``: known, each once, each askable there."""
    def check(ids: list[str]) -> list[str]:
        _unique(ids)
        misplaced = [f"{q!r} cannot be asked here (it belongs in "
                     f"{' or '.join(_slot_path(p) for p in PLACEMENT[q])})"
                     for q in ids if slot not in PLACEMENT[q]]
        if misplaced:
            raise ValueError("; ".join(misplaced))
        return ids
    return Annotated[list[QuestionnaireId], AfterValidator(check)]


def _slot_path(slot: str) -> str:
    return f"training.{slot}" if slot == "after_format" else f"questionnaires.{slot}"


AfterFormat, BeforeCondition, AfterCondition, Closing = (
    _scheduled(slot) for slot in ("after_format", "before_condition", "after_condition", "closing"))


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


# -- the sections -------------------------------------------------------------------------------
def shipped_layouts() -> frozenset[str]:
    """The file names of the delivery layouts shipped in ``app/afs/data/delivery``."""
    folder = resources.files("app.afs").joinpath("data", "delivery")
    return frozenset(p.name for p in folder.iterdir() if p.name.endswith(".yaml"))


class DomainSpec(_Model):
    """The domain participants teach the robot in.

    ``map`` is an inline text map (grid domains, legend in ``app/afs/data/maps/README.md``);
    ``layout`` a delivery layout YAML file: an absolute path, a path relative to the protocol
    file, or the name of a layout shipped in ``app/afs/data/delivery``. Neither: the shipped
    ``instance``.
    """

    name: DomainName
    instance: Identifier = "train"
    map: str | None = None
    layout: str | None = None
    _mdp: TabularMDP | None = PrivateAttr(default=None)

    def layout_path(self, base_dir: str | Path | None = None) -> Path | None:
        """The layout file: relative paths are tried next to the protocol file (``base_dir``),
        then in the package. A protocol that is not a file (sent over HTTP, kept in the
        database) has no ``base_dir``: it names a shipped layout, never a file of the server's
        working directory."""
        if self.layout is None:
            return None
        path = Path(self.layout)
        near = [Path(base_dir) / path] if base_dir is not None else []
        candidates = [path] if path.is_absolute() else [*near, self.shipped_layout()]
        for candidate in candidates:
            if candidate.is_file():
                return candidate.resolve()
        raise ValueError(f"layout file {self.layout!r} not found (looked for "
                         f"{', '.join(str(c) for c in candidates)})")

    def shipped_layout(self) -> Path:
        """Where ``layout`` would be among the layouts shipped in ``app/afs/data/delivery``."""
        return Path(str(resources.files("app.afs").joinpath("data", "delivery", self.layout or
                                                            ""))).resolve()

    def load(self, base_dir: str | Path | None = None) -> TabularMDP:
        """The domain as a tabular MDP (built once, then cached)."""
        if self._mdp is None:
            if self.map is not None:
                mdp = _grid_from_text(self.name, self.map, self.instance)
            else:
                layout = self.layout_path(base_dir)
                mdp = (load_domain(self.name, self.instance) if layout is None
                       else load_domain(self.name, self.instance, layout_path=layout))
            self._mdp = mdp
        return self._mdp


@memoised("domains", maxsize=32)
def _grid_from_text(name: str, text: str, instance: str) -> TabularMDP:
    return build_grid_domain(name, text, instance=instance)


class ConditionSpec(_Model):
    """One experimental condition: a selection strategy and its parameters.

    ``budget`` is B of Alg. 2 (each round costs C(f) of the format asked); ``n_critical`` the
    states per round (None: 5 % of the states), ``n_clusters`` K, ``delta`` the KLD stopping
    threshold. ``description`` is for experimenters; participants never see it.
    """

    name: Identifier
    strategy: StrategyName
    budget: float = Field(gt=0)
    n_critical: int | None = Field(default=None, ge=1)
    n_clusters: int = Field(default=3, ge=1)
    clustering: Annotated[str, AfterValidator(_check_clustering)] = "kmeans"
    stopping: Literal["budget", "kld"] = "budget"
    delta: float = Field(default=0.1, ge=0)
    fixed_format: FormatName = "dam"
    utility: Literal["paper", "numerator", "normalized"] = "paper"
    description: str = ""

    def learner_config(self, seed: int, tie_rule: str = "none") -> LearnerConfig:
        """The learner's parameters for a participant whose condition seed is ``seed``.

        Its queries offer only moves that move the robot; Correction and DAM show the primary
        policy (the paper's); the NSE classifier's seed is drawn from ``seed``, so every
        participant has their own (a shared ``ModelCache`` stays valid: its keys hold it).
        """
        return LearnerConfig(budget=self.budget, n_critical=self.n_critical,
                             stopping=self.stopping, delta=self.delta, seed=seed,
                             query_actions="moving", tie_rule=tie_rule)

    def strategy_options(self, betas: Mapping[str, float] | None = None,
                         ranking_ties: bool = True) -> StrategyOptions:
        """The strategy's knobs; ``betas`` are RI's rationality per format (fitted per person)
        and ``ranking_ties`` whether Ranking offers "About the same" (RI's choice model)."""
        return StrategyOptions(n_clusters=self.n_clusters, clustering=self.clustering,
                               utility=self.utility, fixed_format=self.fixed_format,
                               betas=dict(betas or {}), ranking_ties=ranking_ties)


class InstructionPage(_Model):
    """A page of instructions; ``pictures`` shows the renderer's tutorial pictures under it
    (each obstacle up close, a collision, a move that passes over an obstacle)."""

    id: Identifier
    title: Text
    text: Text
    pictures: bool = False


class TrainingSpec(_Model):
    """The training phase: per offered format a tutorial, practice queries, questionnaires.

    ``tutorial`` maps format -> text; offered formats it omits get ``wording.TUTORIALS``.
    ``skippable`` lets participants decline practice prompts (needed for ``response_rate``).
    """

    practice_queries: int = Field(default=4, ge=0)
    skippable: bool = False
    feedback: bool = True
    tutorial: dict[FormatName, Text] = {}
    after_format: AfterFormat = []


class QueriesSpec(_Model):
    """How questions are put to participants.

    ``about_the_same`` offers "About the same" in Ranking; ``tie_labels`` is what such an
    answer teaches the robot: ``none`` (nothing) or ``random`` (the paper's rule for equally
    safe or unsafe pairs: one of the two, at random, is taken as the acceptable one).
    ``highlight_side_effects`` marks a collision in the clips in red (off: the clip shows only
    what physically happens, so the severity is judged by the rules, not read off a colour).
    """

    about_the_same: bool = True
    tie_labels: Literal["none", "random"] = "none"
    highlight_side_effects: bool = False


class PreferenceSpec(_Model):
    """Where the feedback preference model D = <F, psi, C> comes from.

    ``self_report``: psi = the participant's ``format_ratings.psi`` / 100, C = its ``effort``
    (1-7). ``response_rate``: psi = answered / shown practice prompts, C = the effort rating.
    ``fixed``: ``psi`` and ``cost`` as given, for every offered format.
    """

    source: Literal["self_report", "response_rate", "fixed"] = "self_report"
    psi: dict[FormatName, Annotated[float, Field(ge=0, le=1)]] | None = None
    cost: dict[FormatName, Annotated[float, Field(gt=0)]] | None = None


class QuestionnaireSchedule(_Model):
    before_condition: BeforeCondition = []
    after_condition: AfterCondition = []
    closing: Closing = []


class CounterbalancingSpec(_Model):
    """How condition orders are assigned; abandoned participants may be left out of the count."""

    scheme: Literal["latin_square", "permutation", "fixed"] = "latin_square"
    exclude_abandoned: bool = True


class RecruitmentSpec(_Model):
    """Open recruitment links: ``/join/<code>?<id_parameter>=...``.

    ``completion_url`` is the older spelling of ``completion.url`` (still read; a protocol
    giving both must give the same URL).
    """

    id_parameter: Annotated[str, StringConstraints(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$")] = \
        "PROLIFIC_PID"
    completion_url: Annotated[str | None, AfterValidator(_check_url)] = None
    abandon_after_minutes: float = Field(default=60, gt=0)


class CompletionSpec(_Model):
    """The end of the session on a recruitment platform: the done page shows ``code`` (what
    the participant submits to be paid) and, with ``url``, sends them there after
    ``redirect_after_seconds`` (0: only a link). Prolific: ``code`` is the study's completion
    code and ``url`` ``https://app.prolific.com/submissions/complete?cc=<code>``."""

    code: Annotated[str, StringConstraints(pattern=r"^[A-Za-z0-9_-]{1,64}$")] | None = None
    url: Annotated[str | None, AfterValidator(_check_url)] = None
    redirect_after_seconds: float = Field(default=5, ge=0, le=600)


class TLXSpec(_Model):
    """NASA-TLX: the paper's 7-point subscales or the standard 0-100 in steps of 5; raw or
    weighted (the 15 pairwise comparisons, questionnaire ``nasa_tlx_weights``)."""

    scale: Literal[7, 100] = 7
    weighted: bool = False


class Protocol(_Model):
    """A whole study. Build it with :func:`load_protocol` or :func:`protocol_from_dict`.

    ``collect`` names the identifying fields the study explicitly asks for; by default none.
    ``rules`` is the text of the "Rules" panel every tutorial and question shows (what makes a
    move safe, mildly or severely harmful). ``rollout`` shows the learned policy after each
    condition.
    """

    id: Annotated[str, StringConstraints(pattern=r"^[a-z0-9][a-z0-9_-]*$", max_length=80)]
    title: Annotated[Text, StringConstraints(max_length=500)]  # protocol_versions.title
    description: str = ""
    seed: int = Field(default=0, ge=0)
    domain: DomainSpec
    formats: Annotated[list[FormatName], AfterValidator(_unique)] = Field(min_length=1)
    consent: Text
    rules: Text | None = None
    instructions: list[InstructionPage] = []
    training: TrainingSpec = TrainingSpec()
    preferences: PreferenceSpec = PreferenceSpec()
    conditions: list[ConditionSpec] = Field(min_length=1)
    questionnaires: QuestionnaireSchedule = QuestionnaireSchedule()
    queries: QueriesSpec = QueriesSpec()
    rollout: bool = True
    counterbalancing: CounterbalancingSpec = CounterbalancingSpec()
    recruitment: RecruitmentSpec = RecruitmentSpec()
    completion: CompletionSpec = CompletionSpec()
    tlx: TLXSpec = TLXSpec()
    collect: Annotated[list[Identifier], AfterValidator(_unique)] = []

    @model_validator(mode="before")
    @classmethod
    def _default_tutorials(cls, data: Any) -> Any:
        """Give every offered format a tutorial text (the protocol's own, else the default)."""
        if not isinstance(data, Mapping):
            return data
        formats, training = data.get("formats"), data.get("training", {})
        if not isinstance(formats, list) or not isinstance(training, Mapping):
            return data
        tutorial = training.get("tutorial", {})
        if not isinstance(tutorial, Mapping):
            return data
        filled = {f: TUTORIALS[f] for f in formats
                  if isinstance(f, str) and f in TUTORIALS} | tutorial
        return {**data, "training": {**training, "tutorial": filled}}

    @model_validator(mode="before")
    @classmethod
    def _completion_url(cls, data: Any) -> Any:
        """The older ``recruitment.completion_url`` is the completion URL when ``completion``
        gives none."""
        if not isinstance(data, Mapping):
            return data
        recruitment, completion = data.get("recruitment"), data.get("completion", {})
        if not isinstance(recruitment, Mapping) or not isinstance(completion, Mapping):
            return data
        url = recruitment.get("completion_url")
        if not isinstance(url, str) or "url" in completion:
            return data
        try:
            _check_url(url)
        except ValueError:  # reported at recruitment.completion_url
            return data
        return {**data, "completion": {**completion, "url": url}}

    # -- conveniences for the step machine --------------------------------------------------
    @property
    def condition_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.conditions)

    def condition(self, name: str) -> ConditionSpec:
        for c in self.conditions:
            if c.name == name:
                return c
        raise KeyError(f"no condition {name!r}; expected one of {list(self.condition_names)}")

    def condition_orders(self) -> list[tuple[str, ...]]:
        """Every condition order of the counterbalancing scheme (see ``counterbalance``)."""
        return condition_orders(self.condition_names, self.counterbalancing.scheme)


# -- loading ------------------------------------------------------------------------------------
#: What a protocol may be called (its file is ``<name>.yaml``): no paths, no dots.
PROTOCOL_NAME = re.compile(r"[a-z0-9][a-z0-9_-]{0,99}")


def protocol_dirs(extra_dir: str | Path | None = None) -> list[Path]:
    """Where protocols are found by name: ``study_protocols/``, then ``extra_dir``."""
    return [PROTOCOL_DIR] + ([Path(extra_dir)] if extra_dir else [])


def list_protocols(extra_dir: str | Path | None = None) -> list[str]:
    """Names of the protocols in ``study_protocols/`` (and ``extra_dir``), each once."""
    names = {p.stem for d in protocol_dirs(extra_dir) for p in d.glob("*.yaml")
             if PROTOCOL_NAME.fullmatch(p.stem)}
    return sorted(names)


def protocol_path(name: str, extra_dir: str | Path | None = None) -> Path | None:
    """The file of the protocol called ``name`` (the shipped one first), or None."""
    if not PROTOCOL_NAME.fullmatch(name):
        return None
    for folder in protocol_dirs(extra_dir):
        path = folder / f"{name}.yaml"
        if path.is_file():
            return path
    return None


def load_protocol(name_or_path: str | Path) -> Protocol:
    """Load and validate a protocol: a bare name from ``study_protocols/``, or a file path.

    Raises
    ------
    ProtocolError
        If the file is missing or not YAML, or if the protocol has problems (all listed).
    """
    text = str(name_or_path)
    if isinstance(name_or_path, Path) or "/" in text or text.endswith((".yaml", ".yml")):
        path = Path(name_or_path)
    else:
        path = PROTOCOL_DIR / f"{text}.yaml"
        if not path.is_file():
            raise ProtocolError([f"unknown protocol {text!r}; shipped: {list_protocols()}"],
                                source=text)
    source = str(path)
    try:
        raw = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ProtocolError([f"cannot read the file: {exc.strerror}"], source=source) from None
    try:
        data = yaml.load(raw, Loader=StrictLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ProtocolError([yaml_problem(exc)], source=source) from None
    return protocol_from_dict(data, source=source, base_dir=path.parent)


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
    if problems or protocol is None:
        raise ProtocolError(problems, source=source)
    layout = protocol.domain.layout_path(base_dir)
    if layout is not None and layout != protocol.domain.shipped_layout() and str(
            layout) != protocol.domain.layout:  # found next to the protocol: record it fully
        domain = protocol.domain.model_copy(update={"layout": str(layout)})
        protocol = protocol.model_copy(update={"domain": domain})
    return protocol


class StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping (PyYAML keeps the last)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def yaml_problem(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc)
    where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
    return f"not valid YAML: {where}{problem}"


def _pydantic_problems(exc: ValidationError) -> list[str]:
    problems = []
    for error in exc.errors(include_url=False):
        path = ".".join(str(part) for part in error["loc"]) or "protocol"
        message = problem_message(error)
        value = error.get("input")
        if error["type"] not in ("missing", "extra_forbidden", "value_error") and not isinstance(
                value, Mapping | list) and len(repr(value)) <= 60:
            message += f" (got {value!r})"
        problems.append(f"{path}: {message}")
    return problems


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
    first: dict[str, int] = {}
    for i, c in conditions:
        if c.name in first:
            problems.append(f"conditions.{i}.name: duplicate condition name {c.name!r} (also "
                            f"conditions.{first[c.name]})")
        first.setdefault(c.name, i)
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
                     for slot in ("before_condition", "after_condition", "closing")}
    if "tlx" in s and training is not None and "questionnaires" in s:
        problems.extend(_check_tlx(s["tlx"], schedule))
    return problems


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
