"""Independent random streams: no two components of a run share one."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from app.afs.learner import LearnerConfig
from app.afs.preferences import KINOVA_PREFERENCES
from app.afs.strategies import make_learner
from app.afs.streams import STREAM_KEYS, derived_seed, seed_sequence, stream


@pytest.mark.parametrize("seed", [0, 7, 123])
def test_every_component_has_its_own_first_draws(seed):
    first = {name: stream(seed, name).random(4).tolist() for name in STREAM_KEYS}
    for a, b in itertools.combinations(STREAM_KEYS, 2):
        assert first[a] != first[b], (a, b)
    seeds = {name: derived_seed(seed, name) for name in STREAM_KEYS}
    assert len(set(seeds.values())) == len(seeds)
    # The old correlation: spawn(2)[0] (learner) and spawn(3)[0] (human) were one stream.
    old = np.random.SeedSequence(seed)
    assert np.random.default_rng(old.spawn(2)[0]).random() == \
        np.random.default_rng(np.random.SeedSequence(seed).spawn(3)[0]).random()
    assert stream(seed, "learner").random() != stream(seed, "human").random()


def test_a_stream_is_the_same_whenever_it_is_asked_for():
    assert stream(5, "prior").integers(1000, size=8).tolist() == \
        stream(5, "prior").integers(1000, size=8).tolist()
    assert seed_sequence(5, "prior").spawn_key == (STREAM_KEYS["prior"],)
    with pytest.raises(ValueError, match="stream"):
        stream(5, "weather")


@pytest.mark.parametrize("seed", [0, 7, 123])
def test_a_learners_components_draw_from_different_streams(delivery, seed):
    learner = make_learner("afs", delivery, KINOVA_PREFERENCES, LearnerConfig(seed=seed))
    assert stream(seed, "learner").random() != stream(seed, "prior").random()
    human = stream(seed, "human")
    assert learner.rng.random() != human.random()
    # The NSE model's and the clustering's seeds are per run, not one for every trial.
    assert learner.model.random_state == derived_seed(seed, "model")
    assert learner.state_selector.random_state == derived_seed(seed, "clustering")
    other = make_learner("afs", delivery, KINOVA_PREFERENCES, LearnerConfig(seed=seed + 1))
    assert other.model.random_state != learner.model.random_state
    fixed = make_learner("afs", delivery, KINOVA_PREFERENCES,
                         LearnerConfig(seed=seed, model_seed=11))
    assert fixed.model.random_state == 11
