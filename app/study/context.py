"""What the step machine needs besides a participant's state: the study's protocol and domain,
the model cache its learners share, and the addresses of its pre-rendered clips (as data)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from app.afs.domains.base import TabularMDP
from app.afs.nse_model import ModelCache
from app.study.i18n import Gettext, gettext_for
from app.study.plan import Stage, session_outline
from app.study.protocol import Protocol


@dataclass(frozen=True)
class ClipLink:
    """One move's clip: its address, how long it plays, and a still of where it ends."""

    url: str
    duration_ms: int
    still: str | None = None


@dataclass(frozen=True)
class Picture:
    """A tutorial picture (a clip, or a still when ``duration_ms`` is 0) with its caption."""

    url: str
    caption: str
    duration_ms: int = 0


@dataclass(frozen=True)
class ClipLinks:
    """Where the study's pre-rendered pictures are served; nothing here looks at a disk.

    ``steps`` maps a step (state, action index, next state) to its clip, ``stills`` a state
    to its still, ``tutorial`` holds the tutorial's pictures, ``sides`` the corner of the
    pictures where each side of a board seen at an angle lies (the page names it there).
    Either a study has every picture or none (``app.render``'s index is all or nothing):
    without them, the page draws the grid itself, for every question alike.
    """

    steps: Mapping[tuple[int, int, int], ClipLink] = field(default_factory=dict)
    stills: Mapping[int, str] = field(default_factory=dict)
    tutorial: tuple[Picture, ...] = ()
    sides: Mapping[str, str] = field(default_factory=dict)

    def step(self, state: int, action: int, next_state: int) -> ClipLink | None:
        return self.steps.get((state, action, next_state))

    def still(self, state: int) -> str | None:
        return self.stills.get(state)


@dataclass
class SessionContext:
    """One study's fixed parts, shared by all its participants' steps."""

    protocol: Protocol
    mdp: TabularMDP
    model_cache: ModelCache | None = None
    clips: ClipLinks = field(default_factory=ClipLinks)

    def __post_init__(self) -> None:
        self._outlines: dict[tuple[str, ...], list[Stage]] = {}

    def outline(self, order: Sequence[str]) -> list[Stage]:
        """The stages of a session with condition ``order`` (computed once per order)."""
        key = tuple(order)
        if key not in self._outlines:
            self._outlines[key] = session_outline(self.protocol, list(order))
        return self._outlines[key]

    @property
    def gettext(self) -> Gettext:
        """The participant pages' translation (the protocol's ``language``)."""
        return gettext_for(self.protocol.language)
