"""Clustering states with the Jaccard distance (Alg. 1 l.2)."""

from __future__ import annotations

import numpy as np
import pytest

from app.afs.clustering import JaccardKMeans, KCenters, jaccard_distance, make_clusterer

#: Vase-like state features (vase, carpet): 10 plain, 3 vase-on-carpet, 5 vase-only states.
VASE = np.array([[0, 0]] * 10 + [[1, 1]] * 3 + [[1, 0]] * 5)


def _three_groups(rng: np.random.Generator, n: int = 90) -> tuple[np.ndarray, np.ndarray]:
    """Binary rows in one of three disjoint blocks of four features, each with a marker bit.

    Rows of one group share their marker (distance < 1), rows of different groups share nothing
    (distance 1).
    """
    group = rng.integers(0, 3, size=n)
    X = np.zeros((n, 12), dtype=int)
    for i, g in enumerate(group):
        bits = rng.random(4) < 0.6
        bits[0] = True
        X[i, 4 * g : 4 * g + 4] = bits
    return X, group


def _same_partition(a: np.ndarray, b: np.ndarray) -> bool:
    return np.array_equal(a[:, None] == a[None, :], b[:, None] == b[None, :])


def test_jaccard_distance_hand_values() -> None:
    A = np.array([[1, 1], [0, 0], [1, 0], [0.5, 1]])
    got = jaccard_distance(A, np.array([[1, 0], [0, 0]]))
    np.testing.assert_allclose(
        got,
        [
            [0.5, 1.0],  # 1 - 1/2; vs all-zero: 1 - 0/2
            [1.0, 0.0],  # both all-zero -> 0
            [0.0, 1.0],  # identical
            [0.75, 1.0],  # Ruzicka: 1 - (0.5 + 0) / (1 + 1)
        ],
    )
    np.testing.assert_allclose(jaccard_distance([[1, 0, 1]], [[1, 1, 0]]), [[1 - 1 / 3]])


def test_jaccard_distance_is_a_symmetric_dissimilarity() -> None:
    X = np.random.default_rng(0).integers(0, 2, size=(30, 5))
    D = jaccard_distance(X, X)
    np.testing.assert_allclose(D, D.T)
    np.testing.assert_allclose(np.diag(D), 0.0)
    assert ((D >= 0) & (D <= 1)).all()


@pytest.mark.parametrize("name", ["kmeans", "kcenters"])
def test_vase_rows_give_three_pure_clusters(name: str) -> None:
    model = make_clusterer(name, n_clusters=3, random_state=0).fit(VASE)
    assert model.n_nonempty_ == 3
    _, row_id = np.unique(VASE, axis=0, return_inverse=True)
    assert _same_partition(model.labels_, row_id.reshape(-1))
    # Each centre is its members' feature row.
    np.testing.assert_allclose(model.cluster_centers_[model.labels_], VASE)


@pytest.mark.parametrize("name", ["kmeans", "kcenters"])
def test_same_seed_gives_the_same_clustering(name: str) -> None:
    X = np.random.default_rng(1).integers(0, 2, size=(300, 6))
    a = make_clusterer(name, n_clusters=5, random_state=7).fit(X)
    b = make_clusterer(name, n_clusters=5, random_state=7).fit(X)
    np.testing.assert_array_equal(a.labels_, b.labels_)
    np.testing.assert_array_equal(a.cluster_centers_, b.cluster_centers_)


def test_kcenters_seed_changes_the_first_centre() -> None:
    X = np.random.default_rng(2).integers(0, 2, size=(300, 6))
    partitions = [KCenters(n_clusters=4, random_state=s).fit(X).labels_ for s in range(6)]
    assert any(not _same_partition(partitions[0], p) for p in partitions[1:])


@pytest.mark.parametrize("name", ["kmeans", "kcenters"])
def test_more_clusters_than_distinct_rows_leaves_empty_clusters(name: str) -> None:
    model = make_clusterer(name, n_clusters=6, random_state=0).fit(VASE)
    assert model.n_nonempty_ == 3
    assert set(model.labels_) == {0, 1, 2}  # only the first n_nonempty_ ids are used
    assert model.cluster_centers_.shape == (6, 2)
    assert np.isnan(model.cluster_centers_[3:]).all()
    assert not np.isnan(model.cluster_centers_[:3]).any()
    np.testing.assert_array_equal(model.predict(VASE), model.labels_)


@pytest.mark.parametrize("name", ["kmeans", "kcenters"])
def test_identical_rows_share_a_cluster(name: str) -> None:
    rng = np.random.default_rng(3)
    X = rng.integers(0, 2, size=(12, 5))[rng.integers(12, size=400)]
    model = make_clusterer(name, n_clusters=4, random_state=0).fit(X)
    _, row_id = np.unique(X, axis=0, return_inverse=True)
    row_id = row_id.reshape(-1)
    for r in np.unique(row_id):
        assert len(np.unique(model.labels_[row_id == r])) == 1
    assert model.n_nonempty_ == 4
    assert set(model.labels_) == {0, 1, 2, 3}


def test_kmeans_recovers_separated_groups() -> None:
    X, group = _three_groups(np.random.default_rng(4))
    model = JaccardKMeans(n_clusters=3, random_state=0).fit(X)
    assert _same_partition(model.labels_, group)
    members = X[model.labels_ == 0]
    np.testing.assert_allclose(model.cluster_centers_[0], members.mean(axis=0))
    np.testing.assert_array_equal(model.predict(X), model.labels_)
    expected = jaccard_distance(X, model.cluster_centers_)[np.arange(len(X)), model.labels_]
    assert model.inertia_ == pytest.approx(expected.sum())


def test_kcenters_recovers_separated_groups_and_uses_data_rows_as_centres() -> None:
    X, group = _three_groups(np.random.default_rng(5))
    model = KCenters(n_clusters=3, random_state=0).fit(X)
    assert _same_partition(model.labels_, group)
    assert all((c == X).all(axis=1).any() for c in model.cluster_centers_)
    assert model.radius_ < 1.0
    np.testing.assert_array_equal(model.predict(X), model.labels_)


def test_make_clusterer_rejects_unknown_names_and_bad_input() -> None:
    assert isinstance(make_clusterer("kmeans", 2, 0), JaccardKMeans)
    assert isinstance(make_clusterer("kcenters", 2, 0), KCenters)
    with pytest.raises(ValueError, match="unknown clusterer"):
        make_clusterer("dbscan", 2, 0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="non-negative"):
        JaccardKMeans().fit(np.array([[1, -1]]))
    with pytest.raises(ValueError, match="n_clusters"):
        KCenters(n_clusters=0).fit(VASE)
