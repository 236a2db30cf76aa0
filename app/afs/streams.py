"""Independent random streams: every random component of a run draws from its own spawn key.

A run (a simulated trial, or one participant's condition) has one integer seed. Each component
gets the child ``SeedSequence(seed, spawn_key=(k,))`` with a key ``k`` of its own, fixed here
once for all, so no two components can ever share a stream (``SeedSequence(seed).spawn(2)[0]``
and ``SeedSequence(seed).spawn(3)[0]`` are the same child, which is how a learner and a
simulated human once drew identical numbers). Adding a component means adding a key; the keys of
the others never move, so their streams stay the same.
"""

from __future__ import annotations

import zlib

import numpy as np

#: The spawn key of each component. Never renumber: a key defines its component's stream.
STREAM_KEYS: dict[str, int] = {
    "learner": 0,  # critical states, approval and ranking actions, ties of Eq. 4's argmax
    "prior": 1,  # p's random prior (Alg. 2 l.2)
    # 2 was the learner's own resolution of ties (now resolved where the answer is given,
    # by ``tie_stream``); it stays unused so that no other stream moves.
    "model": 3,  # the NSE classifier's seed
    "clustering": 4,  # KMeans / KCenters seeding (Alg. 1 l.2)
    "hypotheses": 5,  # RI's sample of reward hypotheses
    "human": 6,  # the simulated human
    "calibration": 7,  # the simulated training phase from which RI fits beta
    "evaluation": 8,  # rollouts of the learned policy
    "preferences": 9,  # a simulated participant's own psi and C (``draw_preferences``)
    "participant": 10,  # a simulated study participant's skips and questionnaire answers
}

_SEED_BOUND = 2**31 - 1


def seed_sequence(seed: int, name: str) -> np.random.SeedSequence:
    """The ``SeedSequence`` of component ``name`` of the run with integer ``seed``.

    Parameters
    ----------
    seed : int
        The run's seed (non-negative).
    name : str
        One of :data:`STREAM_KEYS`.

    Returns
    -------
    numpy.random.SeedSequence
    """
    try:
        key = STREAM_KEYS[name]
    except KeyError:
        raise ValueError(f"unknown random stream {name!r}; expected one of "
                         f"{sorted(STREAM_KEYS)}") from None
    return np.random.SeedSequence(int(seed), spawn_key=(key,))


def stream(seed: int, name: str) -> np.random.Generator:
    """A fresh generator on component ``name``'s stream of the run with ``seed``."""
    return np.random.default_rng(seed_sequence(seed, name))


def derived_seed(seed: int, name: str) -> int:
    """An integer seed for a component that takes one (scikit-learn style ``random_state``).

    It is the first draw of the component's stream, so it differs between components and runs.
    """
    return int(stream(seed, name).integers(_SEED_BOUND))


def series_seed(seed: int, series: str, index: int) -> int:
    """The seed of run ``index`` of a named series (a domain's trials, a protocol's simulated
    participants) under the base ``seed``.

    A function of (seed, series name, index) only, so a subset of a series' runs reproduces the
    same runs (common random numbers across the methods that share a trial).
    """
    words = [int(seed), zlib.crc32(series.encode()), int(index)]
    return int(np.random.SeedSequence(words).generate_state(1)[0])


# -- a participant's session ------------------------------------------------------------------
# A participant of a study is a run too: the study's seed and the joining rank give their seed,
# and each random part of their session draws from a stream of its own. These are derived as
# the study server first derived them, so the sessions and results stored since keep meaning
# the same (a new component adds a function here, never a derivation of its own elsewhere).

#: The last entropy word of the stream that resolves a participant's "about the same" answers.
_SESSION_TIES = 7


def participant_seed(study_seed: int, rank: int) -> int:
    """The seed of the study's ``rank``-th participant (0-based, in the order they joined)."""
    return int(np.random.SeedSequence([int(study_seed), int(rank)]).generate_state(1)[0])


def practice_stream(seed: int) -> np.random.Generator:
    """The participant's practice queries (``SeedSequence(seed).spawn(1)[0]``)."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(0,)))


def condition_seed(seed: int, position: int) -> int:
    """The run seed of the learner of the condition at ``position`` of the participant's order."""
    return int(np.random.SeedSequence([int(seed), int(position)]).generate_state(1)[0])


def tie_stream(seed: int, step_id: int) -> np.random.Generator:
    """Resolves a tie the participant answered at step ``step_id`` (the paper's random rule)."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(step_id), _SESSION_TIES]))


def result_stream(seed: int) -> np.random.Generator:
    """A fresh generator for a condition's outcome: its evaluation, and the run shown."""
    return np.random.default_rng(int(seed))


def bot_streams(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """The simulated participant's two generators: its human's answers, its own choices."""
    return np.random.default_rng(int(seed)), np.random.default_rng(int(seed) + 1)
