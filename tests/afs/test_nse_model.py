"""The NSE classifier: examples with their multiplicity, exact search, exact caching."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.ensemble import RandomForestClassifier
from sklearn.exceptions import NotFittedError

from app.afs import model_search
from app.afs.domains import DOMAIN_NAMES, load_domain
from app.afs.forest import FittedForest, forest_predict, forest_recipe, unique_rows
from app.afs.labels import Label, highest_score_label
from app.afs.learner import LearnerConfig
from app.afs.nse_model import (
    DEFAULT_N_ITER,
    DEFAULT_PARAM_DISTRIBUTIONS,
    FALLBACK_PARAMS,
    PURE_TREES_SPACE,
    ModelCache,
    NSEClassifier,
    majority_agreement,
    predict_table,
    weighted_training_set,
)
from app.afs.preferences import KINOVA_PREFERENCES, SIMULATION_PREFERENCES
from app.afs.simulation import HumanSpec
from app.afs.strategies import make_learner
from app.afs.streams import stream

#: All (b, w, h, action) rows of a push-like domain: three binary features, six actions.
GRID = np.array([[b, w, h, a] for b in (0, 1) for w in (0, 1) for h in (0, 1) for a in range(6)])


def _true_label(X: np.ndarray) -> np.ndarray:
    """Severe when pushing (a < 2) a box onto h, mild when pushing a box elsewhere."""
    pushing_box = (X[:, 0] == 1) & (X[:, 3] < 2)
    return np.where(pushing_box & (X[:, 2] == 1), 2, np.where(pushing_box, 1, 0))


def _sklearn_predict(model, X: np.ndarray) -> np.ndarray:
    """A scikit-learn classifier's prediction under the NSE model's tie rule."""
    return highest_score_label(model.predict_proba(X), model.classes_)


def _sample(rng: np.random.Generator, n: int, noise: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    X = GRID[rng.integers(len(GRID), size=n)]
    y = _true_label(X)
    flip = rng.random(n) < noise
    y[flip] = rng.integers(0, 3, size=int(flip.sum()))
    return X, y


def test_the_default_search_samples_distinct_settings_that_score_differently() -> None:
    sizes = [len(v) for v in DEFAULT_PARAM_DISTRIBUTIONS.values()]
    assert int(np.prod(sizes)) > DEFAULT_N_ITER
    X, y = _sample(np.random.default_rng(0), 300, noise=0.3)
    model = NSEClassifier().fit(X, y)
    tried = {tuple(sorted(p.items(), key=str)) for p, _ in model.search_results_}
    assert len(tried) == DEFAULT_N_ITER
    scores = [score for _, score in model.search_results_]
    assert len(set(np.round(scores, 9))) > 1  # the candidates are not all the same model
    assert model.best_params_ == _expected_winner(model)


def _expected_winner(model: NSEClassifier) -> dict:
    """Of the candidates that fit the most training rows, the first of lowest CV MSE."""
    assert len(model.search_fits_) == len(model.search_results_)
    fits = [-1.0 if fit is None else fit for fit in model.search_fits_]
    fitting = [r for r, fit in zip(model.search_results_, fits, strict=True)
               if fit == max(fits)]
    skipped = [r for r, fit in zip(model.search_results_, model.search_fits_, strict=True)
               if fit is None]
    winner = min(fitting, key=lambda r: r[1])
    # a candidate's fit is left out only behind one of lower MSE that fits every row
    assert not skipped or (max(fits) == 1.0 and min(r[1] for r in skipped) >= winner[1])
    return winner[0]


def test_a_candidate_that_cannot_fit_a_tied_row_does_not_win_on_its_cv_score() -> None:
    # Demo-Action Mismatch in push (features box, wrapped, hazard): each query about an
    # unwrapped box labels the demonstrated wrap safe and the robot's move severe, so the
    # rows (1, 0, h) hold as many of one as of the other; elsewhere mismatches add false
    # "severe" labels to mostly safe rows. The counts are those of a 400-budget run.
    pairs = [((0, 0, 0), 0, 219), ((0, 0, 0), 2, 60), ((0, 0, 1), 0, 90), ((0, 0, 1), 2, 36),
             ((1, 0, 0), 0, 124), ((1, 0, 0), 2, 124), ((1, 0, 1), 0, 68), ((1, 0, 1), 2, 68),
             ((1, 1, 0), 0, 165), ((1, 1, 0), 2, 66), ((1, 1, 1), 0, 94), ((1, 1, 1), 2, 37)]
    X = np.array([row for row, _, _ in pairs])
    y = np.array([label for _, label, _ in pairs])
    counts = np.array([n for _, _, n in pairs])
    model = NSEClassifier(random_state=0).fit(X, y, sample_weight=counts)
    # a stump scores a lower CV MSE here (the folds' artefact) but calls the box safe
    lowest_mse = min(model.search_results_, key=lambda r: r[1])
    assert lowest_mse[0]["max_depth"] == 1
    assert model.search_fits_[model.search_results_.index(lowest_mse)] < 1.0
    assert model.best_params_ == _expected_winner(model) != lowest_mse[0]
    assert majority_agreement(model, X, y, counts) == 1.0
    unwrapped = np.array([[1, 0, 0], [1, 0, 1]])
    np.testing.assert_array_equal(model.predict(unwrapped), [Label.SEVERE, Label.SEVERE])


def test_leaf_shares_are_scikit_learns_forests() -> None:
    rng = np.random.default_rng(21)
    for params in ({"n_estimators": 6, "min_weight_fraction_leaf": 0.05},
                   {"n_estimators": 3, "min_weight_fraction_leaf": 0.1, "bootstrap": False,
                    "max_depth": 1, "max_features": None}):
        for columns in ([0, 1, 2], [0, 1, 2, 3]):
            X, y = _sample(rng, int(rng.integers(20, 200)), noise=0.4)
            rows, labels, counts = weighted_training_set(X[:, columns], y)
            expected = RandomForestClassifier(**params, random_state=4).fit(
                np.repeat(rows, counts, axis=0), np.repeat(labels, counts))
            np.testing.assert_array_equal(
                forest_predict(forest_recipe(params), 4, rows, labels, GRID[:, columns],
                               counts=counts), _sklearn_predict(expected, GRID[:, columns]))


def test_fit_returns_self_and_learns_the_rule() -> None:
    X, y = _sample(np.random.default_rng(0), 300)
    model = NSEClassifier()
    assert model.fit(X, y) is model
    assert model.search_results_ and model.best_params_.keys() >= {"n_estimators", "bootstrap"}
    assert set(model.classes_) == {0, 1, 2}
    pred = model.predict(GRID)
    assert pred.dtype == np.int64 and set(np.unique(pred)) <= {0, 1, 2}
    assert (pred == _true_label(GRID)).mean() >= 0.9


def test_multiplicity_decides_a_contradicted_row() -> None:
    # The row "moving an unwrapped box" labelled severe 64 times and safe 7 times (issue 14).
    row = np.array([[1, 0, 0, 3]])
    others = GRID[GRID[:, 0] == 0]
    X = np.vstack([np.repeat(row, 71, axis=0), others])
    y = np.concatenate([[2] * 64 + [0] * 7, np.zeros(len(others), dtype=int)])
    assert NSEClassifier().fit(X, y).predict(row)[0] == Label.SEVERE
    flipped = np.concatenate([[0] * 64 + [2] * 7, np.zeros(len(others), dtype=int)])
    assert NSEClassifier().fit(X, flipped).predict(row)[0] == Label.SAFE


def test_integer_sample_weights_are_repetitions() -> None:
    rng = np.random.default_rng(1)
    X, y = _sample(rng, 60, noise=0.3)
    counts = rng.integers(1, 6, size=len(X))
    weighted = NSEClassifier(random_state=4).fit(X, y, sample_weight=counts)
    repeated = NSEClassifier(random_state=4).fit(np.repeat(X, counts, axis=0),
                                                  np.repeat(y, counts))
    assert weighted.best_params_ == repeated.best_params_
    np.testing.assert_array_equal(weighted.predict(GRID), repeated.predict(GRID))
    assert weighted.n_examples_ == counts.sum()


def test_search_picks_the_setting_with_lowest_cv_mse() -> None:
    X, y = _sample(np.random.default_rng(1), 200, noise=0.1)
    space = {**DEFAULT_PARAM_DISTRIBUTIONS, "max_depth": [None, 1, 2]}
    model = NSEClassifier(n_iter=10, param_distributions=space).fit(X, y)
    assert len(model.search_results_) == 10
    mses = [mse for _, mse in model.search_results_]
    assert model.best_params_ == _expected_winner(model)
    assert min(mses) < max(mses)  # the sign matters: the winner is not the worst setting
    winner_mse = dict((repr(p), m) for p, m in model.search_results_)[repr(model.best_params_)]
    assert winner_mse < max(mses)


def test_fit_depends_only_on_the_multiset_of_examples() -> None:
    rng = np.random.default_rng(2)
    X, y = _sample(rng, 250, noise=0.2)
    perm = rng.permutation(len(X))
    a = NSEClassifier().fit(X, y)
    b = NSEClassifier().fit(X[perm], y[perm])
    assert a.best_params_ == b.best_params_
    np.testing.assert_array_equal(a.predict(GRID), b.predict(GRID))
    np.testing.assert_array_equal(
        a.estimator_.predict_proba(GRID), b.estimator_.predict_proba(GRID)
    )


def test_same_seed_same_model_other_seed_may_differ() -> None:
    X, y = _sample(np.random.default_rng(3), 150, noise=0.3)
    first = NSEClassifier(random_state=5).fit(X, y)
    again = NSEClassifier(random_state=5).fit(X, y)
    np.testing.assert_array_equal(first.predict(GRID), again.predict(GRID))
    assert first.search_results_ == again.search_results_
    others = [NSEClassifier(random_state=s).fit(X, y).search_results_ for s in range(6, 10)]
    assert any(r != first.search_results_ for r in others)


def test_cache_never_changes_predictions_on_a_growing_training_set() -> None:
    rng = np.random.default_rng(4)
    cached = NSEClassifier(cache=ModelCache())
    uncached = NSEClassifier(cache=ModelCache(maxsize=0))
    X = np.empty((0, 4), dtype=int)
    y = np.empty(0, dtype=int)
    for step in range(30):
        if step % 5 != 4:  # every fifth step refits the same set, shuffled
            X_new, y_new = _sample(rng, int(rng.integers(1, 12)), noise=0.05)
            X, y = np.vstack([X, X_new]), np.concatenate([y, y_new])
        perm = rng.permutation(len(y))
        cached.fit(X[perm], y[perm])
        uncached.fit(X, y)
        np.testing.assert_array_equal(cached.predict(GRID), uncached.predict(GRID))
        assert cached.best_params_ == uncached.best_params_
    assert cached.cache.info().hits > 0
    assert uncached.cache.info().hits == 0 and uncached.cache.info().size == 0


def test_a_refit_is_a_cache_hit_only_for_the_same_multiset() -> None:
    X, y = _sample(np.random.default_rng(5), 120)
    model = NSEClassifier().fit(X, y)
    assert not model.cache_hit_
    first_forest = model.estimator_
    model.fit(X[::-1], y[::-1])
    assert model.cache_hit_ and model.estimator_ is first_forest
    # One example more is another training set.
    model.fit(np.vstack([X, X[:1]]), np.concatenate([y, y[:1]]))
    assert not model.cache_hit_


def test_a_shared_cache_serves_two_classifiers_and_is_bounded() -> None:
    rng = np.random.default_rng(6)
    shared = ModelCache(maxsize=3)
    X, y = _sample(rng, 80, noise=0.3)
    a = NSEClassifier(cache=shared).fit(X, y)
    b = NSEClassifier(cache=shared).fit(X, y)
    assert b.cache_hit_ and b.estimator_ is a.estimator_
    for n in (60, 70, 90, 100):
        a.fit(*_sample(rng, n, noise=0.3))
    assert shared.info().size <= 3
    assert set(clone(a).get_params()) == {"n_iter", "cv", "param_distributions",
                                          "random_state", "cache", "search_growth"}


def test_weighted_training_set_counts_each_row_and_label() -> None:
    X = np.array([[0, 1], [0, 1], [0, 1], [1, 1], [1, 1], [2, 0]])
    y = np.array([0, 0, 2, 0, 1, 2])
    rows, labels, counts = weighted_training_set(X, y)
    np.testing.assert_array_equal(rows, [[0, 1], [0, 1], [1, 1], [1, 1], [2, 0]])
    np.testing.assert_array_equal(labels, [0, 2, 0, 1, 2])
    np.testing.assert_array_equal(counts, [2, 1, 1, 1, 1])
    _, _, weighted = weighted_training_set(X, y, np.array([1, 1, 0, 3, 1, 1]))
    np.testing.assert_array_equal(weighted, [2, 3, 1, 1])  # the zero count is dropped


def test_majority_agreement_takes_the_more_severe_label_of_a_tie() -> None:
    X = np.array([[0], [0], [0], [1], [1], [2]])
    y = np.array([2, 2, 0, 0, 1, 1])

    class Constant:
        def __init__(self, label: int) -> None:
            self.label = label

        def predict(self, rows):
            return np.full(len(rows), self.label)

    # Row 0: majority 2; row 1: tie 0/1, its label is 1 (the more severe); row 2: label 1.
    assert majority_agreement(Constant(0), X, y) == 0.0
    assert majority_agreement(Constant(1), X, y) == pytest.approx(2 / 3)
    assert majority_agreement(Constant(2), X, y) == pytest.approx(1 / 3)


def test_a_tied_row_is_predicted_as_the_more_severe_label() -> None:
    """Issue 21: 119 safe and 119 severe labels on one row (push) were predicted safe."""
    X = np.array([[1, 0, 1]] * 238 + [[0, 0, 0]] * 50 + [[1, 1, 1]] * 30)
    y = np.array([0] * 119 + [2] * 119 + [0] * 50 + [1] * 30)
    # fully grown trees without bootstrap see the tie itself (a bootstrap sample breaks it)
    space = {**PURE_TREES_SPACE, "bootstrap": [False]}
    model = NSEClassifier(param_distributions=space, random_state=3).fit(X, y)
    assert model.predict(np.array([[1, 0, 1], [0, 0, 0], [1, 1, 1]])).tolist() == [2, 0, 1]
    assert majority_agreement(model, X, y) == 1.0  # training and prediction, one rule
    # the rule decides exact ties only: one more safe label makes the row safe
    X1, y1 = np.vstack([X, [[1, 0, 1]]]), np.append(y, 0)
    refit = NSEClassifier(param_distributions=space, random_state=3).fit(X1, y1)
    assert refit.predict(np.array([[1, 0, 1]]))[0] == 0


def test_the_tie_rule_is_one_function_of_label_weights() -> None:
    scores = np.array([[0.5, 0.0, 0.5], [0.2, 0.4, 0.4], [0.6, 0.3, 0.1], [0.5, 0.5, 0.0]])
    assert highest_score_label(scores, np.arange(3)).tolist() == [2, 2, 0, 1]
    assert highest_score_label(scores[:, :2], np.array([0, 2])).tolist() == [0, 2, 0, 2]


def test_predict_broadcasts_unique_rows_back() -> None:
    rng = np.random.default_rng(7)
    model = NSEClassifier().fit(*_sample(rng, 200, noise=0.2))
    X_query = GRID[rng.integers(len(GRID), size=500)]
    np.testing.assert_array_equal(model.predict(X_query), _sklearn_predict(model.estimator_,
                                                                           X_query))
    assert model.predict(np.empty((0, 4), dtype=int)).shape == (0,)


def test_single_class_and_tiny_sets_are_handled() -> None:
    only_safe = NSEClassifier().fit(GRID[:7], np.zeros(7, dtype=int))
    assert only_safe.best_params_ == {} and not only_safe.search_results_
    np.testing.assert_array_equal(only_safe.predict(GRID), np.zeros(len(GRID)))
    only_mild = NSEClassifier().fit(GRID[:3], np.ones(3, dtype=int))
    np.testing.assert_array_equal(only_mild.predict(GRID), np.ones(len(GRID)))
    # Two examples < cv = 3 folds: no search, the fallback forest fits them exactly.
    tiny = NSEClassifier().fit(GRID[[0, 6]], np.array([0, 2]))
    assert tiny.best_params_ == FALLBACK_PARAMS and not tiny.search_results_
    np.testing.assert_array_equal(tiny.predict(GRID[[0, 6]]), [0, 2])


def test_unfitted_model_refuses_to_predict() -> None:
    with pytest.raises(NotFittedError):
        NSEClassifier().predict(GRID)


def test_fit_validates_inputs() -> None:
    with pytest.raises(ValueError, match="codes"):
        NSEClassifier().fit(GRID[:4], np.array([0, 1, 3, 0]))
    with pytest.raises(ValueError, match="integer"):
        NSEClassifier().fit(GRID[:4] + 0.5, np.zeros(4, dtype=int))
    with pytest.raises(ValueError, match="entries"):
        NSEClassifier().fit(GRID[:4], np.zeros(3, dtype=int))
    with pytest.raises(ValueError, match="sample_weight"):
        NSEClassifier().fit(GRID[:4], np.zeros(4, dtype=int), sample_weight=[1, -1, 1, 1])
    model = NSEClassifier().fit(GRID[:6].astype(float), np.array([0, 1, 2, 0, 1, 2]))
    with pytest.raises(ValueError, match="features"):
        model.predict(GRID[:, :3])


def test_predict_table_labels_every_valid_pair_and_invalid_ones_safe() -> None:
    rng = np.random.default_rng(8)
    model = NSEClassifier().fit(*_sample(rng, 300))
    n_states = 40
    sa = GRID[rng.integers(len(GRID), size=(n_states, 6))]
    valid = rng.random((n_states, 6)) < 0.7
    table = predict_table(model, sa, valid)
    assert table.shape == (n_states, 6)
    assert (table[~valid] == Label.SAFE).all()
    np.testing.assert_array_equal(table[valid], model.predict(sa[valid]))
    np.testing.assert_array_equal(predict_table(None, sa, valid), np.zeros((n_states, 6)))
    with pytest.raises(ValueError, match="sa_features"):
        predict_table(model, sa[:, :, 0], valid)


@pytest.mark.parametrize("fast_trees", [True, False])
def test_the_search_is_exactly_scikit_learns_search_on_the_examples(fast_trees,
                                                                     monkeypatch) -> None:
    from app.afs import forest

    if not fast_trees:  # the public per-tree path, used when the builder check fails
        monkeypatch.setattr(forest, "fast_trees_available", lambda: False)
    else:
        assert forest.fast_trees_available()
    rng = np.random.default_rng(9)
    space = {**DEFAULT_PARAM_DISTRIBUTIONS, "max_features": ["sqrt", None, 2],
             "max_depth": [None, 1, 2], "n_estimators": [3, 6]}
    for k in range(10):
        columns = [0, 1, 2, 3] if k % 2 else [0, 1, 2]  # with and without the action
        X, y = _sample(rng, int(rng.integers(4, 250)), noise=0.3)
        rows, labels, counts = weighted_training_set(X[:, columns], y)
        seeds = [int(s) for s in rng.integers(2**31 - 1, size=3)]
        n_iter = 3 + k % 6
        fast = model_search.randomized_search(rows, labels, counts, space, n_iter, 3, *seeds)
        reference = model_search.sklearn_randomized_search(rows, labels, counts, space,
                                                           n_iter, 3, *seeds)
        assert fast == reference


def test_settings_the_weights_cannot_reproduce_go_through_scikit_learn(monkeypatch) -> None:
    called = []
    monkeypatch.setattr(model_search, "sklearn_randomized_search",
                        lambda *a: called.append(a) or ({"n_estimators": 3}, ()))
    X, y = _sample(np.random.default_rng(10), 60, noise=0.2)
    rows, labels, counts = weighted_training_set(X, y)
    space = {**DEFAULT_PARAM_DISTRIBUTIONS, "min_samples_leaf": [1, 2]}
    model_search.randomized_search(rows, labels, counts, space, 4, 3, 1, 2, 3)
    assert called


def test_forests_on_weighted_rows_equal_forests_on_the_examples() -> None:
    rng = np.random.default_rng(11)
    for params in ({"n_estimators": 7}, {"n_estimators": 4, "bootstrap": False,
                                         "max_features": None, "criterion": "entropy"},
                   {"n_estimators": 5, "max_depth": 2}, {"n_estimators": 6,
                                                         "max_features": None},
                   {"n_estimators": 3, "ccp_alpha": 0.01}):
        for columns in ([0, 1, 2], [0, 1, 2, 3]):
            X, y = _sample(rng, int(rng.integers(8, 120)), noise=0.4)
            rows, labels, counts = weighted_training_set(X[:, columns], y)
            expected = _sklearn_predict(RandomForestClassifier(**params, random_state=3).fit(
                np.repeat(rows, counts, axis=0), np.repeat(labels, counts)),
                GRID[:, columns])  # GRID holds rows the forest has not seen, too
            recipe = forest_recipe(params)
            assert recipe is not None
            np.testing.assert_array_equal(
                forest_predict(recipe, 3, rows, labels, GRID[:, columns], counts=counts),
                expected)
    assert forest_recipe({"max_samples": 0.5}) is None  # not reproduced: sklearn's search runs


def test_a_pure_forest_predicts_its_rows_without_building_a_tree() -> None:
    X, y = _sample(np.random.default_rng(12), 200, noise=0.2)
    rows, labels, counts = weighted_training_set(X, y)
    recipe = forest_recipe({"n_estimators": 10, "bootstrap": False, "max_features": None})
    forest = FittedForest(recipe, 5, rows, labels, counts=counts)
    forest.predict(np.unique(rows, axis=0))
    assert not forest._trees  # the rows' label fractions are the trees' probabilities
    unseen = GRID[~np.isin(np.arange(len(GRID)), [i for i, r in enumerate(GRID.tolist())
                                                  if r in rows.tolist()])]
    if len(unseen):
        forest.predict(unseen)
        assert forest._trees  # a row no tree has seen needs the trees


def test_unique_rows_is_numpys_unique_on_rows() -> None:
    rng = np.random.default_rng(13)
    for _ in range(50):
        X = rng.integers(0, rng.integers(1, 9), size=(int(rng.integers(1, 300)),
                                                      int(rng.integers(1, 7))))
        if rng.random() < 0.2:
            X[0, 0] = -3  # negative values take numpy's path
        rows, inverse = unique_rows(X)
        expected, expected_inverse = np.unique(X, axis=0, return_inverse=True)
        np.testing.assert_array_equal(rows, expected)
        np.testing.assert_array_equal(inverse, expected_inverse.reshape(-1))


def test_predictions_come_from_the_same_forest_as_estimator() -> None:
    rng = np.random.default_rng(14)
    for n in (40, 120, 300):
        model = NSEClassifier().fit(*_sample(rng, n, noise=0.3))
        np.testing.assert_array_equal(model.predict(GRID), _sklearn_predict(model.estimator_,
                                                                            GRID))


@pytest.mark.parametrize("domain", DOMAIN_NAMES)
def test_fitted_models_reproduce_the_majority_label_of_their_training_rows(domain) -> None:
    """Fully grown trees give every training row its label; the search mostly does.

    The searched space also holds depth-1 trees and leaf shares, which merge rows; by the
    paper's MSE on the label codes a row with mostly mild labels predicted severe costs 1 per
    example, so such a model can win (navigation: one final model of three fits 2 of 3 rows).
    """
    mdp = load_domain(domain)
    prefs = KINOVA_PREFERENCES if domain == "delivery" else SIMULATION_PREFERENCES
    shares: dict[str, list[float]] = {"pure": [], "searched": []}
    for space, fits in shares.items():
        for seed in range(3):
            learner = make_learner("afs", mdp, prefs, LearnerConfig(budget=200, seed=seed,
                                                                    query_actions="all"))
            if space == "pure":
                learner.model.param_distributions = PURE_TREES_SPACE
            human = HumanSpec().make(mdp, prefs, stream(seed, "human"))
            while not learner.done:
                batch = learner.propose()
                if learner.observe(human.respond(batch.queries))["received"]:
                    fits.append(majority_agreement(learner.model,
                                                   learner.features[learner.observed],
                                                   learner.p[learner.observed]))
            if space == "pure":
                assert fits[-1] >= 0.95  # the final model of every run
    assert np.mean(shares["pure"]) >= 0.95  # and every fit, pooled
    assert np.mean(shares["searched"]) >= 0.9  # measured 0.94-1.00 per domain
