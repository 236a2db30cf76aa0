"""What practice and learning queries share: the query's view, and its answer taken once.

The step machine validates the body once against its format's model (``app.study.bodies``,
named by ``QueryStage.body_model``); :func:`answer_query` has the model build the engine's typed
``Answer`` (action indices, labels; an action must be one of the query's options), resolves a
tie, and makes the record. That one object gives the labels, the stored answer and the record:
JSON body -> body model -> ``Answer`` -> ``ResponseRecord`` (whose ``answer`` is stored as is).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar, Literal

from app.afs.domains.base import TabularMDP
from app.afs.formats import Answer, AnswerError, Query, get_format
from app.afs.streams import tie_stream
from app.study.bodies import FORMAT_BODIES, FormatBody, Skip
from app.study.context import ClipLink, SessionContext
from app.study.errors import InvalidError
from app.study.plan import Stage
from app.study.records import ResponseRecord
from app.study.stages.base import StageKind
from app.study.steps import CellView, QueryView, StateView, StepBase
from app.study.wording import QUESTIONS, TITLES

if TYPE_CHECKING:
    from app.study.bot import ParticipantBot


class QueryStep(StepBase):
    kind: Literal["query"] = "query"
    codebook: ClassVar[str] = "a feedback query (practice or learning)"
    query: QueryView


class QueryStage(StageKind):
    """A stage whose step is a query (practice, learning): a skip or its format's body.

    A subclass says which query the participant is on (``query_of``) and whether it may be
    skipped (``skippable``)."""

    step_model = QueryStep
    answer_models = (Skip, *FORMAT_BODIES.values())

    def query_of(self, ctx: SessionContext, state: Mapping[str, Any], stage: Stage) -> Query:
        raise NotImplementedError

    def skippable(self, ctx: SessionContext) -> bool:
        return True

    def body_model(self, ctx, state, stage, body):
        """A skip (where allowed) or the body of the query's format."""
        if "skip" in body:
            if not self.skippable(ctx):
                raise InvalidError.at("skip", "this query cannot be skipped")
            return Skip
        return FORMAT_BODIES[self.query_of(ctx, state, stage).format]

    def bot_answer(self, step: QueryStep, bot: ParticipantBot) -> dict[str, Any]:
        return bot.answer_query(step.query)


def state_view(mdp: TabularMDP, state: int) -> StateView:
    """The state as a person sees it: its cell and features (plus its id, for tooling)."""
    features = {name: int(v) for name, v in zip(mdp.state_feature_names,
                                                 mdp.state_features[state], strict=True)}
    return StateView(id=int(state), **{**features, **mdp.state_info[state]})


def query_view(ctx: SessionContext, query: Query, skippable: bool,
               iteration: int | None = None) -> QueryView:
    """A query step's ``query`` (what the clip shows for every option, and its address)."""
    mdp, fmt = ctx.mdp, get_format(query.format)
    names = mdp.action_names
    shown = query.action if fmt.shows_robot_action else None
    return QueryView(
        format=query.format, format_title=ctx.gettext(TITLES[query.format]),
        question=ctx.gettext(QUESTIONS[query.format]),
        state=state_view(mdp, query.state),
        action=None if shown is None else names[shown],
        actions=[names[a] for a in query.options],
        outcomes={names[a]: CellView(**mdp.state_info[mdp.intended_next_state(query.state, a)])
                  for a in query.options},
        clips={names[a]: _url(ctx.clips.step(query.state, a,
                                             mdp.intended_next_state(query.state, a)))
               for a in query.options},
        still=ctx.clips.still(query.state), skippable=skippable, iteration=iteration,
        about_the_same=query.format == "ranking" and ctx.protocol.queries.about_the_same)


def _url(link: ClipLink | None) -> str | None:
    return link.url if link else None


def answer_query(ctx: SessionContext, query: Query, body: FormatBody | Skip, stage: Stage,
                 state: Mapping[str, Any], iteration: int | None = None,
                 position: int | None = None) -> tuple[Answer | None, ResponseRecord]:
    """The validated body as its typed answer (None for a skip) and the stored row of it, with
    the labels it writes; ``InvalidError`` when it does not fit the query.

    "About the same" is resolved here, and only here (``FeedbackFormat.answer``), by the
    protocol's ``queries.tie_labels`` with a generator of the participant's seed and the step,
    so the stored answer, its labels and what the learner learns are one and the same.
    """
    mdp, fmt = ctx.mdp, get_format(query.format)
    answer = None
    if not isinstance(body, Skip):
        if getattr(body, "tie", None) and not ctx.protocol.queries.about_the_same:
            raise InvalidError.at("tie", "this study does not offer \"About the same\"")
        try:
            answer = fmt.answer(query, body.to_answer(query, mdp),
                                ctx.protocol.queries.tie_labels,
                                tie_stream(state["seed"], state["step_id"]))
        except AnswerError as exc:
            raise InvalidError.at(exc.field, exc.message) from None
    names = mdp.action_names
    labels = [] if answer is None else fmt.labels(query, answer, mdp)
    return answer, ResponseRecord(
        phase=stage.phase, condition=stage.condition, order_position=position,
        iteration=iteration, format=query.format, state=query.state,
        cell=list(mdp.state_info[query.state]["cell"]),
        action=None if query.action is None else names[query.action],
        options=[names[a] for a in query.options],
        answer=None if answer is None else answer.to_json(mdp),
        labels=[[int(s), names[a], int(label)] for s, a, label in labels])


def stored_answer(ctx: SessionContext, query: Query, data: dict[str, Any] | None
                  ) -> Answer | None:
    """A typed answer read back from the session state (it was validated when posted)."""
    return None if data is None else get_format(query.format).load_answer(data, ctx.mdp)
