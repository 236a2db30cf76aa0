"""Random-forest predictions for the NSE model's cross-validation, fast and exact.

The randomized search of ``nse_model`` fits dozens of small forests per training set, on a few
dozen distinct rows. scikit-learn's per-tree overhead (cloning, parameter and target validation)
is then almost all of the time, so :class:`FittedForest` repeats what
``RandomForestClassifier(random_state=seed).fit(X, y)`` does, step by step, with the same trees,
and predicts as its ``predict`` does:

* labels encoded as 0..k-1 and features as float32, as the forest does before building;
* one ``randint`` of a ``RandomState(seed)`` per tree as that tree's seed, and with bootstrap
  the sample drawn from the tree's seed, passed as sample counts;
* training data given as distinct rows with their multiplicities (``counts``): a tree built on
  them with the counts as sample weights is the tree built on the expanded data (every row
  repeated ``count`` times), because the builder sees the same distinct values and the same
  weighted class counts in every node (with ``min_samples_leaf = 1`` and
  ``min_samples_split <= 2``, no sample-count threshold can tell them apart); with bootstrap the
  sample is drawn over the expanded examples and summed per distinct row;
* each tree built by scikit-learn's own Cython builder (criterion, best splitter, depth-first
  builder), with the parameter values ``DecisionTreeClassifier._fit`` derives;
* the class of highest mean tree probability, an exact tie going to the more severe label
  (``app.afs.labels.highest_score_label``; scikit-learn's ``predict`` gives it to the first
  class, so the reference is its ``predict_proba`` under that rule).

**Trees that need not be built.** A tree that grows until its leaves are pure (with
``min_samples_leaf = 1``, no depth limit that can bind, and either every distinct training row
of positive total weight or every feature tried at each split) puts each training row of
positive weight in a leaf that holds only that row's weight or only one label: the tree's
probabilities for that row are the row's weighted label fractions, which is what the builder
would store (exact integer sums, one division). Such rows are predicted without building the
tree; a tree is built only for a row it has not seen (or, with bootstrap, left out of its
sample). The predicted class, the first of highest mean probability, is unchanged: per-tree
values are the same fractions, summed in the same order.

The direct use of the builder (``app.afs.trees``) is checked once per process against
``DecisionTreeClassifier._fit`` (``trees.fast_trees_available``); if the installed scikit-learn
builds differently, or anything fails, trees go through ``DecisionTreeClassifier._fit``, which
is slower but needs no such check. ``tests/afs/test_nse_model.py`` compares whole searches with
``RandomizedSearchCV`` and forests with ``RandomForestClassifier``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np
from sklearn.ensemble import RandomForestClassifier
from sklearn.tree import DecisionTreeClassifier

from app.afs.labels import highest_score_label
from app.afs.memo import memoised
from app.afs.trees import (
    INT32_MAX,
    build_tree,
    fast_params,
    fast_trees_available,
    max_features_of,
    sklearn_tree,
)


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


class TrainingSet:
    """The training data of a forest: distinct rows, labels, multiplicities, example order.

    ``X, y`` are distinct training pairs and ``counts`` their multiplicities (default: one
    each); the expanded data repeat each pair ``count`` times, in the order of ``examples`` (the
    pair index of each expanded example; default ``np.repeat(arange, counts)``). Forests that
    share a training set (a CV fold's candidates) share its bootstrap samples too.
    """

    def __init__(self, X: np.ndarray, y: np.ndarray, counts: np.ndarray | None = None,
                 examples: np.ndarray | None = None) -> None:
        self.X32 = np.ascontiguousarray(X, dtype=np.float32)
        self.classes_, y_encoded = np.unique(y, return_inverse=True)
        self.y_encoded = y_encoded.reshape(-1)
        self.y_col = np.ascontiguousarray(self.y_encoded.reshape(-1, 1), dtype=np.float64)
        n = len(self.X32)
        self.counts = np.ones(n) if counts is None else np.asarray(counts, dtype=np.float64)
        if examples is None:
            examples = np.arange(n) if counts is None else np.repeat(np.arange(n), counts)
        self.examples = np.asarray(examples)
        rows, self.row_of_pair = unique_rows(np.asarray(X, dtype=np.int64))
        self.row_index = {tuple(r): i for i, r in enumerate(rows.tolist())}
        # The deepest a tree can grow: along a path each threshold splits at most once.
        self.depth_bound = int(sum(len(np.unique(c)) - 1 for c in self.X32.T))
        self._bootstrap: dict[int, np.ndarray] = {}
        self._fractions: dict[int | None, tuple[np.ndarray, np.ndarray]] = {}
        self._cell = self.row_of_pair * len(self.classes_) + self.y_encoded  # (row, label)

    def weights(self, bootstrap: bool, tree_seed: int,
                scratch: np.random.RandomState) -> np.ndarray:
        """The sample weights of one tree: the counts, or the tree's bootstrap counts."""
        if not bootstrap:
            return self.counts
        if tree_seed not in self._bootstrap:
            scratch.seed(tree_seed)
            n = len(self.examples)
            sample = scratch.randint(0, n, n).astype(np.int32)
            self._bootstrap[tree_seed] = np.bincount(self.examples[sample],
                                                     minlength=len(self.X32)).astype(np.float64)
        return self._bootstrap[tree_seed]

    def row_fractions(self, bootstrap: bool, tree_seed: int,
                      scratch: np.random.RandomState) -> tuple[np.ndarray, np.ndarray]:
        """Per distinct row, under one tree's weights: label fractions (R, k), total (R,)."""
        key = tree_seed if bootstrap else None
        if key not in self._fractions:
            n_rows, n_classes = len(self.row_index), len(self.classes_)
            sums = np.bincount(self._cell, self.weights(bootstrap, tree_seed, scratch),
                               minlength=n_rows * n_classes).reshape(n_rows, n_classes)
            totals = sums.sum(axis=1)
            fractions = np.divide(sums, totals[:, None], out=np.zeros_like(sums),
                                  where=totals[:, None] > 0)
            self._fractions[key] = (fractions, totals)
        return self._fractions[key]


class FittedForest:
    """The trees of ``RandomForestClassifier(**params, random_state=seed).fit(X_e, y_e)``.

    ``X, y, counts, examples`` describe the expanded data ``X_e, y_e`` (see
    :class:`TrainingSet`; pass ``data`` instead to share one). ``predict`` gives that forest's
    predictions; see the module docstring for the steps. ``scratch`` is a RandomState to
    re-seed for each tree (any state; creating one costs about 0.1 ms, so a caller fitting many
    forests passes one in).
    """

    def __init__(self, recipe: ForestRecipe, seed: int, X: np.ndarray | None = None,
                 y: np.ndarray | None = None, scratch: np.random.RandomState | None = None,
                 counts: np.ndarray | None = None, examples: np.ndarray | None = None,
                 data: TrainingSet | None = None) -> None:
        self.recipe = recipe
        self.data = data if data is not None else TrainingSet(X, y, counts, examples)
        self.classes_ = self.data.classes_
        self._scratch = scratch if scratch is not None else np.random.RandomState(0)
        self._seeds = _tree_seeds(seed, recipe.n_estimators)
        self._trees: dict[int, Any] = {}  # built on demand: sklearn Tree or fitted tree
        depth = recipe.tree_params.get("max_depth")
        fast, full, every_feature = _recipe_traits(recipe, self.data.X32.shape[1])
        #: Whether trees grow until pure: always with every feature tried at each split (or
        #: without bootstrap, where no weight is 0); otherwise only trees with no weight 0.
        self._grows = full and (depth is None or depth >= self.data.depth_bound)
        self._always_pure = self._grows and (every_feature or not recipe.bootstrap)
        self._pure: dict[int, bool] = {}
        self._build = build_tree if fast and fast_trees_available() else sklearn_tree

    def _tree(self, t: int) -> Any:
        if t not in self._trees:
            data, params, build = self.data, self.recipe.tree_params, self._build
            weights = data.weights(self.recipe.bootstrap, self._seeds[t], self._scratch)
            if not self.recipe.bootstrap and np.all(data.counts == 1):
                weights = None  # the unweighted fit, as scikit-learn calls it
            # Re-seeding one RandomState gives the stream of a new RandomState(tree_seed),
            # ~70x faster; the tree draws from it only while it is built.
            self._scratch.seed(self._seeds[t])
            self._trees[t] = build(params, self._scratch, data.X32, data.y_col, weights,
                                   len(self.classes_))
        return self._trees[t]

    def _tree_proba(self, t: int, X32: np.ndarray, known: np.ndarray) -> np.ndarray:
        """Tree t's class probabilities for the rows X32 (``known``: their training row or -1)."""
        n_classes = len(self.classes_)
        seen = np.zeros(len(X32), dtype=bool)
        if self._tree_is_pure(t):
            fractions, totals = self.data.row_fractions(self.recipe.bootstrap, self._seeds[t],
                                                        self._scratch)
            seen = known >= 0
            seen[seen] = totals[known[seen]] > 0
            if seen.all():
                return fractions[known]
        tree = self._tree(t)
        if isinstance(tree, DecisionTreeClassifier):
            proba = tree.predict_proba(X32, check_input=False)
        else:
            proba = tree.predict(X32)[:, :n_classes]  # what predict_proba returns
        if seen.any():
            proba[seen] = fractions[known[seen]]
        return proba

    def predict(self, X: np.ndarray) -> np.ndarray:
        """The class of highest mean tree probability for each row of X (exact ties: the
        more severe label)."""
        if len(self.classes_) == 1:  # every tree predicts the only class
            return np.full(len(X), self.classes_[0])
        known = np.array([self.data.row_index.get(tuple(r), -1) for r in np.asarray(X).tolist()],
                         dtype=np.intp)
        proba = self._pure_proba(known)
        if proba is None:
            X32 = np.ascontiguousarray(X, dtype=np.float32)
            proba = np.zeros((len(X32), len(self.classes_)))
            for t in range(self.recipe.n_estimators):
                proba += self._tree_proba(t, X32, known)
        proba /= self.recipe.n_estimators
        return highest_score_label(proba, self.classes_)

    def _tree_is_pure(self, t: int) -> bool:
        if self._always_pure:
            return True
        if not self._grows:
            return False
        if t not in self._pure:  # every row keeps some weight: a left-out pair of a row
            # that still weighs leaves the node's distinct values, hence the tree, unchanged
            _, totals = self.data.row_fractions(self.recipe.bootstrap, self._seeds[t],
                                                self._scratch)
            self._pure[t] = bool(totals.min() > 0)
        return self._pure[t]

    def _pure_proba(self, known: np.ndarray) -> np.ndarray | None:
        """The summed tree probabilities without building a tree, when every tree grows pure
        and has seen every row asked for (else None)."""
        if (known < 0).any() or not all(self._tree_is_pure(t)
                                        for t in range(self.recipe.n_estimators)):
            return None
        if not self.recipe.bootstrap:  # every tree has the same probabilities
            fractions, totals = self.data.row_fractions(False, 0, self._scratch)
            if (totals[known] <= 0).any():
                return None
            return fractions[known] * self.recipe.n_estimators  # same order, same ties
        per_tree = [self.data.row_fractions(True, seed, self._scratch) for seed in self._seeds]
        if any((totals[known] <= 0).any() for _, totals in per_tree):
            return None
        proba = np.zeros((len(known), len(self.classes_)))
        for fractions, _ in per_tree:  # tree by tree, as the forest sums them
            proba += fractions[known]
        return proba


def unique_rows(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(X, axis=0, return_inverse=True)`` for int64 rows (inverse flattened).

    Non-negative rows are sorted through one mixed-radix integer per row (first column most
    significant, so the order is the same lexicographic order), several times faster.
    """
    if X.size and X.min() >= 0:
        radix = [int(m) + 1 for m in X.max(axis=0)]
        if np.prod(radix, dtype=object) < 2**62:
            weights = np.cumprod([1, *radix[:0:-1]])[::-1].astype(np.int64)
            _, first, inverse = np.unique(X @ weights, return_index=True, return_inverse=True)
            return X[first], inverse.reshape(-1)
    X_u, inverse = np.unique(X, axis=0, return_inverse=True)
    return X_u, inverse.reshape(-1)


def forest_predict(recipe: ForestRecipe, seed: int, X: np.ndarray, y: np.ndarray,
                   X_test: np.ndarray, scratch: np.random.RandomState | None = None,
                   counts: np.ndarray | None = None, examples: np.ndarray | None = None
                   ) -> np.ndarray:
    """``RandomForestClassifier(**params, random_state=seed).fit(X_e, y_e).predict(X_test)``.

    ``X_e, y_e`` are the rows of ``X, y`` repeated as ``counts`` and ``examples`` say (see
    :class:`TrainingSet`); without them, ``X, y`` themselves.
    """
    return FittedForest(recipe, seed, X, y, scratch, counts, examples).predict(X_test)


def weights_are_exact(recipe: ForestRecipe) -> bool:
    """Whether distinct rows weighted by their counts build the trees of the expanded data."""
    p = recipe.tree_params
    return p.get("min_samples_leaf", 1) == 1 and p.get("min_samples_split", 2) <= 2


def _recipe_traits(recipe: ForestRecipe, n_features: int) -> tuple[bool, bool, bool]:
    """(built by ``build_tree``, grows until pure or one row per leaf when no depth limit
    binds, tries every feature at each split), memoised per recipe.

    Without a weight of 0 any drawn non-constant feature splits a node; with one (a bootstrap
    sample leaving a row out) only a search over every feature is sure to find a split between
    rows of positive weight (see the module docstring).
    """
    key = (recipe.n_estimators, recipe.bootstrap,
           tuple(sorted((k, repr(v)) for k, v in recipe.tree_params.items())), n_features)
    if key not in _TRAITS:
        p = recipe.tree_params
        fast = fast_params(p)
        grows = (fast and weights_are_exact(recipe) and not p.get("min_impurity_decrease")
                 and not p.get("min_weight_fraction_leaf"))
        _TRAITS[key] = (fast, grows,
                        max_features_of(p.get("max_features"), n_features) >= n_features)
    return _TRAITS[key]


_TRAITS: dict[tuple, tuple[bool, bool, bool]] = {}


@memoised("participants", maxsize=256)
def _tree_seeds(seed: int, n_estimators: int) -> tuple[int, ...]:
    """The trees' seeds of ``RandomForestClassifier(random_state=seed)``: one ``randint`` each."""
    seeds = np.random.RandomState(seed)
    return tuple(int(seeds.randint(INT32_MAX)) for _ in range(n_estimators))
