"""Random-forest predictions for the NSE model's cross-validation, fast and exact.

The randomized search of ``nse_model`` fits a dozen small forests per training set, on a few
dozen rows. scikit-learn's per-tree overhead (cloning, parameter and target validation) is then
almost all of the time, so :class:`FittedForest` repeats what
``RandomForestClassifier(random_state=seed).fit(X, y)`` does, step by step, with the same trees,
and predicts as its ``predict`` does:

* labels encoded as 0..k-1 and features as float32, as the forest does before building;
* one ``randint`` of a ``RandomState(seed)`` per tree as that tree's seed, and with bootstrap
  the sample drawn from the tree's seed, passed as sample counts;
* each tree built by scikit-learn's own Cython builder (criterion, best splitter, depth-first
  builder), with the parameter values ``DecisionTreeClassifier._fit`` derives;
* the class of highest mean tree probability.

The direct use of the builder is checked once per process against
``DecisionTreeClassifier._fit`` (:func:`fast_trees_available`); if the installed scikit-learn
builds differently, or anything fails, trees go through ``DecisionTreeClassifier._fit``, which
is slower but needs no such check. ``tests/afs/test_nse_model.py`` compares whole searches with
``RandomizedSearchCV``.
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping
from functools import cache, lru_cache
from typing import Any, NamedTuple

import numpy as np
from sklearn.ensemble import RandomForestClassifier
from sklearn.tree import DecisionTreeClassifier

_INT32_MAX = np.iinfo(np.int32).max  # scikit-learn's bound for per-tree seeds and max_depth


class ForestRecipe(NamedTuple):
    """How a ``RandomForestClassifier`` builds its trees."""

    n_estimators: int
    bootstrap: bool
    tree_params: Mapping[str, Any]


def forest_recipe(params: Mapping[str, Any]) -> ForestRecipe | None:
    """The recipe of ``RandomForestClassifier(**params)``, or None if not reproduced here.

    Tree parameters are the forest's ``estimator_params`` with the forest's defaults (e.g.
    ``max_features="sqrt"``); options that change the sampling or the weights are not reproduced.
    """
    forest = RandomForestClassifier(**params)
    if (forest.max_samples is not None or forest.class_weight is not None or forest.oob_score
            or forest.warm_start):
        return None
    tree_params = {p: getattr(forest, p) for p in forest.estimator_params if p != "random_state"}
    return ForestRecipe(int(forest.n_estimators), bool(forest.bootstrap), tree_params)


class FittedForest:
    """The trees of ``RandomForestClassifier(**params, random_state=seed).fit(X, y)``.

    ``predict`` gives that forest's predictions; see the module docstring for the steps.
    ``scratch`` is a RandomState to re-seed for each tree (any state; creating one costs about
    0.1 ms, so a caller fitting many forests passes one in).
    """

    def __init__(self, recipe: ForestRecipe, seed: int, X: np.ndarray, y: np.ndarray,
                 scratch: np.random.RandomState | None = None) -> None:
        self.classes_, y_encoded = np.unique(y, return_inverse=True)
        self._trees: list[Any] = []  # sklearn Tree objects, or fitted DecisionTreeClassifiers
        if len(self.classes_) == 1:  # every tree predicts the only class
            return
        X32 = np.ascontiguousarray(X, dtype=np.float32)
        y_col = np.ascontiguousarray(y_encoded.reshape(-1, 1), dtype=np.float64)
        build = _build_tree if _fast_params(recipe.tree_params) and fast_trees_available() \
            else _sklearn_tree
        # Re-seeding one RandomState gives the stream of a new RandomState(tree_seed), ~70x
        # faster; each tree draws from it only while it is built.
        tree_random = scratch if scratch is not None else np.random.RandomState(0)
        n = len(X32)
        for tree_seed in _tree_seeds(seed, recipe.n_estimators):
            weights = None
            if recipe.bootstrap:
                tree_random.seed(tree_seed)
                sample = tree_random.randint(0, n, n).astype(np.int32)
                weights = np.bincount(sample, minlength=n).astype(np.float64)
            tree_random.seed(tree_seed)
            self._trees.append(build(recipe.tree_params, tree_random, X32, y_col, weights,
                                     len(self.classes_)))

    def predict(self, X: np.ndarray) -> np.ndarray:
        """The class of highest mean tree probability for each row of X."""
        if not self._trees:
            return np.full(len(X), self.classes_[0])
        X32 = np.ascontiguousarray(X, dtype=np.float32)
        n_classes = len(self.classes_)
        proba = np.zeros((len(X32), n_classes))
        for tree in self._trees:
            if isinstance(tree, DecisionTreeClassifier):
                proba += tree.predict_proba(X32, check_input=False)
            else:
                proba += tree.predict(X32)[:, :n_classes]  # what predict_proba returns
        proba /= len(self._trees)
        return self.classes_.take(np.argmax(proba, axis=1), axis=0)


def forest_predict(recipe: ForestRecipe, seed: int, X: np.ndarray, y: np.ndarray,
                   X_test: np.ndarray, scratch: np.random.RandomState | None = None
                   ) -> np.ndarray:
    """``RandomForestClassifier(**params, random_state=seed).fit(X, y).predict(X_test)``."""
    return FittedForest(recipe, seed, X, y, scratch).predict(X_test)


@lru_cache(maxsize=256)
def _tree_seeds(seed: int, n_estimators: int) -> tuple[int, ...]:
    """The trees' seeds of ``RandomForestClassifier(random_state=seed)``: one ``randint`` each."""
    seeds = np.random.RandomState(seed)
    return tuple(int(seeds.randint(_INT32_MAX)) for _ in range(n_estimators))


def _sklearn_tree(tree_params: Mapping[str, Any], random_state: np.random.RandomState,
                  X32: np.ndarray, y_col: np.ndarray, weights: np.ndarray | None,
                  n_classes: int) -> DecisionTreeClassifier:
    """One tree as the forest builds it.

    ``random_state`` is freshly seeded with the tree's seed (the tree draws from it as from
    ``check_random_state(seed)``).
    """
    tree = DecisionTreeClassifier(**tree_params, random_state=random_state)
    return tree._fit(X32, y_col, sample_weight=weights, check_input=False)


def _fast_params(tree_params: Mapping[str, Any]) -> bool:
    """Whether ``_build_tree`` covers these parameters (no pruning, leaf limit or constraints)."""
    p = tree_params
    return (p.get("max_leaf_nodes") is None and not p.get("ccp_alpha")
            and p.get("monotonic_cst") is None and not p.get("min_weight_fraction_leaf")
            and p.get("criterion") in ("gini", "entropy", "log_loss")
            and isinstance(p.get("min_samples_leaf", 1), numbers.Integral)
            and isinstance(p.get("min_samples_split", 2), numbers.Integral)
            and (p.get("max_features") is None or p.get("max_features") in ("sqrt", "log2")
                 or isinstance(p.get("max_features"), numbers.Integral)))


def _build_tree(tree_params: Mapping[str, Any], random_state: np.random.RandomState,
                X32: np.ndarray, y_col: np.ndarray, weights: np.ndarray | None,
                n_classes: int) -> Any:
    """``_sklearn_tree``'s ``tree_`` (a ``sklearn.tree._tree.Tree``), built without validation."""
    from sklearn.tree._classes import CRITERIA_CLF, DENSE_SPLITTERS
    from sklearn.tree._tree import DepthFirstTreeBuilder, Tree

    n_features = X32.shape[1]
    max_features = tree_params.get("max_features")
    if max_features is None:
        max_features = n_features
    elif max_features == "sqrt":
        max_features = max(1, int(np.sqrt(n_features)))
    elif max_features == "log2":
        max_features = max(1, int(np.log2(n_features)))
    leaf = int(tree_params.get("min_samples_leaf", 1))
    split = max(int(tree_params.get("min_samples_split", 2)), 2 * leaf)
    max_depth = tree_params.get("max_depth")
    classes = np.array([n_classes], dtype=np.intp)
    criterion = CRITERIA_CLF[tree_params.get("criterion", "gini")](1, classes)
    splitter = DENSE_SPLITTERS["best"](criterion, max_features, leaf, 0.0, random_state, None)
    tree = Tree(n_features, classes, 1)
    DepthFirstTreeBuilder(splitter, split, leaf, 0.0,
                          _INT32_MAX if max_depth is None else max_depth,
                          float(tree_params.get("min_impurity_decrease", 0.0))).build(
        tree, X32, y_col, weights, None)
    return tree


@cache
def fast_trees_available() -> bool:
    """Whether ``_build_tree`` gives exactly ``_sklearn_tree``'s probabilities (checked once)."""
    rng = np.random.default_rng(0)
    X32 = rng.integers(0, 3, size=(40, 4)).astype(np.float32)
    y_col = rng.integers(0, 3, size=(40, 1)).astype(np.float64)
    weights = np.bincount(rng.integers(0, 40, 40), minlength=40).astype(np.float64)
    grid = [{"criterion": c, "max_features": f, "max_depth": d, "min_samples_leaf": leaf,
             "min_samples_split": 2, "min_impurity_decrease": 0.0}
            for c in ("gini", "entropy") for f in ("sqrt", None) for d in (None, 2)
            for leaf in (1, 2)]
    try:
        return all(np.array_equal(
            _build_tree(p, np.random.RandomState(seed), X32, y_col, w, 3).predict(X32)[:, :3],
            _sklearn_tree(p, np.random.RandomState(seed), X32, y_col, w, 3).predict_proba(
                X32, check_input=False))
            for seed, p in enumerate(grid) for w in (None, weights))
    except Exception:  # any change of the private builder API: use the public path
        return False
