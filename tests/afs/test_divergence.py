"""Label PMFs and the smoothed KL divergence (Eq. 2), against the paper's worked example."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.afs.divergence import (
    KL_EPSILON,
    kl_divergence,
    label_divergence,
    label_pmf,
    smooth_pmf,
)


def test_label_pmf_reproduces_worked_example() -> None:
    # Sec. "Critical States Selection": p^t(s) = [2,0,0,0], q^{t-1}(s) = [0,0,0,0].
    np.testing.assert_allclose(label_pmf(np.array([2, 0, 0, 0])), [0.75, 0.0, 0.25])
    np.testing.assert_allclose(label_pmf(np.array([0, 0, 0, 0])), [1.0, 0.0, 0.0])


def test_kl_divergence_matches_hand_computation_on_worked_example() -> None:
    eps = 1e-3
    assert eps == KL_EPSILON
    # Smoothed PMFs (x + eps) / (1 + 3 eps), written out by hand.
    p = [0.751 / 1.003, 0.001 / 1.003, 0.251 / 1.003]
    q = [1.001 / 1.003, 0.001 / 1.003, 0.001 / 1.003]
    by_hand = p[0] * math.log(0.751 / 1.001) + p[1] * math.log(1.0) + p[2] * math.log(251.0)
    got = kl_divergence(np.array([0.75, 0.0, 0.25]), np.array([1.0, 0.0, 0.0]))
    assert got.shape == ()
    assert float(got) == pytest.approx(by_hand, rel=1e-12)
    assert float(got) == pytest.approx(1.16756, abs=1e-4)
    np.testing.assert_allclose(np.sum(p), 1.0)
    np.testing.assert_allclose(q, smooth_pmf([1.0, 0.0, 0.0]))


def test_label_divergence_chains_pmf_and_kl() -> None:
    got = label_divergence(np.array([[2, 0, 0, 0]]), np.array([[0, 0, 0, 0]]))
    np.testing.assert_allclose(got, kl_divergence([0.75, 0, 0.25], [1, 0, 0])[None])


def test_label_pmf_counts_only_masked_entries() -> None:
    labels = np.array([[2, 0, 0, -1], [1, 1, 7, 0]])  # -1 and 7 sit on invalid actions
    mask = np.array([[True, True, True, False], [True, True, False, True]])
    np.testing.assert_allclose(label_pmf(labels, mask), [[2 / 3, 0, 1 / 3], [1 / 3, 2 / 3, 0]])


def test_label_pmf_is_vectorised_over_leading_axes() -> None:
    rng = np.random.default_rng(0)
    labels = rng.integers(0, 3, size=(4, 50, 6))
    mask = rng.random((4, 50, 6)) < 0.8
    mask[..., 0] = True
    got = label_pmf(labels, mask)
    assert got.shape == (4, 50, 3)
    for i in range(4):
        for s in range(50):
            row = labels[i, s][mask[i, s]]
            np.testing.assert_allclose(got[i, s], np.bincount(row, minlength=3) / row.size)


def test_label_pmf_broadcasts_a_mask_over_states() -> None:
    labels = np.array([[0, 2, 1], [2, 2, 2]])
    np.testing.assert_allclose(
        label_pmf(labels, np.array([True, True, False])), [[0.5, 0, 0.5], [0, 0, 1]]
    )


def test_label_pmf_refuses_rows_without_counted_entries() -> None:
    labels = np.array([[0, 1], [2, 2]])
    mask = np.array([[True, True], [False, False]])
    with pytest.raises(ValueError, match="no counted entry"):
        label_pmf(labels, mask)
    pmf = label_pmf(labels, mask, on_empty="nan")
    np.testing.assert_allclose(pmf[0], [0.5, 0.5, 0])
    assert np.isnan(pmf[1]).all()
    kl = kl_divergence(pmf, np.array([1.0, 0, 0]))
    assert np.isfinite(kl[0]) and np.isnan(kl[1])


def test_label_pmf_rejects_bad_codes_and_options() -> None:
    with pytest.raises(ValueError, match="label codes"):
        label_pmf(np.array([0, 3]))
    with pytest.raises(ValueError, match="integer"):
        label_pmf(np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match="on_empty"):
        label_pmf(np.array([0, 1]), on_empty="zero")  # type: ignore[arg-type]


def test_kl_divergence_is_zero_on_agreement_and_positive_otherwise() -> None:
    rng = np.random.default_rng(1)
    p = rng.dirichlet(np.ones(3), size=200)
    q = rng.dirichlet(np.ones(3), size=200)
    np.testing.assert_allclose(kl_divergence(p, p), 0.0, atol=1e-15)
    assert (kl_divergence(p, q) > 0).all()


def test_kl_divergence_is_bounded_by_the_smoothing() -> None:
    # Worst case: all mass on different categories gives ln((1 + eps) / eps) / (1 + 3 eps).
    worst = kl_divergence(np.eye(3), np.roll(np.eye(3), 1, axis=0))
    np.testing.assert_allclose(worst, math.log(1.001 / 0.001) / 1.003)
    rng = np.random.default_rng(2)
    p, q = rng.dirichlet(np.ones(3) / 3, size=(2, 500))
    assert (kl_divergence(p, q) <= worst[0] + 1e-12).all()
    assert math.isinf(float(kl_divergence([1, 0, 0], [0, 1, 0], epsilon=0.0)))
    assert float(kl_divergence([1, 0, 0], [1, 0, 0], epsilon=0.0)) == 0.0


def test_kl_divergence_rejects_wrong_category_count() -> None:
    with pytest.raises(ValueError, match="3 categories"):
        kl_divergence(np.ones(4) / 4, np.ones(4) / 4)
    with pytest.raises(ValueError, match="epsilon"):
        smooth_pmf([1, 0, 0], epsilon=-1.0)
