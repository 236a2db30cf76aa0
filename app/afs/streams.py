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
    "ties": 2,  # the learner's resolution of "about the same" answers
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
