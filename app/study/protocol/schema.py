"""The protocol's models: every section and field, each with the checks it can make alone."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    Field,
    PrivateAttr,
    StringConstraints,
    model_validator,
)

from app.afs.domains import load_domain
from app.afs.domains.base import TabularMDP
from app.afs.domains.grid import build_grid_domain
from app.afs.learner import LearnerConfig
from app.afs.memo import memoised
from app.afs.strategies import StrategyOptions
from app.resources import resource_dir
from app.study.counterbalance import condition_orders
from app.study.i18n import DEFAULT_LANGUAGE, check_language, gettext_for
from app.study.protocol.custom import CustomQuestionnaire
from app.study.protocol.fields import (
    AfterCondition,
    AfterConsent,
    AfterFormat,
    BeforeCondition,
    Closing,
    DomainName,
    FormatName,
    Identifier,
    StrategyName,
    StrictModel,
    Text,
    check_clustering,
    check_url,
    unique_names,
)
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


# -- the sections -------------------------------------------------------------------------------
def shipped_layouts() -> frozenset[str]:
    """The file names of the delivery layouts shipped in ``app/afs/data/delivery``."""
    folder = resources.files("app.afs").joinpath("data", "delivery")
    return frozenset(p.name for p in folder.iterdir() if p.name.endswith(".yaml"))


class DomainSpec(StrictModel):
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


class ConditionSpec(StrictModel):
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
    clustering: Annotated[str, AfterValidator(check_clustering)] = "kmeans"
    stopping: Literal["budget", "kld"] = "budget"
    delta: float = Field(default=0.1, ge=0)
    fixed_format: FormatName = "dam"
    utility: Literal["paper", "numerator", "normalized"] = "paper"
    description: str = ""

    def learner_config(self, seed: int) -> LearnerConfig:
        """The learner's parameters for a participant whose condition seed is ``seed``.

        Its queries offer only moves that move the robot; Correction and DAM show the primary
        policy (the paper's); the NSE classifier's seed is drawn from ``seed``, so every
        participant has their own (a shared ``ModelCache`` stays valid: its keys hold it).
        """
        return LearnerConfig(budget=self.budget, n_critical=self.n_critical,
                             stopping=self.stopping, delta=self.delta, seed=seed,
                             query_actions="moving")

    def strategy_options(self, betas: Mapping[str, float] | None = None,
                         ranking_ties: bool = True) -> StrategyOptions:
        """The strategy's knobs; ``betas`` are RI's rationality per format (fitted per person)
        and ``ranking_ties`` whether Ranking offers "About the same" (RI's choice model)."""
        return StrategyOptions(n_clusters=self.n_clusters, clustering=self.clustering,
                               utility=self.utility, fixed_format=self.fixed_format,
                               betas=dict(betas or {}), ranking_ties=ranking_ties)


class InstructionPage(StrictModel):
    """A page of instructions; ``pictures`` shows the renderer's tutorial pictures under it
    (each obstacle up close, a collision, a move that passes over an obstacle)."""

    id: Identifier
    title: Text
    text: Text
    pictures: bool = False


class TrainingSpec(StrictModel):
    """The training phase: per offered format a tutorial, practice queries, questionnaires.

    ``tutorial`` maps format -> text; offered formats it omits get ``wording.TUTORIALS``.
    ``skippable`` lets participants decline practice prompts (needed for ``response_rate``).
    """

    practice_queries: int = Field(default=4, ge=0)
    skippable: bool = False
    feedback: bool = True
    tutorial: dict[FormatName, Text] = {}
    after_format: AfterFormat = []


class QueriesSpec(StrictModel):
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


class PreferenceSpec(StrictModel):
    """Where the feedback preference model D = <F, psi, C> comes from.

    ``self_report``: psi = the participant's ``format_ratings.psi`` / 100, C = its ``effort``
    (1-7). ``response_rate``: psi = answered / shown practice prompts, C = the effort rating.
    ``fixed``: ``psi`` and ``cost`` as given, for every offered format.
    """

    source: Literal["self_report", "response_rate", "fixed"] = "self_report"
    psi: dict[FormatName, Annotated[float, Field(ge=0, le=1)]] | None = None
    cost: dict[FormatName, Annotated[float, Field(gt=0)]] | None = None


class QuestionnaireSchedule(StrictModel):
    after_consent: AfterConsent = []
    before_condition: BeforeCondition = []
    after_condition: AfterCondition = []
    closing: Closing = []


class CounterbalancingSpec(StrictModel):
    """How condition orders are assigned; abandoned participants may be left out of the count."""

    scheme: Literal["latin_square", "permutation", "fixed"] = "latin_square"
    exclude_abandoned: bool = True


class RecruitmentSpec(StrictModel):
    """Open recruitment links: ``/join/<code>?<id_parameter>=...``.

    ``completion_url`` is the older spelling of ``completion.url`` (still read; a protocol
    giving both must give the same URL).
    """

    id_parameter: Annotated[str, StringConstraints(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$")] = \
        "PROLIFIC_PID"
    completion_url: Annotated[str | None, AfterValidator(check_url)] = None
    abandon_after_minutes: float = Field(default=60, gt=0)
    #: A session not finished this long after its first step ends as timed out (None: never).
    time_limit_minutes: float | None = Field(default=None, gt=0)
    #: Join-link parameters kept with the external ID (exported only in the private export).
    #: Each name is checked against the others and the participant columns at its own path
    #: (``app.study.protocol.checks``).
    keep_parameters: Annotated[list[Annotated[str, StringConstraints(
        pattern=r"^[A-Za-z_][A-Za-z0-9_]*$", max_length=60)]],
        Field(max_length=10)] = ["STUDY_ID", "SESSION_ID"]


CompletionCode = Annotated[str, StringConstraints(pattern=r"^[A-Za-z0-9_-]{1,64}$")]


class OutcomeCompletion(StrictModel):
    """What a session that ended another way than completed shows: its code and URL."""

    code: CompletionCode | None = None
    url: Annotated[str | None, AfterValidator(check_url)] = None


class ScreeningSpec(StrictModel):
    """``screen_out_after``: the session ends as screened out after this many failed attention
    checks (None: never; failures are only recorded)."""

    screen_out_after: int | None = Field(default=None, ge=1)


class CompletionSpec(StrictModel):
    """The end of the session on a recruitment platform: the done page shows ``code`` (what
    the participant submits to be paid) and, with ``url``, sends them there after
    ``redirect_after_seconds`` (0: only a link). Prolific: ``code`` is the study's completion
    code and ``url`` ``https://app.prolific.com/submissions/complete?cc=<code>``."""

    code: CompletionCode | None = None
    url: Annotated[str | None, AfterValidator(check_url)] = None
    redirect_after_seconds: float = Field(default=5, ge=0, le=600)
    no_consent: OutcomeCompletion = OutcomeCompletion()
    screened_out: OutcomeCompletion = OutcomeCompletion()
    timed_out: OutcomeCompletion = OutcomeCompletion()

    def of(self, outcome: str) -> tuple[str | None, str | None]:
        """The code and URL of ``outcome`` (``completed`` or one of the others)."""
        if outcome == "completed":
            return self.code, self.url
        other: OutcomeCompletion = getattr(self, outcome)
        return other.code, other.url


class TLXSpec(StrictModel):
    """NASA-TLX: the paper's 7-point subscales or the standard 0-100 in steps of 5; raw or
    weighted (the 15 pairwise comparisons, questionnaire ``nasa_tlx_weights``)."""

    scale: Literal[7, 100] = 7
    weighted: bool = False


class Protocol(StrictModel):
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
    formats: Annotated[list[FormatName], AfterValidator(unique_names)] = Field(min_length=1)
    consent: Text
    rules: Text | None = None
    instructions: list[InstructionPage] = []
    training: TrainingSpec = TrainingSpec()
    preferences: PreferenceSpec = PreferenceSpec()
    conditions: list[ConditionSpec] = Field(min_length=1)
    custom_questionnaires: list[CustomQuestionnaire] = Field(default=[], max_length=50)
    questionnaires: QuestionnaireSchedule = QuestionnaireSchedule()
    screening: ScreeningSpec = ScreeningSpec()
    queries: QueriesSpec = QueriesSpec()
    rollout: bool = True
    counterbalancing: CounterbalancingSpec = CounterbalancingSpec()
    recruitment: RecruitmentSpec = RecruitmentSpec()
    completion: CompletionSpec = CompletionSpec()
    tlx: TLXSpec = TLXSpec()
    collect: Annotated[list[Identifier], AfterValidator(unique_names)] = []
    #: The participant pages' language (a BCP 47 tag whose language has a catalogue); the
    #: protocol's own texts are shown as written.
    language: Annotated[str, AfterValidator(check_language)] = DEFAULT_LANGUAGE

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
        language = data.get("language", DEFAULT_LANGUAGE)
        try:
            _ = gettext_for(check_language(language))
        except ValueError:  # the field's own check reports it
            _ = gettext_for(DEFAULT_LANGUAGE)
        filled = {f: _(TUTORIALS[f]) for f in formats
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
            check_url(url)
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
