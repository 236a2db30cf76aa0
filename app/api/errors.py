"""Errors in one place: the domain's errors mapped to HTTP, with one error body for all.

Every error response is an :class:`ErrorBody`: ``detail`` says what is wrong in a sentence;
``errors`` lists each problem of a 422 at its location; a stale step (409) also carries
``current_step_id``. Routes document the statuses they can answer with ``responses(...)``.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI, Request, status
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match

from app.afs.formats import AnswerError
from app.study.errors import (
    ConflictError,
    InvalidError,
    NotAllowedError,
    NotFoundError,
    Problem,
    StaleStepError,
    StudyError,
    problems_of,
)
from app.study.protocol import ProtocolError
from app.study.protocol_source import split_problem


class ErrorItem(BaseModel):
    loc: list[str | int] = Field(description="where the problem is: body, query or path, then "
                                             "the path inside it")
    field: str = Field(description="the path inside the body, query or path, dotted")
    msg: str
    type: str
    line: int | None = Field(default=None, description="the line of a body written as text "
                                                       "(a protocol's YAML) where the problem is")


class ErrorBody(BaseModel):
    detail: str = Field(description="what is wrong, in a sentence")
    errors: list[ErrorItem] = Field(default_factory=list,
                                    description="each problem of a 422, at its location")
    current_step_id: int | None = Field(default=None, description="a stale step (409): the "
                                                                  "participant's current step")


_DESCRIPTIONS = {
    400: "The request body could not be read (it is not UTF-8 JSON)",
    401: "The admin token is required",
    403: "Not allowed: a wrong admin token, or a participant who cannot answer now",
    404: "Not found",
    409: "Conflicts with the current state",
    413: "The request body is too large",
    415: "The request body is not of a media type this route takes",
    422: "The request has problems, each listed at its location",
    429: "Too many requests; try again later",
    503: "Not available now; try again after Retry-After seconds",
}


def responses(*codes: int) -> dict[int | str, dict[str, Any]]:
    """The ``responses=`` of a route that can answer with these error statuses."""
    return {code: {"model": ErrorBody, "description": _DESCRIPTIONS[code]} for code in codes}


def error_response(status_code: int, detail: str, problems: list[Problem] | None = None,
                   headers: dict[str, str] | None = None, **extra: Any) -> JSONResponse:
    body = ErrorBody(detail=detail, errors=[ErrorItem(loc=list(p.loc), field=p.field,
                                                      msg=p.msg, type=p.type, line=p.line)
                                            for p in problems or []], **extra)
    return JSONResponse(body.model_dump(exclude_none=True), status_code=status_code,
                        headers=headers)


def status_of(error: StudyError) -> int:
    """The HTTP status of a study error."""
    if isinstance(error, NotFoundError):
        return status.HTTP_404_NOT_FOUND
    if isinstance(error, NotAllowedError):
        return status.HTTP_403_FORBIDDEN
    if isinstance(error, ConflictError):
        return status.HTTP_409_CONFLICT
    return status.HTTP_422_UNPROCESSABLE_CONTENT


def _study_error(request: Request, exc: StudyError) -> JSONResponse:
    if isinstance(exc, InvalidError):
        return _invalid(exc.problems)
    extra = {"current_step_id": exc.current_step_id} if isinstance(exc, StaleStepError) else {}
    return error_response(status_of(exc), str(exc), **extra)


def _invalid(problems: list[Problem]) -> JSONResponse:
    n = len(problems)
    summary = "; ".join(f"{p.field}: {p.msg}" for p in problems[:5])
    more = f" (and {n - 5} more)" if n > 5 else ""
    return error_response(status.HTTP_422_UNPROCESSABLE_CONTENT,
                          f"{n} problem{'s' if n != 1 else ''}: {summary}{more}", problems)


def _answer_error(request: Request, exc: AnswerError) -> JSONResponse:
    return _invalid(InvalidError.at(exc.field, exc.message).problems)


def _protocol_error(request: Request, exc: ProtocolError) -> JSONResponse:
    """A protocol (named in the body's ``protocol``) with problems, each at its field path."""
    problems = []
    for text in exc.problems:
        path, message = split_problem(text)
        problems.append(Problem(("body", "protocol", *path), message))
    return _invalid(problems)


def _request_validation(request: Request, exc: RequestValidationError) -> JSONResponse:
    return _invalid(problems_of(exc.errors()))


def _http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
    headers = dict(exc.headers or {})
    if exc.status_code == status.HTTP_405_METHOD_NOT_ALLOWED:
        headers["Allow"] = ", ".join(_allowed_methods(request))
    return error_response(exc.status_code, str(exc.detail), headers=headers or None)


def _allowed_methods(request: Request) -> list[str]:
    """Every method some route of the app takes at this path (Starlette's own 405 names only
    those of the first route that matches the path)."""
    methods: set[str] = set()
    for route in request.app.router.routes:
        match, _ = route.matches(request.scope)
        if match != Match.NONE:
            methods |= set(getattr(route, "methods", None) or ())
    return sorted(methods)


def install(app: FastAPI) -> None:
    """Register the handlers on ``app``."""
    app.add_exception_handler(StudyError, _study_error)
    app.add_exception_handler(AnswerError, _answer_error)
    app.add_exception_handler(ProtocolError, _protocol_error)
    app.add_exception_handler(RequestValidationError, _request_validation)
    app.add_exception_handler(StarletteHTTPException, _http_error)
