"""Clustering states by their features (Alg. 1 l.2).

The paper clusters the states "using KMeans clustering algorithm with Jaccard distance" so that
states with similar NSE severity share a cluster; any clustering may be used. Two are given:

* :class:`JaccardKMeans` -- k-means (k-means++ seeding, Lloyd iterations, best of ``n_init``)
  with the weighted (Ruzicka) Jaccard distance; centroids are member means, hence fractional.
* :class:`KCenters` -- greedy farthest-point k-centers (Gonzalez) with the same distance; the
  centres are feature rows of states.

State features are a handful of binary columns, so many states share a feature row. Both
estimators work on the distinct rows weighted by their multiplicity; this is exact (a state's
distances depend only on its row) and guarantees that states with identical features share a
cluster.

Empty clusters. When ``n_clusters`` exceeds the number of distinct feature rows, each distinct
row is its own cluster and the remaining clusters are empty. Cluster ids are canonical: non-empty
clusters are numbered ``0 .. n_nonempty_ - 1`` in the order of the (lexicographically sorted)
distinct rows they contain, so ``labels_`` only uses those ids, and the rows
``cluster_centers_[n_nonempty_:]`` of empty clusters are NaN. Callers sampling from clusters
(Alg. 1 l.6) must skip the empty ones.
"""

from __future__ import annotations

from typing import Literal, Protocol

import numpy as np
from sklearn.base import BaseEstimator, ClusterMixin
from sklearn.utils.validation import check_is_fitted


def jaccard_distance(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Pairwise weighted (Ruzicka) Jaccard distance between the rows of A and B.

    ``d(a, b) = 1 - sum_f min(a_f, b_f) / sum_f max(a_f, b_f)``, and ``d = 0`` when both rows
    are all zero. For binary rows this is the usual Jaccard distance 1 - |a & b| / |a | b|.

    Parameters
    ----------
    A : array_like of float, shape (n, F)
        Non-negative feature rows.
    B : array_like of float, shape (m, F)
        Non-negative feature rows (e.g. centroids).

    Returns
    -------
    ndarray of float, shape (n, m)
        Distances in [0, 1].
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    mins = np.minimum(A[:, None, :], B[None, :, :]).sum(axis=-1)
    maxs = np.maximum(A[:, None, :], B[None, :, :]).sum(axis=-1)
    # Jaccard distance used to cluster states (Sec. "Clustering states"); 0/0 -> distance 0.
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(maxs > 0, 1.0 - mins / maxs, 0.0)


class Clusterer(Protocol):
    """What the critical-state selector needs from a clustering of the states."""

    n_clusters: int
    labels_: np.ndarray
    cluster_centers_: np.ndarray
    n_nonempty_: int

    def fit(self, X: np.ndarray) -> Clusterer: ...


class _JaccardClusterer(ClusterMixin, BaseEstimator):
    """Shared parts: validation, unique rows, canonical relabelling, prediction."""

    n_clusters: int
    cluster_centers_: np.ndarray

    def _prepare(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        X = np.asarray(X, dtype=float)
        if X.ndim != 2 or len(X) == 0:
            raise ValueError(f"X must be a non-empty 2-D (S, F) array, got shape {X.shape}")
        if not np.all(np.isfinite(X)) or X.min() < 0:
            raise ValueError("X must hold finite, non-negative features")
        if int(self.n_clusters) < 1:
            raise ValueError(f"n_clusters must be >= 1, got {self.n_clusters}")
        rows, inverse, counts = np.unique(X, axis=0, return_inverse=True, return_counts=True)
        self.n_features_in_ = X.shape[1]
        self.n_unique_ = len(rows)
        return rows, inverse.reshape(-1), counts.astype(float)

    def _finish(
        self, rows: np.ndarray, inverse: np.ndarray, unique_labels: np.ndarray, centers: np.ndarray
    ) -> None:
        """Store labels_ and cluster_centers_ with canonical ids (see the module docstring)."""
        _, first = np.unique(unique_labels, return_index=True)
        used = unique_labels[np.sort(first)]  # old ids in order of first appearance
        new_id = np.full(len(centers), -1)
        new_id[used] = np.arange(len(used))
        self.n_nonempty_ = len(used)
        self.cluster_centers_ = np.full((int(self.n_clusters), rows.shape[1]), np.nan)
        self.cluster_centers_[: len(used)] = centers[used]
        self.labels_ = new_id[unique_labels][inverse]

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Index of the nearest non-empty cluster centre for each row of X.

        Parameters
        ----------
        X : array_like of float, shape (n, F)
            Feature rows.

        Returns
        -------
        ndarray of int, shape (n,)
            Cluster ids in ``0 .. n_nonempty_ - 1``.
        """
        check_is_fitted(self, "cluster_centers_")
        centers = self.cluster_centers_[: self.n_nonempty_]
        return np.argmin(jaccard_distance(X, centers), axis=1)


class JaccardKMeans(_JaccardClusterer):
    """k-means with the weighted Jaccard distance, fit on distinct rows.

    Parameters
    ----------
    n_clusters : int, default 3
        Number of clusters K (Alg. 1 l.2).
    n_init : int, default 5
        Number of seeded runs; the one with the lowest total distance is kept.
    max_iter : int, default 100
        Maximum Lloyd iterations per run.
    random_state : int, numpy.random.Generator or None, default 0
        Seed of the single Generator used for all runs of a ``fit``.

    Attributes
    ----------
    labels_ : ndarray of int, shape (S,)
        Cluster of each state.
    cluster_centers_ : ndarray of float, shape (n_clusters, F)
        Member means; NaN rows for empty clusters.
    n_nonempty_ : int
        Number of non-empty clusters, ``min(n_clusters, n_unique_)``.
    inertia_ : float
        Total distance of the states to their centres, sum_s d(x_s, c_{k(s)}).
    n_iter_ : int
        Lloyd iterations of the kept run.
    n_unique_ : int
        Number of distinct feature rows.
    """

    def __init__(
        self,
        n_clusters: int = 3,
        n_init: int = 5,
        max_iter: int = 100,
        random_state: int | np.random.Generator | None = 0,
    ) -> None:
        self.n_clusters = n_clusters
        self.n_init = n_init
        self.max_iter = max_iter
        self.random_state = random_state

    def fit(self, X: np.ndarray) -> JaccardKMeans:
        """Cluster the states.

        Parameters
        ----------
        X : array_like, shape (S, F)
            Non-negative (typically binary) state features.

        Returns
        -------
        JaccardKMeans
            self.
        """
        rows, inverse, weights = self._prepare(X)
        k = int(self.n_clusters)
        if len(rows) <= k:
            # Every distinct row is its own cluster; the rest are empty.
            self.inertia_, self.n_iter_ = 0.0, 0
            self._finish(rows, inverse, np.arange(len(rows)), rows)
            return self
        rng = np.random.default_rng(self.random_state)
        best: tuple[float, np.ndarray, np.ndarray, int] | None = None
        for _ in range(max(1, int(self.n_init))):
            run = self._lloyd(rows, weights, self._seed_centers(rows, weights, k, rng))
            if best is None or run[0] < best[0]:
                best = run
        assert best is not None
        self.inertia_, labels, centers, self.n_iter_ = best
        self._finish(rows, inverse, labels, centers)
        return self

    @staticmethod
    def _seed_centers(
        rows: np.ndarray, weights: np.ndarray, k: int, rng: np.random.Generator
    ) -> np.ndarray:
        """k-means++ seeding with the Jaccard distance, states weighted by multiplicity."""
        chosen = [int(rng.choice(len(rows), p=weights / weights.sum()))]
        nearest = jaccard_distance(rows, rows[chosen])[:, 0]
        for _ in range(1, k):
            # k-means++: next centre drawn with probability proportional to w * D(x)^2.
            mass = weights * nearest**2
            chosen.append(int(rng.choice(len(rows), p=mass / mass.sum())))
            nearest = np.minimum(nearest, jaccard_distance(rows, rows[chosen[-1:]])[:, 0])
        return rows[chosen].copy()

    def _lloyd(
        self, rows: np.ndarray, weights: np.ndarray, centers: np.ndarray
    ) -> tuple[float, np.ndarray, np.ndarray, int]:
        """Lloyd iterations: assign to the nearest centre, move centres to member means."""
        labels = np.full(len(rows), -1)
        n_iter = 0
        while n_iter < max(1, int(self.max_iter)):
            n_iter += 1
            dist = jaccard_distance(rows, centers)
            new_labels = np.argmin(dist, axis=1)
            self._refill_empty(new_labels, dist, len(centers))
            if np.array_equal(new_labels, labels):
                break
            labels = new_labels
            # Centroid = weighted mean of the member states (k-means update step).
            members = np.eye(len(centers))[labels] * weights[:, None]
            centers = (members.T @ rows) / members.sum(axis=0)[:, None]
        dist = jaccard_distance(rows, centers)[np.arange(len(rows)), labels]
        return float(weights @ dist), labels, centers, n_iter

    @staticmethod
    def _refill_empty(labels: np.ndarray, dist: np.ndarray, k: int) -> None:
        """Give each empty cluster the row farthest from its centre (in place), as sklearn does."""
        for cluster in np.flatnonzero(np.bincount(labels, minlength=k) == 0):
            sizes = np.bincount(labels, minlength=k)
            own = dist[np.arange(len(labels)), labels]
            own[sizes[labels] < 2] = -1.0  # never empty another cluster
            labels[int(np.argmax(own))] = cluster


class KCenters(_JaccardClusterer):
    """Greedy farthest-point (Gonzalez) k-centers with the weighted Jaccard distance.

    Parameters
    ----------
    n_clusters : int, default 3
        Number of clusters K (Alg. 1 l.2).
    random_state : int, numpy.random.Generator or None, default 0
        Seed of the Generator that draws the first centre (a random state).

    Attributes
    ----------
    labels_ : ndarray of int, shape (S,)
        Cluster of each state (nearest centre).
    cluster_centers_ : ndarray of float, shape (n_clusters, F)
        Feature rows of the centres; NaN rows for empty clusters.
    n_nonempty_ : int
        Number of non-empty clusters, ``min(n_clusters, n_unique_)``.
    radius_ : float
        Largest distance of a state to its centre.
    n_unique_ : int
        Number of distinct feature rows.
    """

    def __init__(
        self, n_clusters: int = 3, random_state: int | np.random.Generator | None = 0
    ) -> None:
        self.n_clusters = n_clusters
        self.random_state = random_state

    def fit(self, X: np.ndarray) -> KCenters:
        """Cluster the states.

        Parameters
        ----------
        X : array_like, shape (S, F)
            Non-negative (typically binary) state features.

        Returns
        -------
        KCenters
            self.
        """
        rows, inverse, weights = self._prepare(X)
        k = min(int(self.n_clusters), len(rows))
        rng = np.random.default_rng(self.random_state)
        # Gonzalez: the first centre is a random state (rows weighted by multiplicity) ...
        chosen = [int(rng.choice(len(rows), p=weights / weights.sum()))]
        nearest = jaccard_distance(rows, rows[chosen])[:, 0]
        for _ in range(1, k):
            # ... then repeatedly the row farthest from all chosen centres (ties: lowest index).
            chosen.append(int(np.argmax(nearest)))
            nearest = np.minimum(nearest, jaccard_distance(rows, rows[chosen[-1:]])[:, 0])
        centers = rows[chosen]
        labels = np.argmin(jaccard_distance(rows, centers), axis=1)
        self.radius_ = float(nearest.max())
        self._finish(rows, inverse, labels, centers)
        return self


def make_clusterer(
    name: Literal["kmeans", "kcenters"],
    n_clusters: int,
    random_state: int | np.random.Generator | None = 0,
) -> JaccardKMeans | KCenters:
    """Build the clusterer called ``name`` ("kmeans" or "kcenters").

    Parameters
    ----------
    name : {"kmeans", "kcenters"}
        Which algorithm.
    n_clusters : int
        Number of clusters K.
    random_state : int, numpy.random.Generator or None, default 0
        Seed passed to the estimator.

    Returns
    -------
    JaccardKMeans or KCenters
        An unfitted estimator.
    """
    if name == "kmeans":
        return JaccardKMeans(n_clusters=n_clusters, random_state=random_state)
    if name == "kcenters":
        return KCenters(n_clusters=n_clusters, random_state=random_state)
    raise ValueError(f"unknown clusterer {name!r}; expected 'kmeans' or 'kcenters'")
