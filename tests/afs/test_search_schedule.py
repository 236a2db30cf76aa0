"""When the NSE model searches its setting again (``search_growth``) and when it keeps it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.afs.learner import LearnerConfig
from app.afs.nse_model import NSEClassifier, majority_agreement, predict_table
from app.afs.preferences import KINOVA_PREFERENCES
from app.afs.strategies import make_learner, restore_learner

#: All (b, w, h, action) rows of a push-like domain (as in test_nse_model).
GRID = np.array([[b, w, h, a] for b in (0, 1) for w in (0, 1) for h in (0, 1) for a in range(6)])


def _labels(X: np.ndarray) -> np.ndarray:
    pushing_box = (X[:, 0] == 1) & (X[:, 3] < 2)
    return np.where(pushing_box & (X[:, 2] == 1), 2, np.where(pushing_box, 1, 0))


def _examples(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    X = GRID[np.random.default_rng(seed).integers(len(GRID), size=n)]
    return X, _labels(X)


def test_without_a_growth_factor_every_fit_searches() -> None:
    X, y = _examples(120)
    model = NSEClassifier(random_state=1)
    for n in (100, 110, 120):
        model.fit(X[:n], y[:n])
        assert model.searched_ and model.search_results_
    assert model.__dict__.get("search_state_") is None


def test_the_kept_setting_is_refitted_until_the_examples_grow_by_the_factor() -> None:
    X, y = _examples(200)
    model = NSEClassifier(random_state=1, search_growth=1.5)
    model.fit(X[:100], y[:100])
    assert model.searched_
    kept = dict(model.best_params_)
    assert model.search_state_ == {"params": kept, "n_examples": 100}
    for n in (120, 149):  # fewer than 1.5 x 100 examples: no search
        model.fit(X[:n], y[:n])
        assert not model.searched_ and model.search_results_ == ()
        assert model.best_params_ == kept and model.search_state_["n_examples"] == 100
        assert majority_agreement(model, X[:n], y[:n]) == 1.0
    model.fit(X[:150], y[:150])  # 1.5 x 100: searched again
    assert model.searched_ and model.search_state_["n_examples"] == 150


def test_a_kept_fit_is_the_searched_settings_forest_on_the_new_examples() -> None:
    X, y = _examples(140, seed=2)
    warm = NSEClassifier(random_state=4, search_growth=2.0).fit(X[:100], y[:100])
    warm.fit(X, y)
    assert not warm.searched_
    # The same setting as the only candidate of a search on all 140 examples: the same forest.
    only = {name: [value] for name, value in warm.best_params_.items()}
    fresh = NSEClassifier(random_state=4, n_iter=1, param_distributions=only).fit(X, y)
    rows = np.unique(GRID, axis=0)
    np.testing.assert_array_equal(warm.predict(rows), fresh.predict(rows))


def test_a_kept_setting_that_overrules_a_row_is_searched_again() -> None:
    # Labels no forest of depth-1 trees can reproduce: severe where the two features differ
    # (every split leaves a 50:50 leaf, so every row is predicted severe).
    X = np.array([[0, 0], [0, 1], [1, 0], [1, 1]] * 10)
    y = np.where(X[:, 0] != X[:, 1], 2, 0)
    model = NSEClassifier(random_state=0, search_growth=10.0)
    model.search_state_ = {"params": {"n_estimators": 10, "max_depth": 1, "bootstrap": False,
                                      "max_features": None}, "n_examples": 30}
    model.fit(X, y)
    assert model.searched_
    assert model.best_params_.get("max_depth") != 1
    assert majority_agreement(model, X, y) == 1.0


def test_search_growth_must_exceed_one() -> None:
    X, y = _examples(20)
    with pytest.raises(ValueError, match="search_growth"):
        NSEClassifier(search_growth=1.0).fit(X, y)
    with pytest.raises(ValueError, match="search_growth"):
        LearnerConfig(search_growth=0.5)


def test_a_restored_learner_keeps_the_setting_and_refits_the_same_model(delivery) -> None:
    from app.afs.human import SimulatedHuman

    learner = make_learner("afs", delivery, KINOVA_PREFERENCES,
                           LearnerConfig(budget=60, seed=5))
    human = SimulatedHuman(delivery, KINOVA_PREFERENCES, np.random.default_rng(5))
    searched = []
    while not learner.done:
        learner.observe(human.respond(learner.propose().queries))
        searched.append(learner.model.__dict__.get("searched_"))
    assert True in searched and False in searched  # both kinds of fit happened
    state = json.loads(json.dumps(learner.to_state()))
    assert state["model_search"] == learner.model.search_state_
    refitted = restore_learner(delivery, state).trained_model()  # fitted again on restore
    features = delivery.learning_features(learner.config.features)
    np.testing.assert_array_equal(predict_table(refitted, features, delivery.valid_actions),
                                  predict_table(learner.model, features, delivery.valid_actions))
    assert refitted.best_params_ == learner.model.best_params_


def test_a_version_2_state_is_read_and_its_next_fit_searches(delivery) -> None:
    learner = make_learner("afs", delivery, KINOVA_PREFERENCES, LearnerConfig(budget=40, seed=3))
    learner.propose()
    state = json.loads(json.dumps(learner.to_state()))
    state["version"] = 2
    del state["model_search"]
    restored = restore_learner(delivery, state)
    assert restored.model.__dict__.get("search_state_") is None
