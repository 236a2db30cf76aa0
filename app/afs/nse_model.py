"""The NSE classifier P: a small random forest tuned by randomized search (Alg. 2 l.8).

The paper trains "a Random Forest (RF) classifier ... Hyperparameters are optimized through
randomized search with three-fold cross validation, and the configuration yielding the lowest
mean-squared error is selected" (Sec. "Formalizing NSE Model Learning").

The feature rows are tiny and discrete (a few binary features plus the action), so hundreds of
labelled (s, a) pairs hold only a few dozen distinct feature rows. The classifier exploits this:

* **Canonical training set.** Identical feature rows are merged into one row carrying their
  majority label (ties go to the more severe label: when feedback disagrees, assume the NSE).
  The rows are sorted, so the model is a function of the *set* of (row, majority label) pairs
  only; the order and the multiplicity of the (s, a) pairs do not matter. Cross-validating on
  distinct rows also keeps a duplicated row from sitting on both sides of a fold.
* **Exact memoisation.** Search and forest are a deterministic function of (canonical training
  set, parameters, integer random_state), so they are kept in an LRU ``ModelCache`` keyed on
  exactly that; a hit returns what a fresh fit would. Predictions are memoised the same way.
  The set saturates quickly (it can only grow to the number of distinct rows), so most AFS
  iterations, and most trials of an experiment sharing one cache, fit nothing at all.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable, Mapping
from typing import Any, NamedTuple

import numpy as np
from sklearn import config_context
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.dummy import DummyClassifier
from sklearn.ensemble import RandomForestClassifier
from sklearn.model_selection import KFold, ParameterSampler, RandomizedSearchCV
from sklearn.utils.validation import check_is_fitted

from app.afs.forest import FittedForest, forest_predict, forest_recipe
from app.afs.labels import N_LABELS

#: Search space: small forests (the feature spaces are tiny), so that one search stays cheap.
DEFAULT_PARAM_DISTRIBUTIONS: dict[str, list[Any]] = {
    "n_estimators": [5, 10],
    "max_depth": [None, 2, 4],
    "min_samples_leaf": [1, 2],
    "max_features": ["sqrt", None],
    "criterion": ["gini", "entropy"],
    "bootstrap": [True, False],
}

#: Used when the search cannot run (fewer distinct rows than folds): fully grown trees on all
#: features without bootstrap, which reproduce the label of every training row.
FALLBACK_PARAMS: dict[str, Any] = {"n_estimators": 5, "max_depth": None, "min_samples_leaf": 1,
                                   "max_features": None, "criterion": "gini",
                                   "bootstrap": False}

_SEED_BOUND = 2**31 - 1
_PRIMITIVES = (type(None), bool, int, float, str)


class CacheInfo(NamedTuple):
    hits: int
    misses: int
    size: int
    maxsize: int


class ModelCache:
    """A bounded LRU of fitted NSE models and predictions; share one across learners.

    Keys describe the computation completely (training set, parameters, seeds), so sharing a
    cache between learners, trials or participants can never change a result.
    """

    def __init__(self, maxsize: int = 2048) -> None:
        self.maxsize = maxsize
        self._entries: OrderedDict[Hashable, Any] = OrderedDict()
        self.hits = 0
        self.misses = 0

    def get_or_compute(self, key: Hashable | None, compute: Callable[[], Any]) -> tuple[Any, bool]:
        """``(value, was_hit)``; ``key=None`` or ``maxsize=0`` always computes."""
        if key is not None and key in self._entries:
            self._entries.move_to_end(key)
            self.hits += 1
            return self._entries[key], True
        self.misses += 1
        value = compute()
        if key is not None and self.maxsize > 0:
            self._entries[key] = value
            while len(self._entries) > self.maxsize:
                self._entries.popitem(last=False)
        return value, False

    def info(self) -> CacheInfo:
        return CacheInfo(self.hits, self.misses, len(self._entries), self.maxsize)


class NSEClassifier(ClassifierMixin, BaseEstimator):
    """Random-forest NSE model with randomized hyperparameter search on distinct rows.

    Parameters
    ----------
    n_iter : int, default 4
        Parameter settings sampled by the randomized search.
    cv : int, default 3
        Number of shuffled K-fold splits (the paper uses three-fold cross validation).
    param_distributions : dict, optional
        Search space for ``RandomizedSearchCV``; ``DEFAULT_PARAM_DISTRIBUTIONS`` if None.
    random_state : int, default 0
        Seeds of the search sampler, the CV shuffle and the forest (drawn once per fit from
        ``np.random.default_rng(random_state)``): the same training set gives the same model.
        A Generator or None also works but disables memoisation.
    cache : ModelCache, optional
        Where fitted models are memoised; a private cache is created when None.

    Attributes
    ----------
    estimator_ : RandomForestClassifier or DummyClassifier
        The fitted model (a constant ``DummyClassifier`` when one label is seen). The forest
        object is built on first access; ``predict`` gets its predictions from the same trees
        without it (``app.afs.forest``).
    best_params_ : dict
        Forest parameters: the search winner (lowest CV mean-squared error),
        ``FALLBACK_PARAMS`` when the search was skipped, ``{}`` for a single class.
    search_results_ : tuple of (dict, float)
        Each sampled setting with its mean CV mean-squared error (empty without search).
    cache_hit_ : bool
        Whether the last fit came from the cache.
    classes_ : ndarray of int
    n_features_in_ : int
    n_rows_ : int
        Distinct feature rows in the canonical training set of the last fit.
    """

    def __init__(self, n_iter: int = 4, cv: int = 3,
                 param_distributions: Mapping[str, Any] | None = None,
                 random_state: int | np.random.Generator | None = 0,
                 cache: ModelCache | None = None) -> None:
        self.n_iter = n_iter
        self.cv = cv
        self.param_distributions = param_distributions
        self.random_state = random_state
        self.cache = cache

    def fit(self, X: np.ndarray, y: np.ndarray) -> NSEClassifier:
        """TrainClassifier(p^t) (Alg. 2 l.8) on feature rows X (n, G) and label codes y (n,)."""
        X = _check_features(X)
        y = _check_labels(y, len(X))
        if self.cv < 2:
            raise ValueError(f"cv must be >= 2, got {self.cv}")
        X_u, y_u = canonical_training_set(X, y)
        space = self.param_distributions or DEFAULT_PARAM_DISTRIBUTIONS
        cacheable = isinstance(self.random_state, int) and _space_key(space) is not None
        key = (X_u.shape, X_u.tobytes(), y_u.tobytes(), self.n_iter, self.cv, _space_key(space),
               self.random_state) if cacheable else None
        (model, best, results), self.cache_hit_ = self._cache().get_or_compute(
            key, lambda: self._fit_canonical(X_u, y_u, space))
        self._model, self.best_params_, self.search_results_ = model, dict(best), results
        self.classes_ = model.classes_
        self.n_features_in_ = X.shape[1]
        self.n_rows_ = len(X_u)
        self.fit_key_ = key
        return self

    def _fit_canonical(self, X_u: np.ndarray, y_u: np.ndarray,
                       space: Mapping[str, Any]) -> tuple[Any, dict[str, Any], tuple]:
        if np.unique(y_u).size == 1:  # one label: every classifier predicts it
            return DummyClassifier(strategy="most_frequent").fit(X_u, y_u), {}, ()
        rng = np.random.default_rng(self.random_state)
        search_seed, cv_seed, forest_seed = (int(v) for v in rng.integers(_SEED_BOUND, size=3))
        results: tuple = ()
        if len(X_u) < self.cv:
            best = dict(FALLBACK_PARAMS)
        else:
            best, results = _randomized_search(X_u, y_u, space, self.n_iter, self.cv,
                                               search_seed, cv_seed, forest_seed)
        return _FinalForest(best, forest_seed, X_u, y_u), best, results

    @property
    def estimator_(self) -> RandomForestClassifier | DummyClassifier:
        model = self.__dict__.get("_model")
        if model is None:
            raise AttributeError("'NSEClassifier' object has no attribute 'estimator_'")
        return model.forest if isinstance(model, _FinalForest) else model

    def _cache(self) -> ModelCache:
        if self.cache is not None:
            return self.cache
        private = self.__dict__.get("_private_cache")
        if private is None:
            private = self.__dict__["_private_cache"] = ModelCache()
        return private

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Label codes q(s, a), computed once per distinct row of X (and memoised)."""
        check_is_fitted(self, "classes_")
        X = _check_features(X, n_features=self.n_features_in_, allow_empty=True)
        if len(X) == 0:
            return np.zeros(0, dtype=np.int64)
        X_u, inverse = _unique_rows(X)
        key = None if self.fit_key_ is None else ("predict", self.fit_key_, X_u.tobytes())
        labels, _ = self._cache().get_or_compute(
            key, lambda: np.asarray(self._model.predict(X_u), dtype=np.int64))
        return labels[inverse.reshape(-1)]


class _FinalForest:
    """The forest of the search winner on the whole canonical training set.

    It predicts from its trees (``app.afs.forest.FittedForest``, the predictions of
    ``RandomForestClassifier(**params, random_state=seed).fit(X, y)``) and builds that
    ``RandomForestClassifier`` only when ``forest`` is asked for.
    """

    def __init__(self, params: Mapping[str, Any], seed: int, X: np.ndarray,
                 y: np.ndarray) -> None:
        self.params, self.seed, self._X, self._y = dict(params), seed, X, y
        self.classes_ = np.unique(y)
        recipe = forest_recipe(params)
        self._trees = None if recipe is None else FittedForest(recipe, seed, X, y)
        self._forest: RandomForestClassifier | None = None

    @property
    def forest(self) -> RandomForestClassifier:
        if self._forest is None:
            forest = RandomForestClassifier(**self.params, random_state=self.seed)
            with config_context(assume_finite=True):
                self._forest = forest.fit(self._X, self._y)
        return self._forest

    def predict(self, X: np.ndarray) -> np.ndarray:
        return (self.forest if self._trees is None else self._trees).predict(X)


def _randomized_search(X_u: np.ndarray, y_u: np.ndarray, space: Mapping[str, Any], n_iter: int,
                       cv: int, search_seed: int, cv_seed: int,
                       forest_seed: int) -> tuple[dict[str, Any], tuple]:
    """Best forest parameters by randomized search with K-fold CV, lowest mean MSE (paper).

    Computes exactly what ``RandomizedSearchCV(RandomForestClassifier(random_state=forest_seed),
    space, n_iter=n_iter, scoring="neg_mean_squared_error", cv=KFold(cv, shuffle=True,
    random_state=cv_seed), refit=False, random_state=search_seed)`` computes (same candidates,
    folds, forests, scores and winner; ``tests/afs/test_nse_model.py`` checks it), but fits each
    fold's forest with :func:`app.afs.forest.forest_predict`, without the per-tree cloning and
    validation that dominate the cost on a few dozen rows. Falls back to ``RandomizedSearchCV``
    for forest parameters that the shortcut does not reproduce.
    """
    candidates = list(ParameterSampler(space, n_iter, random_state=search_seed))
    recipes = [forest_recipe(params) for params in candidates]
    if any(recipe is None for recipe in recipes):
        return _sklearn_randomized_search(X_u, y_u, space, n_iter, cv, search_seed, cv_seed,
                                          forest_seed)
    folds = list(KFold(n_splits=cv, shuffle=True, random_state=cv_seed).split(X_u))
    scores = np.empty((len(candidates), len(folds)))
    scratch = np.random.RandomState(0)
    for i, recipe in enumerate(recipes):
        for j, (train, test) in enumerate(folds):
            pred = forest_predict(recipe, forest_seed, X_u[train], y_u[train], X_u[test],
                                  scratch)
            scores[i, j] = -float(np.mean((y_u[test] - pred) ** 2))  # -MSE of the fold
    means = np.average(scores, axis=1)
    best = int(np.argmax(means))  # RandomizedSearchCV: rank 1 = highest -MSE, first on ties
    return dict(candidates[best]), tuple(zip(candidates, (-means).tolist(), strict=True))


def _sklearn_randomized_search(X_u: np.ndarray, y_u: np.ndarray, space: Mapping[str, Any],
                               n_iter: int, cv: int, search_seed: int, cv_seed: int,
                               forest_seed: int) -> tuple[dict[str, Any], tuple]:
    """The reference computation of :func:`_randomized_search`, with scikit-learn's search."""
    search = RandomizedSearchCV(
        RandomForestClassifier(random_state=forest_seed), space, n_iter=n_iter,
        scoring="neg_mean_squared_error",  # max of -MSE: the LOWEST error wins (paper)
        cv=KFold(n_splits=cv, shuffle=True, random_state=cv_seed),
        refit=False, random_state=search_seed)
    with config_context(assume_finite=True):
        search.fit(X_u, y_u)
    return dict(search.best_params_), tuple(zip(
        search.cv_results_["params"], (-search.cv_results_["mean_test_score"]).tolist(),
        strict=True))


def canonical_training_set(X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct feature rows (sorted) with their majority label; ties go to the severer label."""
    X_u, inverse = _unique_rows(X)
    votes = np.zeros((len(X_u), N_LABELS), dtype=np.int64)
    np.add.at(votes, (inverse.reshape(-1), y), 1)
    majority = N_LABELS - 1 - np.argmax(votes[:, ::-1], axis=1)  # last max = most severe
    return np.ascontiguousarray(X_u), majority.astype(np.int64)


def _unique_rows(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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


def predict_table(model: NSEClassifier | None, sa_features: np.ndarray,
                  valid_actions: np.ndarray) -> np.ndarray:
    """Predicted label of every (s, a) of a domain, shape (S, A); invalid actions are SAFE.

    ``model=None`` stands for "no model yet": q is all safe (Alg. 2 l.2).
    """
    sa_features = np.asarray(sa_features)
    valid_actions = np.asarray(valid_actions, dtype=bool)
    if sa_features.ndim != 3 or sa_features.shape[:2] != valid_actions.shape:
        raise ValueError(f"sa_features must be (S, A, G) matching valid_actions "
                         f"{valid_actions.shape}, got {sa_features.shape}")
    table = np.zeros(valid_actions.shape, dtype=np.int64)
    if model is not None and valid_actions.any():
        table[valid_actions] = model.predict(sa_features[valid_actions])  # q^t = P(s, a), l.9
    return table


def _space_key(space: Any) -> Hashable | None:
    """Exact hashable description of a search space of plain lists, else None (no caching)."""
    if not isinstance(space, Mapping):
        return None
    items = []
    for name, values in sorted(space.items()):
        if not isinstance(values, list | tuple) or not all(
                isinstance(v, _PRIMITIVES) for v in values):
            return None
        items.append((name, tuple((type(v).__name__, repr(v)) for v in values)))
    return tuple(items)


def _check_features(X: np.ndarray, n_features: int | None = None,
                    allow_empty: bool = False) -> np.ndarray:
    """Validate integer feature rows and return them as a contiguous int64 array."""
    X = np.asarray(X)
    if X.ndim != 2:
        raise ValueError(f"X must be 2-D (n_rows, n_features), got shape {X.shape}")
    if len(X) == 0 and not allow_empty:
        raise ValueError("X has no rows")
    if n_features is not None and X.shape[1] != n_features:
        raise ValueError(f"X has {X.shape[1]} features, the model was fit with {n_features}")
    return np.ascontiguousarray(_as_int(X, "X"))


def _check_labels(y: np.ndarray, n_rows: int) -> np.ndarray:
    """Validate label codes (0, 1, 2) aligned with X."""
    y = _as_int(np.asarray(y), "y")
    if y.ndim != 1 or len(y) != n_rows:
        raise ValueError(f"y must be 1-D with {n_rows} entries, got shape {y.shape}")
    if y.min() < 0 or y.max() >= N_LABELS:
        raise ValueError(f"labels must be codes in [0, {N_LABELS}), got {np.unique(y)}")
    return y


def _as_int(a: np.ndarray, name: str) -> np.ndarray:
    if a.dtype == bool or np.issubdtype(a.dtype, np.integer):
        return a.astype(np.int64, copy=False)
    if np.issubdtype(a.dtype, np.floating) and np.all(np.isfinite(a)) and np.all(a == np.round(a)):
        return a.astype(np.int64)
    raise ValueError(f"{name} must hold integer values, got dtype {a.dtype}")
