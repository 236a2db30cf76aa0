"""Settings of the study server, from environment variables (prefix ``AFS_``)."""

from __future__ import annotations

import secrets
from functools import lru_cache
from pathlib import Path
from typing import Literal, NamedTuple

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

#: An admin token shorter than this is accepted, with a warning at start (a generated one has
#: 43 characters).
MIN_ADMIN_TOKEN_LENGTH = 32


class AdminToken(NamedTuple):
    token: str
    generated: bool  # made just now (the only time it is printed)
    kept_in: str  # where it comes from: the variable or the file


class Settings(BaseSettings):
    """``AFS_DATABASE_URL``, ``AFS_ADMIN_TOKEN``, ``AFS_DATA_DIR``, ``AFS_BASE_URL``,
    ``AFS_PROTOCOL_DIR`` (a folder of more protocols, found by name after the shipped ones),
    ``AFS_MAX_BODY_BYTES`` (the largest request body taken; a protocol may be up to 256 KiB),
    and the limits and cookie settings of the internet-facing side (see the README).

    The bounds of what a server process keeps in memory (each a count of entries): studies'
    contexts and their domains' model caches (``AFS_STUDY_CACHE_SIZE``), fitted models and
    predictions per domain (``AFS_MODEL_CACHE_SIZE``), loaded domains and their plans
    (``AFS_DOMAIN_CACHE_SIZE``), per-participant memos such as tree seeds
    (``AFS_PARTICIPANT_CACHE_SIZE``). The robot clips' size and motion frames
    (``AFS_CLIP_WIDTH``, ``AFS_CLIP_HEIGHT``, ``AFS_CLIP_MOVE_FRAMES``). ``AFS_RESOURCE_DIR``
    (read by ``app.resources``, which the protocol loader uses too) names a folder holding
    migrations/, frontend/ and study_protocols/ in place of the packaged ones.
    """

    model_config = SettingsConfigDict(env_prefix="AFS_")

    data_dir: Path = Path("var")
    database_url: str = ""  # default: SQLite file in data_dir
    admin_token: str = ""  # default: generated once and kept in data_dir/admin_token
    base_url: str = "http://127.0.0.1:8000"
    protocol_dir: Path | None = None
    #: An answer is well under 1 KiB; larger bodies are a 413 before they are read.
    max_body_bytes: int = Field(default=64 * 1024, ge=1024)
    # The console's sign-in: how long a session lasts, whether its cookie is Secure (unset:
    # when the request came over https), and how many sign-ins a client address may try.
    console_session_hours: float = Field(default=12, gt=0, le=24 * 365)
    cookie_secure: bool | None = None
    signin_per_minute: int = Field(default=10, ge=0)
    # Proxies whose X-Forwarded-For/-Proto are believed: addresses or networks, comma
    # separated ("127.0.0.1", "10.0.0.0/8"); "*" trusts every peer. Default: none.
    trusted_proxies: str = ""
    # New participants through a recruitment link (0: no limit), per client address per hour
    # and per study per minute.
    join_per_address_per_hour: int = Field(default=30, ge=0)
    join_per_study_per_minute: int = Field(default=60, ge=0)
    # A study's context is ~0.3 MB; a model entry ~10 KB (fitted forest and its predictions),
    # and a session makes ~70 of them that no other session reuses, so a few hundred per
    # domain only need to cover the rounds in flight.
    study_cache_size: int = Field(default=32, ge=1)
    model_cache_size: int = Field(default=256, ge=0)
    domain_cache_size: int = Field(default=32, ge=1)
    participant_cache_size: int = Field(default=256, ge=0)
    # Beyond one host (README, "Deploying on two machines"): each server process's database
    # pool (PostgreSQL), how long a connection attempt and a wait for a pooled connection may
    # take, the shared store of the rate limits (unset: the database), the log's format
    # ("text" or "json", one object per line with its request id).
    db_pool_size: int = Field(default=5, ge=1)
    db_max_overflow: int = Field(default=5, ge=0)
    db_connect_timeout: int = Field(default=5, ge=1)
    db_pool_timeout: float = Field(default=10, gt=0)
    redis_url: str = ""
    log_format: Literal["text", "json"] = "text"
    # Robot clips: frame size and frames of motion per move (RenderSettings' width, height and
    # move_frames; the defaults are its defaults). ``afs-study render`` draws clips so and a
    # server looks for clips so: both are part of every clip's name. Smaller clips with fewer
    # frames render much faster (the browser tests use 160 x 120 with 2 frames).
    clip_width: int = Field(default=640, ge=16, le=4096)
    clip_height: int = Field(default=480, ge=16, le=4096)
    clip_move_frames: int = Field(default=11, ge=1, le=50)
    # Where the participant pages load the clips from instead of this server: an object store
    # or a CDN holding what ``afs-study render --publish`` wrote (README, "Clips from an object
    # store or a CDN"); unset, the server serves them itself.
    clip_base_url: str = Field(default="", pattern=r"^(https?://[^\s?#]+|/[^\s?#]*)?$")

    def clip_options(self) -> dict[str, int]:
        """The clip settings as ``RenderSettings`` fields (for ``render_settings``)."""
        return {"width": self.clip_width, "height": self.clip_height,
                "move_frames": self.clip_move_frames}

    def resolved_database_url(self) -> str:
        if self.database_url:
            return self.database_url
        self.data_dir.mkdir(parents=True, exist_ok=True)
        return f"sqlite:///{(self.data_dir / 'afs-study.db').resolve()}"

    def resolved_admin_token(self) -> AdminToken:
        """The admin token, whether it was generated just now, and where it is kept."""
        if self.admin_token:
            return AdminToken(self.admin_token, False, "AFS_ADMIN_TOKEN")
        path = self.data_dir / "admin_token"
        if path.exists():
            return AdminToken(path.read_text().strip(), False, str(path))
        self.data_dir.mkdir(parents=True, exist_ok=True)
        token = secrets.token_urlsafe(32)
        path.write_text(token + "\n")
        path.chmod(0o600)
        return AdminToken(token, True, str(path))


def weak_admin_token_warning(token: str) -> str | None:
    """What to warn about at start when the admin token is short (None: nothing)."""
    if len(token) >= MIN_ADMIN_TOKEN_LENGTH:
        return None
    return (f"the admin token has {len(token)} characters; anyone who guesses it controls the "
            f"studies. Use one of at least {MIN_ADMIN_TOKEN_LENGTH} random characters (unset "
            f"AFS_ADMIN_TOKEN to have one generated).")


@lru_cache
def get_settings() -> Settings:
    return Settings()
