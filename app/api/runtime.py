"""The server's process state: per-study contexts, model caches, participant locks, the clock.

One ``Runtime`` lives as long as the app (``app.api.main``); the use cases
(``app.api.service``) and the routes receive it. Nothing here touches the database.
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from app.afs.domains.base import TabularMDP
from app.afs.memo import LRUCache
from app.afs.nse_model import ModelCache
from app.db.models import Participant, Study
from app.render import ClipCache, ClipIndex, render_settings
from app.render.publish import clip_url
from app.study.context import ClipLink, ClipLinks, Picture, SessionContext
from app.study.protocol import Protocol, protocol_from_dict


def now() -> datetime:
    return datetime.now(UTC)


class ParticipantLock:
    """A lock that can be weakly referenced (``threading.Lock`` cannot); ``with`` holds it."""

    __slots__ = ("__weakref__", "_lock")

    def __init__(self) -> None:
        self._lock = threading.Lock()

    def __enter__(self) -> ParticipantLock:
        self._lock.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self._lock.release()


@dataclass
class Runtime:
    """Process-wide state of the server: per-study contexts, model caches and locks.

    Everything kept per study, per domain or per participant is bounded (``AFS_STUDY_CACHE_SIZE``
    studies, ``AFS_MODEL_CACHE_SIZE`` models per domain; a participant's lock only while a request
    holds it), so a server's memory does not grow with the studies and participants it has seen.
    A study whose context was dropped is loaded again from its row on its next request.
    """

    base_url: str = "http://127.0.0.1:8000"
    clip_cache: ClipCache | None = None
    protocol_dir: Path | None = None  # more protocols, by name (AFS_PROTOCOL_DIR)
    study_cache_size: int = 32
    model_cache_size: int = 256
    #: The clips' RenderSettings fields (AFS_CLIP_*), as ``afs-study render`` drew them.
    clip_options: dict[str, int] = field(default_factory=dict)
    #: Where the published clips are (AFS_CLIP_BASE_URL); empty: this server serves them.
    clip_base_url: str = ""
    #: Held only while a request holds the lock: at most one entry per request in flight.
    _locks: weakref.WeakValueDictionary[str, ParticipantLock] = field(
        default_factory=weakref.WeakValueDictionary)
    _guard: threading.Lock = field(default_factory=threading.Lock)

    def __post_init__(self) -> None:
        # study id -> (context, clip index); domain -> the model cache its studies share.
        self._studies = LRUCache(self.study_cache_size)
        self._models = LRUCache(self.study_cache_size)

    def context(self, study: Study) -> SessionContext:
        """The step machine's context of ``study`` (protocol, domain, model cache, clips)."""
        return self._study(study)[0]

    def _study(self, study: Study) -> tuple[SessionContext, ClipIndex | None]:
        with self._guard:  # one load at a time; a participant's request reads without it
            entry = self._studies.get(study.id)
            if entry is None:
                protocol = protocol_from_dict(study.protocol, source=study.protocol_name)
                mdp = protocol.domain.load()
                key = f"{mdp.name}/{mdp.instance}"
                cache = self._models.get(key)
                if cache is None:
                    cache = ModelCache(self.model_cache_size)
                    self._models.put(key, cache)
                index = self._clip_index(protocol, mdp)
                links = clip_links(study.id, mdp, index, self.clip_base_url)
                entry = (SessionContext(protocol, mdp, cache, links), index)
                self._studies.put(study.id, entry)
            return entry

    def _clip_index(self, protocol: Protocol, mdp: TabularMDP) -> ClipIndex | None:
        """Every picture the study can show, if ``afs-study render`` made them all (the
        cache is read once, here; nothing is ever rendered for a request)."""
        if self.clip_cache is None:
            return None
        return self.clip_cache.index(
            mdp, render_settings(protocol.queries.highlight_side_effects, **self.clip_options),
            published=bool(self.clip_base_url))

    def clip_index(self, study: Study) -> ClipIndex | None:
        """The pictures ``study`` may serve (``app.api.routes.clips``)."""
        return self._study(study)[1]

    def participant_context(self, participant: Participant) -> SessionContext:
        """The context of ``participant``'s study, loading the study row only on first use."""
        entry = self._studies.get(participant.study_id)
        return entry[0] if entry is not None else self.context(participant.study)

    @contextmanager
    def participant(self, token: str, load: Callable[[str], Participant | None]
                    ) -> Iterator[tuple[Participant | None, SessionContext | None]]:
        """Hold ``token``'s lock while a request changes its participant: yields the
        participant ``load`` finds (it locks the row: ``crud.lock_participant``) and its study's
        context, or ``(None, None)`` when there is none. The database stays with the caller.

        The lock serialises one participant's requests within this process (SQLite has no row
        lock). The registry keeps a lock only while some request holds a reference to it, so
        tokens that open no session (or participants deleted since) leave nothing behind."""
        with self._guard:
            lock = self._locks.get(token)
            if lock is None:
                lock = self._locks[token] = ParticipantLock()
        with lock:
            participant = load(token)
            yield participant, (None if participant is None
                                else self.participant_context(participant))

    def participant_url(self, participant: Participant) -> str:
        return f"{self.base_url}/s/{participant.token}"

    def join_url(self, study: Study) -> str:
        parameter = self.context(study).protocol.recruitment.id_parameter
        return f"{self.base_url}/join/{study.code}?{parameter}=..."


def clip_links(study_id: int, mdp: TabularMDP, index: ClipIndex | None,
               base_url: str = "") -> ClipLinks:
    """The addresses of a study's pictures, as the step machine gets them (plain data): in the
    object store at ``base_url`` those published there, on this server the others."""
    if index is None:
        return ClipLinks()

    def url(name: str) -> str:
        return (base_url and clip_url(base_url, index.published, name)) \
            or f"/clips/{study_id}/{name}"

    steps = {(s, mdp.action_index(a), n): ClipLink(url(c.name), c.duration_ms, url(c.still))
             for (s, a, n), c in index.outcomes.items()}
    return ClipLinks(steps=steps, stills={s: url(name) for s, name in index.stills.items()},
                     tutorial=tuple(Picture(url(t.name), t.caption, t.duration_ms)
                                    for t in index.tutorial), sides=dict(index.sides))


def iso(moment: datetime) -> str:
    return (moment if moment.tzinfo else moment.replace(tzinfo=UTC)).isoformat()
