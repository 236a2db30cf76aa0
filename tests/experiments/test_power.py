"""Power of the planned rANOVA: cases with known answers."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from app.experiments.power import estimate_effect, participants_for_power, rm_anova_power


def test_two_conditions_are_the_paired_t_test_34_participants_for_dz_half() -> None:
    # Cohen's table: a paired t-test with d_z = 0.5 needs 34 pairs for 80% power (alpha .05)
    assert participants_for_power(2, 0.25) == 34
    t_crit = stats.t.ppf(0.975, 33)
    paired = stats.nct.sf(t_crit, 33, 0.5 * np.sqrt(34)) + stats.nct.cdf(-t_crit, 33,
                                                                          0.5 * np.sqrt(34))
    assert rm_anova_power(34, 2, 0.25) == pytest.approx(paired, abs=1e-9)


def test_no_effect_has_the_power_alpha_and_no_sample_size() -> None:
    assert rm_anova_power(30, 4, 0.0) == pytest.approx(0.05)
    assert participants_for_power(4, 0.0) is None


def test_the_estimate_recovers_a_known_table() -> None:
    # condition effects (-1, 0, 1) plus participant offsets; errors with known sums of squares
    n, k = 6, 3
    effects = np.array([-1.0, 0.0, 1.0])
    errors = np.array([[1, -1, 0], [-1, 1, 0], [0, 1, -1], [0, -1, 1], [1, 0, -1], [-1, 0, 1]],
                      dtype=float) * 0.5
    table = np.arange(n)[:, None] * 3.0 + effects[None, :] + errors
    est = estimate_effect(table)
    ss_condition, ss_error = n * 2.0, float((errors ** 2).sum())
    ms_error = ss_error / ((n - 1) * (k - 1))
    assert pytest.approx((ss_condition / 2) / ms_error) == est.F
    assert est.partial_eta2 == pytest.approx(ss_condition / (ss_condition + ss_error))
    assert est.lambda_1 == pytest.approx((ss_condition / ms_error - 2) / n)
    assert est.power_at_n == pytest.approx(rm_anova_power(n, k, est.lambda_1))
    assert est.n_for_power == participants_for_power(k, est.lambda_1)


def test_the_estimate_is_unbiased_on_simulated_studies() -> None:
    rng = np.random.default_rng(0)
    means, sigma, n = np.array([0.0, 0.3, 0.6, 0.9]), 1.0, 20
    true_lambda = float(((means - means.mean()) ** 2).sum()) / sigma ** 2
    estimates = [estimate_effect(rng.normal(means, sigma, size=(n, 4))
                                 + rng.normal(0, 2, size=(n, 1))).lambda_1 for _ in range(400)]
    assert np.mean(estimates) == pytest.approx(true_lambda, rel=0.15)


def test_a_table_without_error_variance_or_too_small_is_refused() -> None:
    assert estimate_effect(np.array([[1.0, 2.0], [3.0, 4.0], [0.0, 1.0]])) is None
    with pytest.raises(ValueError, match="at least 2 x 2"):
        estimate_effect(np.ones((1, 3)))
    with pytest.raises(ValueError, match="non-finite"):
        estimate_effect(np.array([[1.0, np.nan], [2.0, 3.0]]))
