"""Request and response bodies at the edge of the API."""

from __future__ import annotations

from pydantic import BaseModel, Field


class StudyCreate(BaseModel):
    protocol: str = Field(description="name of a protocol in study_protocols/ (e.g. "
                                      "kinova_delivery)")


class StudyPublic(BaseModel):
    id: int
    code: str
    protocol: str
    closed: bool


class ParticipantsCreate(BaseModel):
    count: int = Field(default=1, ge=1, le=1000)
    label: str | None = Field(default=None, max_length=200)


class ParticipantPublic(BaseModel):
    id: int
    token: str
    url: str
    label: str | None
    condition_order: list[str]
