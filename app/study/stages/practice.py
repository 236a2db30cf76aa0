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
    answer_query,
    query_view,
)


def practice_query(state, stage) -> Query:
    return Query.from_dict(state["practice"][stage.format][stage.index])


class PracticeStage(QueryStage):
    name = "practice"

    def view(self, ctx, state, stage, common):
        return QueryStep(**common, query=query_view(ctx, practice_query(state, stage),
                                                    self.skippable(ctx)))

    def query_of(self, ctx, state, stage):
        return practice_query(state, stage)

    def skippable(self, ctx):
        return ctx.protocol.training.skippable

    def answer(self, ctx, state, stage, body):
        query = practice_query(state, stage)
        answer, record = answer_query(ctx, query, body, stage, state)
        state["practice_answers"][stage.format].append(record.answer)
        verdict = judge(ctx.mdp, query, answer, ctx.protocol.queries.about_the_same)
        return Turn([replace(record, matches_rules=verdict.matches)])
