"""The shared intervals and tests against scipy's own implementations and coverage checks."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as sps

from orlcli import stats


def test_t_interval_matches_scipy() -> None:
    x = np.array([3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0])
    low, high = stats.t_interval(x)
    expected = sps.t.interval(0.95, x.size - 1, loc=x.mean(), scale=sps.sem(x))
    assert (low, high) == pytest.approx(expected, rel=1e-12)
    assert stats.t_interval([1.0]) is None


def test_t_band_is_per_column() -> None:
    rng = np.random.default_rng(0)
    values = rng.standard_normal((10, 3))
    _mean, low, high = stats.t_band(values)
    for column in range(3):
        assert (low[column], high[column]) == pytest.approx(stats.t_interval(values[:, column]))
    single_mean, single_low, single_high = stats.t_band(values[:1])
    assert np.array_equal(single_low, single_mean)
    assert np.array_equal(single_high, single_mean)


@pytest.mark.slow
def test_median_interval_covers_at_least_the_level() -> None:
    rng = np.random.default_rng(1)
    hits = 0
    for _ in range(2000):
        bounds = stats.median_interval(rng.exponential(size=15))
        hits += bounds[0] <= np.log(2.0) <= bounds[1]  # the exponential's true median
    assert hits / 2000 >= 0.94
    assert stats.median_interval([1.0, 2.0]) is None  # too few values for 95%


def test_bootstrap_interval_stays_inside_skewed_positive_data() -> None:
    evaluations = [1188, 1201, 1463, 1500, 2879, 1300, 1250, 1320, 14000]
    low, high = stats.bootstrap_mean_interval(evaluations)
    assert low > 0  # the t-interval of these numbers reaches below zero
    assert stats.t_interval(evaluations)[0] < 0
    assert min(evaluations) <= low < np.mean(evaluations) < high <= max(evaluations)
    assert stats.bootstrap_mean_interval(evaluations) == (low, high)  # deterministic
    assert stats.bootstrap_mean_interval([17.0, 18.0]) is None  # too few distinct values
    assert stats.bootstrap_mean_interval([5.0, 5.0, 5.0, 6.0]) is None


def test_welch_and_mann_whitney_match_scipy() -> None:
    rng = np.random.default_rng(2)
    a, b = rng.normal(0, 1, 12), rng.normal(0.5, 2, 9)
    p, (low, high) = stats.welch(a, b)
    assert p == pytest.approx(sps.ttest_ind(b, a, equal_var=False).pvalue, rel=1e-10)
    assert low < b.mean() - a.mean() < high
    u, p_u = stats.mann_whitney(a, b)
    reference = sps.mannwhitneyu(a, b, alternative="two-sided")
    assert (u, p_u) == pytest.approx((reference.statistic, reference.pvalue))
    assert stats.mann_whitney([1.0, 1.0], [1.0]) == (1.0, 1.0)
    assert stats.mann_whitney([], [1.0]) is None


def test_t_interval_is_kept_inside_the_support() -> None:
    lengths = [500.0, 500.0, 500.0, 420.0, 500.0]
    low, high = stats.t_interval(lengths, support=(0.0, 500.0))
    assert high == 500.0
    assert low == stats.t_interval(lengths)[0]
    assert stats.t_interval(lengths)[1] > 500.0
