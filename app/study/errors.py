"""The study engine's errors. Each says what is wrong in a sentence; the web layer gives each
kind one HTTP status (``app/api/errors.py``) and one error body.

=====================  ======  =====================================================
error                  status  when
=====================  ======  =====================================================
NotFoundError          404     an unknown study, participant, token, table or protocol
NotAllowedError        403     a participant who cannot answer now (paused, withdrawn)
ConflictError          409     an action that the current state does not allow
StaleStepError         409     an answer to a step that is not the current one
InvalidError           422     a body or protocol with problems, each at its location
=====================  ======  =====================================================

The engine's ``AnswerError`` (an answer that does not fit its query) is a 422 too.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any


class StudyError(Exception):
    """Base of the study's errors; ``str(error)`` is the sentence a person reads."""


class NotFoundError(StudyError, LookupError):
    """Something named in the request does not exist (HTTP 404)."""


class NotAllowedError(StudyError):
    """The request is understood but may not be carried out for this participant (HTTP 403)."""


class ConflictError(StudyError):
    """The request does not fit the current state (HTTP 409)."""


class StaleStepError(ConflictError):
    """The posted step is not the current one (HTTP 409, with the current step's id)."""

    def __init__(self, current_step_id: int) -> None:
        super().__init__(f"this step is not the current one; the current step is "
                         f"{current_step_id}")
        self.current_step_id = current_step_id


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a request: where (``loc``: ``body``, ``query`` or ``path``, then a
    path into it), what, and which kind of problem (``type``, a short code such as ``missing``
    or ``extra_forbidden``) and, for a body written as text (a protocol's YAML), the line."""

    loc: tuple[str | int, ...]
    msg: str
    type: str = "value_error"
    line: int | None = None

    @property
    def field(self) -> str:
        """The path inside the body, query or path, dotted (``answers.mental``); ``body`` for
        the whole body."""
        inner = self.loc[1:] if self.loc and self.loc[0] in ("body", "query", "path") else self.loc
        return ".".join(str(part) for part in inner) or str(self.loc[0] if self.loc else "body")


class InvalidError(StudyError, ValueError):
    """A request with problems (HTTP 422); ``problems`` lists every one found."""

    def __init__(self, problems: Sequence[Problem]) -> None:
        self.problems = list(problems)
        super().__init__("; ".join(f"{p.field}: {p.msg}" for p in self.problems))

    @classmethod
    def at(cls, field: str, message: str, type: str = "value_error",
           where: str = "body") -> InvalidError:
        """One problem at a dotted ``field`` path inside the body (or the query, the path)."""
        inner = tuple(field.split(".")) if field and field != where else ()
        return cls([Problem((where, *inner), message, type)])


def problem_message(error: Mapping[str, Any]) -> str:
    """The sentence for one pydantic error (the one translation of pydantic's wording: answer
    bodies, request parameters and protocols all read alike)."""
    if error["type"] == "extra_forbidden":
        return "is not a field here (not permitted)"
    if error["type"] == "missing":
        return "is required"
    return str(error["msg"]).removeprefix("Value error, ")


def problems_of(errors: Iterable[Mapping[str, Any]], where: str | None = None) -> list[Problem]:
    """Pydantic's errors as problems, each at ``(where, *loc)`` (``loc`` alone when ``where``
    is None: a request's errors already start with body, query or path)."""
    prefix = () if where is None else (where,)
    return [Problem((*prefix, *e["loc"]), problem_message(e), e["type"]) for e in errors]
