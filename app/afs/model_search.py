"""The NSE model's hyperparameter search: randomized search, 3-fold CV, lowest MSE (paper).

The training examples are the labelled (s, a) pairs, one example each; their feature rows repeat
(a few binary features for hundreds of pairs). They are held as distinct (row, label) pairs with
their multiplicities, and every computation here is the one scikit-learn does on the expanded
examples:

``RandomizedSearchCV(RandomForestClassifier(random_state=forest_seed), space, n_iter=n_iter,
scoring=tie_rule_neg_mse, cv=KFold(cv, shuffle=True, random_state=cv_seed),
refit=False, random_state=search_seed).fit(X_expanded, y_expanded)``

where ``tie_rule_neg_mse`` is ``neg_mean_squared_error`` of predictions whose exact ties go to
the more severe label (``app.afs.labels.highest_score_label``, the model's one tie rule)

(same candidates, folds over the examples, forests, scores and winner; ``tests/afs`` checks
it). Folding over examples, not over distinct rows, is what makes the search reward a model
that reproduces what it was told: a row's examples fall into every fold, so a test fold asks
for the labels the training folds gave that row.

Each fold's forest is built by :mod:`app.afs.forest` on the fold's distinct pairs weighted by
their counts, which is exact and needs no per-tree cloning or validation. Candidates that are
the same forest on a fold (a ``max_depth`` above the deepest split the fold's rows allow) are
fitted once.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping
from typing import Any

import numpy as np
from sklearn import config_context
from sklearn.ensemble import RandomForestClassifier
from sklearn.model_selection import KFold, ParameterSampler, RandomizedSearchCV

from app.afs.forest import (
    FittedForest,
    ForestRecipe,
    TrainingSet,
    forest_recipe,
    weights_are_exact,
)
from app.afs.labels import highest_score_label
from app.afs.memo import LRUCache, register

SearchResults = tuple[tuple[dict[str, Any], float], ...]


def randomized_search(X: np.ndarray, y: np.ndarray, counts: np.ndarray,
                      space: Mapping[str, Any], n_iter: int, cv: int, search_seed: int,
                      cv_seed: int, forest_seed: int) -> tuple[dict[str, Any], SearchResults]:
    """Forest parameters of lowest mean CV mean-squared error, and every candidate's score.

    Parameters
    ----------
    X, y : ndarray
        Distinct (row, label) pairs in canonical order (see ``nse_model.weighted_training_set``).
    counts : ndarray of int
        Multiplicity of each pair: the expanded examples are ``np.repeat`` of the pairs.
    space : mapping
        Lists of values per forest parameter (``ParameterSampler`` semantics).
    n_iter, cv : int
        Candidates sampled and folds.
    search_seed, cv_seed, forest_seed : int
        Seeds of the candidate sampler, the fold shuffle and every forest.

    Returns
    -------
    (dict, tuple of (dict, float))
        The winner (first of the lowest mean MSE, as ``RandomizedSearchCV`` ranks), and each
        candidate with its mean MSE.
    """
    candidates = sampled_candidates(space, n_iter, search_seed)
    recipes = [forest_recipe(params) for params in candidates]
    if any(recipe is None or not weights_are_exact(recipe) for recipe in recipes):
        # settings the shortcut does not reproduce
        return sklearn_randomized_search(X, y, counts, space, n_iter, cv, search_seed,
                                         cv_seed, forest_seed)
    examples = np.repeat(np.arange(len(X)), counts)
    folds = KFold(n_splits=cv, shuffle=True, random_state=cv_seed).split(examples)
    scores = np.empty((len(candidates), cv))
    scratch = np.random.RandomState(0)
    for j, (train, test) in enumerate(folds):
        train_pairs = examples[train]
        train_counts = np.bincount(train_pairs, minlength=len(X))
        present = np.flatnonzero(train_counts)
        position = np.full(len(X), -1)
        position[present] = np.arange(len(present))
        test_counts = np.bincount(examples[test], minlength=len(X))
        tested = np.flatnonzero(test_counts)  # the pairs the fold's score depends on
        data = TrainingSet(X[present], y[present], train_counts[present],
                           position[train_pairs])
        fitted: dict[Hashable, np.ndarray] = {}
        for i, recipe in enumerate(recipes):
            effective = _effective_recipe(recipe, data.depth_bound)
            key = _recipe_key(effective)
            if key not in fitted:
                fitted[key] = FittedForest(effective, forest_seed, scratch=scratch,
                                           data=data).predict(X[tested])
            errors = (y[tested] - fitted[key]) ** 2
            # -MSE of the fold's examples, summed exactly per pair (integer errors and counts).
            scores[i, j] = -float(np.sum(test_counts[tested] * errors)) / float(len(test))
    means = np.average(scores, axis=1)
    best = int(np.argmax(means))  # RandomizedSearchCV: rank 1 = highest -MSE, first on ties
    return dict(candidates[best]), tuple(zip(candidates, (-means).tolist(), strict=True))


def sklearn_randomized_search(X: np.ndarray, y: np.ndarray, counts: np.ndarray,
                              space: Mapping[str, Any], n_iter: int, cv: int, search_seed: int,
                              cv_seed: int, forest_seed: int
                              ) -> tuple[dict[str, Any], SearchResults]:
    """The reference computation of :func:`randomized_search`: scikit-learn on the examples."""
    X_expanded, y_expanded = np.repeat(X, counts, axis=0), np.repeat(y, counts)
    search = RandomizedSearchCV(
        RandomForestClassifier(random_state=forest_seed), space, n_iter=n_iter,
        scoring=tie_rule_neg_mse,  # max of -MSE: the LOWEST error wins (paper)
        cv=KFold(n_splits=cv, shuffle=True, random_state=cv_seed),
        refit=False, random_state=search_seed)
    with config_context(assume_finite=True):
        search.fit(X_expanded, y_expanded)
    return dict(search.best_params_), tuple(zip(
        search.cv_results_["params"], (-search.cv_results_["mean_test_score"]).tolist(),
        strict=True))


def tie_rule_neg_mse(estimator: Any, X: np.ndarray, y: np.ndarray) -> float:
    """scikit-learn's ``neg_mean_squared_error`` of the predictions under the model's tie rule."""
    predicted = highest_score_label(estimator.predict_proba(X), estimator.classes_)
    return -float(np.mean((y - predicted) ** 2))


def sampled_candidates(space: Mapping[str, Any], n_iter: int, seed: int) -> list[dict]:
    """``list(ParameterSampler(space, n_iter, random_state=seed))``, memoised.

    A learner's search seed is the same at every fit, so its candidates are sampled once.
    """
    key = space_key(space)
    if key is None:
        return list(ParameterSampler(space, n_iter, random_state=seed))
    sampled, _ = _CANDIDATES.get_or_compute(
        (key, n_iter, seed), lambda: tuple(ParameterSampler(space, n_iter, random_state=seed)))
    return [dict(c) for c in sampled]


#: Keyed by a learner's search seed (one per participant), hence bounded.
_CANDIDATES = register("participants", LRUCache(256))
_PRIMITIVES = (type(None), bool, int, float, str)


def space_key(space: Any) -> Hashable | None:
    """Exact hashable description of a search space of plain lists, else None (no caching)."""
    if not isinstance(space, Mapping):
        return None
    items = []
    for name, values in sorted(space.items()):
        if not isinstance(values, list | tuple) or not all(
                type(v) in _PRIMITIVES for v in values):
            return None
        items.append((name, tuple((type(v).__name__, repr(v)) for v in values)))
    return tuple(items)


def _effective_recipe(recipe: ForestRecipe, bound: int) -> ForestRecipe:
    """The same forest with ``max_depth=None`` when the depth limit can never bind.

    A limit above ``bound`` never stops a node (no node is that deep), so the builder takes the
    same steps, random draws included, as without it.
    """
    depth = recipe.tree_params.get("max_depth")
    if depth is None or depth <= bound:
        return recipe
    return recipe._replace(tree_params={**recipe.tree_params, "max_depth": None})


def _recipe_key(recipe: ForestRecipe) -> Hashable:
    return (recipe.n_estimators, recipe.bootstrap,
            tuple(sorted((k, repr(v)) for k, v in recipe.tree_params.items())))
