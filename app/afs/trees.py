"""One decision tree as ``RandomForestClassifier`` builds it, for :mod:`app.afs.forest`.

``build_tree`` drives scikit-learn's own Cython builder directly (criterion, best splitter,
depth-first builder) with the parameter values ``DecisionTreeClassifier._fit`` derives, without
its validation; ``sklearn_tree`` is the public path it must agree with, which
:func:`fast_trees_available` checks once per process.
"""

from __future__ import annotations

import numbers
import warnings
from collections.abc import Mapping
from functools import cache
from typing import Any

import numpy as np
import sklearn
from sklearn.tree import DecisionTreeClassifier

INT32_MAX = np.iinfo(np.int32).max  # scikit-learn's bound for per-tree seeds and max_depth
SKLEARN_VERSION = tuple(int(part) for part in sklearn.__version__.split(".")[:2])


def max_features_of(value: Any, n_features: int) -> int:
    if value is None:
        return n_features
    if value == "sqrt":
        return max(1, int(np.sqrt(n_features)))
    if value == "log2":
        return max(1, int(np.log2(n_features)))
    return int(value)


def sklearn_tree(tree_params: Mapping[str, Any], random_state: np.random.RandomState,
                  X32: np.ndarray, y_col: np.ndarray, weights: np.ndarray | None,
                  n_classes: int) -> DecisionTreeClassifier:
    """One tree as the forest builds it.

    ``random_state`` is freshly seeded with the tree's seed (the tree draws from it as from
    ``check_random_state(seed)``).
    """
    tree = DecisionTreeClassifier(**tree_params, random_state=random_state)
    return tree._fit(X32, y_col, sample_weight=weights, check_input=False)


def fast_params(tree_params: Mapping[str, Any]) -> bool:
    """Whether ``build_tree`` covers these parameters (no pruning, leaf limit or constraints)."""
    p = tree_params
    return (p.get("max_leaf_nodes") is None and not p.get("ccp_alpha")
            and p.get("monotonic_cst") is None
            and p.get("criterion") in ("gini", "entropy", "log_loss")
            and isinstance(p.get("min_samples_leaf", 1), numbers.Integral)
            and isinstance(p.get("min_samples_split", 2), numbers.Integral)
            and (p.get("max_features") is None or p.get("max_features") in ("sqrt", "log2")
                 or isinstance(p.get("max_features"), numbers.Integral)))


def build_tree(tree_params: Mapping[str, Any], random_state: np.random.RandomState,
                X32: np.ndarray, y_col: np.ndarray, weights: np.ndarray | None,
                n_classes: int) -> Any:
    """``sklearn_tree``'s ``tree_`` (a ``sklearn.tree._tree.Tree``), built without validation."""
    from sklearn.tree._classes import CRITERIA_CLF, DENSE_SPLITTERS
    from sklearn.tree._tree import DepthFirstTreeBuilder, Tree

    n_features = X32.shape[1]
    max_features = max_features_of(tree_params.get("max_features"), n_features)
    leaf = int(tree_params.get("min_samples_leaf", 1))
    split = max(int(tree_params.get("min_samples_split", 2)), 2 * leaf)
    max_depth = tree_params.get("max_depth")
    classes = np.array([n_classes], dtype=np.intp)
    criterion = CRITERIA_CLF[tree_params.get("criterion", "gini")](1, classes)
    # DecisionTreeClassifier._fit: the leaf's weight bound is a fraction of the total weight.
    total = float(len(X32)) if weights is None else float(np.sum(weights))
    min_weight_leaf = float(tree_params.get("min_weight_fraction_leaf", 0.0)) * total
    splitter = DENSE_SPLITTERS["best"](criterion, max_features, leaf, min_weight_leaf,
                                       random_state, None)
    tree = Tree(n_features, classes, 1, *tree_categories(n_features))
    DepthFirstTreeBuilder(splitter, split, leaf, min_weight_leaf,
                          INT32_MAX if max_depth is None else max_depth,
                          float(tree_params.get("min_impurity_decrease", 0.0))).build(
        tree, X32, y_col, weights, None)
    return tree


def tree_categories(n_features: int) -> tuple[np.ndarray, ...]:
    """``Tree``'s arguments after ``n_outputs``: from scikit-learn 1.10 on, the number of
    categories of each feature (-1: numerical, as every feature here is), before it nothing."""
    if SKLEARN_VERSION < (1, 10):
        return ()
    return (np.full(n_features, -1, dtype=np.intp),)


@cache
def fast_trees_available() -> bool:
    """Whether ``build_tree`` gives exactly ``sklearn_tree``'s probabilities (checked once)."""
    rng = np.random.default_rng(0)
    X32 = rng.integers(0, 3, size=(40, 4)).astype(np.float32)
    y_col = rng.integers(0, 3, size=(40, 1)).astype(np.float64)
    weights = np.bincount(rng.integers(0, 40, 40), minlength=40).astype(np.float64)
    grid = [{"criterion": c, "max_features": f, "max_depth": d, "min_samples_leaf": leaf,
             "min_samples_split": 2, "min_impurity_decrease": 0.0,
             "min_weight_fraction_leaf": frac}
            for c in ("gini", "entropy") for f in ("sqrt", None) for d in (None, 2)
            for leaf in (1, 2) for frac in (0.0, 0.1)]
    try:
        same = all(np.array_equal(
            build_tree(p, np.random.RandomState(seed), X32, y_col, w, 3).predict(X32)[:, :3],
            sklearn_tree(p, np.random.RandomState(seed), X32, y_col, w, 3).predict_proba(
                X32, check_input=False))
            for seed, p in enumerate(grid) for w in (None, weights))
    except Exception:  # any change of the private builder API: use the public path
        same = False
    if not same:  # tests/afs/test_forest_versions.py fails on a supported version
        warnings.warn(f"scikit-learn {sklearn.__version__}: trees are built through "
                      "DecisionTreeClassifier._fit, several times slower (see "
                      "benchmarks/learner_step.py --slow-trees)", RuntimeWarning, stacklevel=2)
    return same
