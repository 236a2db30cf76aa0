"""The participant's step API: one token, one session, nothing else.

``GET .../step`` returns the current step; ``POST .../step/{step_id}`` answers it and returns the
next. Which body a step takes depends on the step, so the body is read as JSON and validated by
the step machine against the current step's model; the documentation lists every body.
"""

from __future__ import annotations

import time
from typing import Annotated, Any

from fastapi import APIRouter, Body, Path

from app.api import observability, service
from app.api.deps import RuntimeDep, SessionDep
from app.api.errors import responses
from app.study.stages import ANSWER_MODELS, Step

router = APIRouter(prefix="/api/session", tags=["participant"])

Token = Annotated[str, Path(description="the participant's token (a token that opens no "
                                        "session is a 404, whatever its form)")]
StepId = Annotated[int, Path(ge=1, le=1_000_000, description="the id of the step answered")]

#: The request body as documented: one of the answer models (which one, the step says).
ANSWER_BODY = {"content": {"application/json": {"schema": {
    "oneOf": [{"$ref": f"#/components/schemas/{m.__name__}"} for m in ANSWER_MODELS]}}},
    "required": True}


@router.get("/{token}/step", responses=responses(403, 404, 422))
def get_step(token: Token, db: SessionDep, runtime: RuntimeDep) -> Step:
    """The step the participant is on (403, with a sentence to show, when paused or
    withdrawn)."""
    return service.get_step(db, runtime, token)


@router.post("/{token}/step/{step_id}", responses=responses(400, 403, 404, 409, 413, 422),
             openapi_extra={"requestBody": ANSWER_BODY})
def post_step(token: Token, step_id: StepId, db: SessionDep, runtime: RuntimeDep,
              body: Annotated[Any, Body(include_in_schema=False)]) -> Step:
    """Answer the current step (the body its kind or format takes); returns the next step.

    Re-posting the answer that was accepted returns the same step and writes nothing; an answer
    to another step is a 409 with ``current_step_id``; a bad answer is a 422 naming each field
    and changes nothing.
    """
    start = time.perf_counter()
    outcome = service.post_step(db, runtime, token, step_id, body)
    observability.observe_answer(outcome.records, time.perf_counter() - start)
    return outcome.step
