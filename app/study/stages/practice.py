"""A practice query of the training phase: the participant answers queries of one format whose
answers only calibrate (the preference model, RI's rationality); no robot learns from them."""

from __future__ import annotations

from dataclasses import replace

from app.afs.formats import Query
from app.study.explain import judge
from app.study.stages.base import Turn
from app.study.stages.query import (
    QueryStage,
    QueryStep,
    parse_answer,
    query_body_model,
    query_view,
    response_record,
)


def practice_query(state, stage) -> Query:
    return Query.from_dict(state["practice"][stage.format][stage.index])


class PracticeStage(QueryStage):
    name = "practice"

    def view(self, ctx, state, stage, common):
        skippable = ctx.protocol.training.skippable
        return QueryStep(**common, query=query_view(ctx, practice_query(state, stage),
                                                    skippable))

    def body_model(self, ctx, state, stage, body):
        return query_body_model(practice_query(state, stage), body,
                                ctx.protocol.training.skippable)

    def answer(self, ctx, state, stage, body):
        query = practice_query(state, stage)
        answer = parse_answer(ctx, query, body, state)
        state["practice_answers"][stage.format].append(
            None if answer is None else answer.to_json(ctx.mdp))
        verdict = judge(ctx.mdp, query, answer, ctx.protocol.queries.about_the_same)
        record = response_record(ctx, query, answer, stage, iteration=None, position=None)
        return Turn([replace(record, matches_rules=verdict.matches)])
