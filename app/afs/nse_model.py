"""The NSE classifier P: a random forest tuned by randomized search (Alg. 2 l.8).

The paper trains "a Random Forest (RF) classifier ... Hyperparameters are optimized through
randomized search with three-fold cross validation, and the configuration yielding the lowest
mean-squared error is selected" (Sec. "Formalizing NSE Model Learning").

* **Every labelled (s, a) pair is one training example.** The feature rows are tiny and
  discrete, so hundreds of pairs share a few dozen rows; they are kept as distinct
  (row, label) pairs with their multiplicity, which is exactly the expanded data for the
  forest (``app.afs.forest``) and for the search (``app.afs.model_search``, folds over the
  examples). A row labelled severe 64 times and safe 7 times weighs 64 : 7, so a model that
  fits its data predicts severe there.
* **Search space** (:data:`DEFAULT_PARAM_DISTRIBUTIONS`): candidates that differ where these
  data make a difference. On a few binary features fully grown trees all reproduce the
  training rows' majority labels, so a space of only such trees (the previous one,
  :data:`PURE_TREES_SPACE`) always tied and its first candidate always won. The space now
  varies how far a tree may follow a row's labels (``max_depth`` None or 1; a leaf's least share
  of the examples, ``min_weight_fraction_leaf`` 0 or 0.05, the leaf size on weighted rows),
  the randomness (``bootstrap``, ``max_features`` all or sqrt) and the averaging
  (``n_estimators`` 10 or 20): 32 settings, of which ``DEFAULT_N_ITER = 8`` are sampled per
  fit (a ``ParameterSampler`` over lists draws without replacement; a fit's cost grows with
  the trees it builds, and 8 candidates of up to 20 trees keep it near twice the previous
  search's). The lowest mean CV MSE wins, the first sampled of equal scores, as
  ``RandomizedSearchCV`` ranks, **among the candidates that fit the labelled data best**:
  each candidate's forest on all the examples is asked for every training row's label (the
  most frequent, ties to the more severe), and only those reproducing the most rows compete
  on the MSE (``search_fits_``). Without this condition a row with exactly as many "safe" as
  "severe" labels (Demo-Action Mismatch in push: the demonstrated ``wrap`` is safe, the
  robot's move of the unwrapped box severe, one of each per query) decides the search
  through an artefact of the folds: a training fold that holds more of one label leaves more
  of the other in its test fold, so a forest that follows the row scores worse than a stump
  that ignores it, and the stump predicted "safe" for the box (DAM-only sat at Naive's
  penalty). A model that contradicts what it was told about a row it was trained on has not
  learned the person's feedback; among models that all reproduce it, CV decides how they
  generalise to rows not yet labelled;
  ``benchmarks/model_search.py`` prints how often each value wins and the training fit against
  the previous space. Class weights are not searched: scikit-learn 1.9 draws a class-weighted
  forest's bootstrap samples with class-weighted odds, and without bootstrap its per-example
  weight sums round differently from weighted rows, so the exact shortcut of
  ``app.afs.forest`` would no longer be scikit-learn's forest.
* **How often the search runs** (``search_growth``): the paper does not say. Searching at every fit,
  as the estimator does by default, made the search about three quarters of a simulated trial's
  CPU, refitting the same eight candidates on examples that differ by a few labels from the last
  fit's. A learner keeps the searched setting (``search_state_``) and searches again only when the
  examples have grown by the factor ``search_growth`` since the last search, or when the kept
  setting's forest no longer reproduces every training row's label (so the fit condition above
  still holds wherever a search could meet it); otherwise it refits the kept setting on the new
  examples. In the simulated experiments (2 trials of every domain and method) a factor of 2
  leaves 264 searches of 2,717 fits: 58 first fits, 150 after the examples doubled, 56 where the
  kept setting overruled a row. Every simulated experiment of ``docs/reproduction.md`` gave the
  same results as with a search at every fit, at 2.5-3.6 times less CPU; its dry run changed in
  4 of 120 participant-condition runs.
* **Exact memoisation.** Search and forest are a deterministic function of (weighted training
  set, parameters, integer random_state), kept in an LRU ``ModelCache`` keyed on exactly that;
  a hit returns what a fresh fit would. Predictions are memoised the same way.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from sklearn import config_context
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.dummy import DummyClassifier
from sklearn.ensemble import RandomForestClassifier
from sklearn.utils.validation import check_is_fitted

from app.afs.forest import FittedForest, forest_recipe
from app.afs.forest import unique_rows as _unique_rows
from app.afs.labels import N_LABELS, highest_score_label
from app.afs.memo import LRUCache, memoised
from app.afs.model_search import randomized_search, space_key

#: Search space (see the module docstring for the choice); every setting is a candidate.
DEFAULT_PARAM_DISTRIBUTIONS: dict[str, list[Any]] = {
    "bootstrap": [False, True],
    "max_features": [None, "sqrt"],
    "max_depth": [None, 1],
    "min_weight_fraction_leaf": [0.0, 0.05],
    "n_estimators": [10, 20],
}
#: Candidates per search, sampled from the 32 settings of the default space.
DEFAULT_N_ITER = 8
#: The previous space, fully grown trees only (every candidate tied on these data); kept to
#: measure the search against it (``benchmarks/model_search.py``).
PURE_TREES_SPACE: dict[str, list[Any]] = {
    "bootstrap": [False, True],
    "criterion": ["gini", "entropy"],
    "max_depth": [None],
    "max_features": [None, "sqrt"],
    "min_samples_leaf": [1],
    "n_estimators": [10],
}

#: Used when the search cannot run (fewer examples than folds): fully grown trees on all
#: features without bootstrap, which reproduce the majority label of every training row.
FALLBACK_PARAMS: dict[str, Any] = {"n_estimators": 10, "max_depth": None, "min_samples_leaf": 1,
                                   "max_features": None, "criterion": "gini",
                                   "bootstrap": False}

_SEED_BOUND = 2**31 - 1


class ModelCache(LRUCache):
    """A bounded LRU of fitted NSE models and predictions; share one across learners.

    Keys describe the computation completely (training set, parameters, seeds), so sharing a
    cache between learners, trials or participants can never change a result.
    """

    def __init__(self, maxsize: int = 2048) -> None:
        super().__init__(maxsize)


class NSEClassifier(ClassifierMixin, BaseEstimator):
    """Random-forest NSE model trained on labelled (s, a) examples with their multiplicity.

    Parameters
    ----------
    n_iter : int, default DEFAULT_N_ITER
        Parameter settings sampled by the randomized search.
    cv : int, default 3
        Number of shuffled K-fold splits of the examples (the paper's three-fold CV).
    param_distributions : dict, optional
        Search space (lists of values); ``DEFAULT_PARAM_DISTRIBUTIONS`` if None.
    random_state : int, default 0
        Seeds of the search sampler, the CV shuffle and the forest (drawn once per fit from
        ``np.random.default_rng(random_state)``): the same training set gives the same model.
        A Generator or None also works but disables memoisation.
    cache : ModelCache, optional
        Where fitted models are memoised; a private cache is created when None.
    search_growth : float or None, default None
        None: search at every fit. A factor > 1: keep the searched setting between fits and
        search again only once the examples have grown by that factor since its search, or
        when its forest no longer reproduces every training row's label.

    Attributes
    ----------
    estimator_ : RandomForestClassifier or DummyClassifier
        The fitted model on the expanded examples (a constant ``DummyClassifier`` when one
        label is seen). The forest object is built on first access; ``predict`` gets its
        predictions from the same trees without it (``app.afs.forest``).
    best_params_ : dict
        Forest parameters: the search winner (lowest CV mean-squared error of the best
        fitting candidates),
        ``FALLBACK_PARAMS`` when the search was skipped, ``{}`` for a single class.
    search_results_ : tuple of (dict, float)
        Each sampled setting with its mean CV mean-squared error (empty without search).
    searched_ : bool
        Whether the last fit ran the search (False: the kept setting was refitted).
    search_state_ : dict or None
        With ``search_growth``: the kept setting, ``{"params": ..., "n_examples": ...}`` (the
        examples of its search); a saved learner stores it to refit the same model.
    search_fits_ : tuple of float or None
        Each sampled setting's training fit: the share of distinct training rows whose label
        its forest on all the examples reproduces (``majority_agreement``); None where it was
        not needed (a candidate of lower CV MSE reproduces every row).
    cache_hit_ : bool
        Whether the last fit came from the cache.
    classes_ : ndarray of int
    n_features_in_ : int
    n_rows_ : int
        Distinct feature rows of the last fit.
    n_examples_ : int
        Training examples of the last fit (the sum of the multiplicities).
    """

    def __init__(self, n_iter: int = DEFAULT_N_ITER, cv: int = 3,
                 param_distributions: Mapping[str, Any] | None = None,
                 random_state: int | np.random.Generator | None = 0,
                 cache: ModelCache | None = None, search_growth: float | None = None) -> None:
        self.n_iter = n_iter
        self.cv = cv
        self.param_distributions = param_distributions
        self.random_state = random_state
        self.cache = cache
        self.search_growth = search_growth

    def fit(self, X: np.ndarray, y: np.ndarray,
            sample_weight: np.ndarray | None = None) -> NSEClassifier:
        """TrainClassifier(p^t) (Alg. 2 l.8): one example per row of X (n, G), labels y (n,).

        ``sample_weight``, if given, holds integer multiplicities: row i stands for that many
        identical examples (a learner passes distinct rows with their counts).
        """
        X = _check_features(X)
        y = _check_labels(y, len(X))
        counts = _check_counts(sample_weight, len(X))
        if self.cv < 2:
            raise ValueError(f"cv must be >= 2, got {self.cv}")
        check_search_growth(self.search_growth)
        X_p, y_p, c_p = weighted_training_set(X, y, counts)
        space = self.param_distributions or DEFAULT_PARAM_DISTRIBUTIONS
        key_space = space_key(space)
        cacheable = isinstance(self.random_state, int) and key_space is not None
        key = (X_p.shape, X_p.tobytes(), y_p.tobytes(), c_p.tobytes(), self.n_iter, self.cv,
               key_space, self.random_state) if cacheable else None
        n_examples = int(c_p.sum())
        outcome = self._refit_kept(X_p, y_p, c_p, key) if self._keeps(n_examples) else None
        self.searched_ = outcome is None
        if outcome is None:
            outcome, self.cache_hit_ = self._cache().get_or_compute(
                key, lambda: self._fit_weighted(X_p, y_p, c_p, space))
        model, best, results, fits = outcome
        if self.searched_:  # kept only if the search ran (not one label, not too few examples)
            self.search_state_ = ({"params": dict(best), "n_examples": n_examples}
                                  if self.search_growth is not None and results else None)
        self._model, self.best_params_, self.search_results_ = model, dict(best), results
        self.search_fits_ = fits
        self.classes_ = model.classes_
        self.n_features_in_ = X.shape[1]
        self.n_rows_ = len(_unique_rows(X_p)[0])
        self.n_examples_ = n_examples
        self.fit_key_ = key if self.searched_ or key is None else ("kept", key, repr(best))
        return self

    def _keeps(self, n_examples: int) -> bool:
        """Whether this fit may refit the kept setting instead of searching."""
        kept = self.__dict__.get("search_state_")
        return (self.search_growth is not None and kept is not None and n_examples >= self.cv
                and n_examples < self.search_growth * kept["n_examples"])

    def _refit_kept(self, X_p: np.ndarray, y_p: np.ndarray, c_p: np.ndarray,
                    key: tuple | None) -> tuple[Any, dict[str, Any], tuple, tuple] | None:
        """The kept setting refitted on the examples, or None when its forest does not
        reproduce every training row's label (or one label is left): then the search runs."""
        if np.unique(y_p).size == 1:
            return None
        params = dict(self.search_state_["params"])
        forest_key = None if key is None else ("kept", key, repr(params))

        def refit() -> tuple[_FinalForest, float]:
            forest = _FinalForest(params, self._seeds()[2], X_p, y_p, c_p)
            rows, target = row_majority(X_p, y_p, c_p)
            return forest, float(np.mean(forest.predict(rows) == target))

        (forest, fit), self.cache_hit_ = self._cache().get_or_compute(forest_key, refit)
        return None if fit < 1.0 else (forest, params, (), (fit,))

    def _seeds(self) -> tuple[int, int, int]:
        """(search, cross-validation, forest) seeds, the same at every fit of an int seed."""
        draw = _memoised_fit_seeds if isinstance(self.random_state, int) else _fit_seeds
        return draw(self.random_state)

    def _fit_weighted(self, X_p: np.ndarray, y_p: np.ndarray, c_p: np.ndarray,
                      space: Mapping[str, Any]) -> tuple[Any, dict[str, Any], tuple, tuple]:
        if np.unique(y_p).size == 1:  # one label: every classifier predicts it
            return DummyClassifier(strategy="most_frequent").fit(X_p, y_p), {}, (), ()
        search_seed, cv_seed, forest_seed = self._seeds()
        if int(c_p.sum()) < self.cv:
            best = dict(FALLBACK_PARAMS)
            return _FinalForest(best, forest_seed, X_p, y_p, c_p), best, (), ()
        _, results = randomized_search(X_p, y_p, c_p, space, self.n_iter, self.cv,
                                       search_seed, cv_seed, forest_seed)
        rows, target = row_majority(X_p, y_p, c_p)
        # Alg. 2 l.8 with one condition: of the candidates, only those that reproduce the most
        # training rows' labels compete on the CV MSE (first sampled of equal scores). In
        # order of MSE, the first that reproduces every row is that winner; the candidates
        # after it need no training fit (None).
        fits: list[float | None] = [None] * len(results)
        forests: dict[int, _FinalForest] = {}
        for i in sorted(range(len(results)), key=lambda i: results[i][1]):
            forests[i] = _FinalForest(results[i][0], forest_seed, X_p, y_p, c_p)
            fits[i] = float(np.mean(forests[i].predict(rows) == target))
            if fits[i] == 1.0:
                break
        chosen = min(forests, key=lambda i: (-(fits[i] or 0.0), results[i][1], i))
        return forests[chosen], dict(results[chosen][0]), results, tuple(fits)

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


def check_search_growth(search_growth: float | None) -> None:
    """``search_growth`` is None (search at every fit) or a factor above 1."""
    if search_growth is not None and not search_growth > 1:
        raise ValueError(f"search_growth must be None or > 1, got {search_growth}")


def _fit_seeds(random_state: int | np.random.Generator | None) -> tuple[int, int, int]:
    """(search, cross-validation, forest) seeds of a fit, drawn from ``random_state``."""
    rng = np.random.default_rng(random_state)
    search_seed, cv_seed, forest_seed = (int(v) for v in rng.integers(_SEED_BOUND, size=3))
    return search_seed, cv_seed, forest_seed


#: ``_fit_seeds`` of an int seed, one per learner (hence bounded).
_memoised_fit_seeds = memoised("participants", maxsize=256)(_fit_seeds)


class _FinalForest:
    """The forest of the search winner on all the examples.

    It predicts from its trees (``app.afs.forest.FittedForest``, the predictions of
    ``RandomForestClassifier(**params, random_state=seed)`` fitted on the expanded examples)
    and builds that ``RandomForestClassifier`` only when ``forest`` is asked for.
    """

    def __init__(self, params: Mapping[str, Any], seed: int, X: np.ndarray,
                 y: np.ndarray, counts: np.ndarray) -> None:
        self.params, self.seed = dict(params), seed
        self._X, self._y, self._counts = X, y, counts
        self.classes_ = np.unique(y)
        recipe = forest_recipe(params)
        self._trees = None if recipe is None else FittedForest(recipe, seed, X, y,
                                                               counts=counts)
        self._forest: RandomForestClassifier | None = None

    @property
    def forest(self) -> RandomForestClassifier:
        if self._forest is None:
            forest = RandomForestClassifier(**self.params, random_state=self.seed)
            with config_context(assume_finite=True):
                self._forest = forest.fit(np.repeat(self._X, self._counts, axis=0),
                                          np.repeat(self._y, self._counts))
        return self._forest

    def predict(self, X: np.ndarray) -> np.ndarray:
        if self._trees is None:
            return highest_score_label(self.forest.predict_proba(X), self.forest.classes_)
        return self._trees.predict(X)


def weighted_training_set(X: np.ndarray, y: np.ndarray, counts: np.ndarray | None = None
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distinct (row, label) pairs, sorted, with their multiplicity.

    Parameters
    ----------
    X : ndarray of int, shape (n, G)
    y : ndarray of int, shape (n,)
    counts : ndarray of int, shape (n,), optional
        Multiplicity of each (row, label); one each by default. Zero counts are dropped.

    Returns
    -------
    (ndarray, ndarray, ndarray)
        Rows (P, G) and labels (P,) in lexicographic order of (row, label), and the count of
        each pair (P,): a function of the multiset of examples only.
    """
    pairs, inverse = _unique_rows(np.column_stack([X, y]))
    weights = np.bincount(inverse, weights=counts, minlength=len(pairs))
    weights = np.rint(weights).astype(np.int64)
    keep = weights > 0
    pairs = np.ascontiguousarray(pairs[keep])
    return np.ascontiguousarray(pairs[:, :-1]), pairs[:, -1].copy(), weights[keep]


def majority_agreement(model: NSEClassifier, X: np.ndarray, y: np.ndarray,
                       counts: np.ndarray | None = None) -> float:
    """Share of the distinct rows of (X, y) for which ``model`` predicts a most frequent label.

    A row whose labels tie counts as reproduced when the prediction is one of the tied labels.
    """
    X_p, y_p, c_p = weighted_training_set(_check_features(X), _check_labels(y, len(X)),
                                          _check_counts(counts, len(X)))
    rows, target = row_majority(X_p, y_p, c_p)
    return float(np.mean(model.predict(rows) == target))


def row_majority(X: np.ndarray, y: np.ndarray, counts: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of (row, label) pairs and each row's label: the most frequent, an
    exact tie going to the more severe (``highest_score_label``)."""
    rows, row_of = _unique_rows(X)
    votes = np.zeros((len(rows), N_LABELS), dtype=np.int64)
    np.add.at(votes, (row_of.reshape(-1), y), counts)
    return rows, highest_score_label(votes, np.arange(N_LABELS))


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


def _check_counts(counts: np.ndarray | None, n_rows: int) -> np.ndarray | None:
    """Validate integer multiplicities aligned with X (None: one each)."""
    if counts is None:
        return None
    counts = _as_int(np.asarray(counts), "sample_weight")
    if counts.ndim != 1 or len(counts) != n_rows or counts.min(initial=0) < 0:
        raise ValueError(f"sample_weight must be {n_rows} non-negative integer counts")
    return counts


def _as_int(a: np.ndarray, name: str) -> np.ndarray:
    if a.dtype == bool or np.issubdtype(a.dtype, np.integer):
        return a.astype(np.int64, copy=False)
    if np.issubdtype(a.dtype, np.floating) and np.all(np.isfinite(a)) and np.all(a == np.round(a)):
        return a.astype(np.int64)
    raise ValueError(f"{name} must hold integer values, got dtype {a.dtype}")
