"""Power of the one-way repeated-measures ANOVA for a planned number of participants.

The study's objective measures (NSE penalty, occurrences) are compared across its conditions
with a one-way rANOVA (paper, Sec. "Analysis"). For ``n`` participants and ``k`` conditions,
under sphericity, F = MS_condition / MS_error has ``k - 1`` and ``(n - 1)(k - 1)`` degrees of
freedom and, when the condition means differ, the noncentrality

    lambda = n * sum_j (mu_j - mu)^2 / sigma_e^2 = n * lambda_1,

where sigma_e^2 is the error (participant x condition) variance: ``lambda_1`` is the
noncentrality one participant contributes, the effect size this module plans with (Cohen's
f^2 of the within factor times k). From a dry run of ``n_0`` participants it is estimated
without bias as ``lambda_1 = max(0, SS_condition / MS_error - (k - 1)) / n_0`` (the expected
value of SS_condition / sigma_e^2 is ``k - 1 + lambda``). Power is
``P(F'(k - 1, (n - 1)(k - 1), n * lambda_1) > F_crit(alpha))``. For ``k = 2`` this is the
paired t-test's power with ``lambda_1 = d_z^2`` (34 participants for d_z = 0.5 at 80%).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy import stats

ALPHA = 0.05
TARGET_POWER = 0.8
#: The largest number of participants searched for the target power.
MAX_PARTICIPANTS = 10_000


@dataclass(frozen=True)
class EffectEstimate:
    """The rANOVA of a dry run's (participant x condition) table and its planning figures."""

    n: int
    k: int
    F: float
    p: float
    partial_eta2: float
    lambda_1: float  # noncentrality per participant (bias-corrected)
    power_at_n: float  # power of the planned analysis with the dry run's n
    n_for_power: int | None  # participants for TARGET_POWER (None: not reached)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def rm_anova_power(n: int, k: int, lambda_1: float, alpha: float = ALPHA) -> float:
    """Power of the one-way rANOVA with ``n`` participants and ``k`` conditions.

    Parameters
    ----------
    n, k : int
        Participants (at least 2) and conditions (at least 2).
    lambda_1 : float
        Noncentrality per participant, ``sum_j (mu_j - mu)^2 / sigma_e^2``.
    alpha : float
        Significance level.

    Returns
    -------
    float
    """
    if n < 2 or k < 2:
        raise ValueError(f"power needs at least 2 participants and 2 conditions, got n={n}, "
                         f"k={k}")
    df1, df2 = k - 1, (n - 1) * (k - 1)
    critical = stats.f.ppf(1 - alpha, df1, df2)
    if lambda_1 <= 0:
        return float(alpha)
    return float(stats.ncf.sf(critical, df1, df2, n * lambda_1))


def participants_for_power(k: int, lambda_1: float, target: float = TARGET_POWER,
                           alpha: float = ALPHA) -> int | None:
    """The fewest participants whose rANOVA reaches ``target`` power (None: not by
    ``MAX_PARTICIPANTS``, e.g. no effect). Power grows with n, so a bisection finds it."""
    if lambda_1 <= 0 or rm_anova_power(MAX_PARTICIPANTS, k, lambda_1, alpha) < target:
        return None
    low, high = 2, MAX_PARTICIPANTS
    if rm_anova_power(low, k, lambda_1, alpha) >= target:
        return low
    while high - low > 1:
        mid = (low + high) // 2
        if rm_anova_power(mid, k, lambda_1, alpha) >= target:
            high = mid
        else:
            low = mid
    return high


def estimate_effect(table: np.ndarray, alpha: float = ALPHA,
                    target: float = TARGET_POWER) -> EffectEstimate | None:
    """The rANOVA of ``table`` (n participants x k conditions) and the planning figures.

    Returns None when the table has no error variance (every participant the same in every
    condition up to a constant), where neither F nor a power is defined.
    """
    table = np.asarray(table, dtype=float)
    if table.ndim != 2 or table.shape[0] < 2 or table.shape[1] < 2:
        raise ValueError(f"need a (participants x conditions) table of at least 2 x 2, got "
                         f"shape {table.shape}")
    if not np.isfinite(table).all():
        raise ValueError("the table has missing or non-finite values")
    n, k = table.shape
    grand = table.mean()
    ss_condition = n * float(((table.mean(axis=0) - grand) ** 2).sum())
    ss_subject = k * float(((table.mean(axis=1) - grand) ** 2).sum())
    ss_error = float(((table - grand) ** 2).sum()) - ss_condition - ss_subject
    df1, df2 = k - 1, (n - 1) * (k - 1)
    if ss_error <= 1e-12 * max(1.0, ss_condition):
        return None
    ms_error = ss_error / df2
    F = (ss_condition / df1) / ms_error
    lambda_1 = max(0.0, ss_condition / ms_error - df1) / n
    return EffectEstimate(n=n, k=k, F=float(F), p=float(stats.f.sf(F, df1, df2)),
                          partial_eta2=ss_condition / (ss_condition + ss_error),
                          lambda_1=lambda_1, power_at_n=rm_anova_power(n, k, lambda_1, alpha),
                          n_for_power=participants_for_power(k, lambda_1, target, alpha))
