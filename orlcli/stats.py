"""Confidence intervals and tests shared by every command's summaries and figures.

One implementation each: Student-t intervals (scalar and per column, for bands
over runs), the distribution-free median interval, a BCa bootstrap interval for
skewed positive quantities, Welch's t-test and the Mann-Whitney U test. All are
deterministic functions of the data (the bootstrap uses a fixed internal seed).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

#: The bootstrap's resampling stream is fixed, so an interval depends on the data alone.
BOOTSTRAP_SEED = 20080913
BOOTSTRAP_RESAMPLES = 9999


def t_band(values: ArrayLike, level: float = 0.95) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over axis 0 and the ends of its Student-t interval, per column.

    With fewer than two rows the band collapses onto the mean.
    """
    from scipy import stats

    rows = np.asarray(values, dtype=float)
    mean = rows.mean(axis=0)
    n = rows.shape[0]
    if n < 2:
        return mean, np.array(mean, copy=True), np.array(mean, copy=True)
    half = stats.t.ppf(0.5 + level / 2, n - 1) * rows.std(axis=0, ddof=1) / math.sqrt(n)
    return mean, mean - half, mean + half


def t_interval(
    values: ArrayLike,
    level: float = 0.95,
    support: tuple[float, float] | None = None,
) -> tuple[float, float] | None:
    """Student-t interval of the mean; None with fewer than two values.

    ``support`` is the range the mean can take (say, 0..500 steps): the interval is
    intersected with it, which keeps its coverage and drops impossible values.
    """
    sample = np.asarray(values, dtype=float)
    if sample.size < 2:
        return None
    _, lows, highs = t_band(sample, level)
    low, high = float(lows), float(highs)
    if support is not None:
        low, high = max(low, support[0]), min(high, support[1])
    return low, high


def median_interval(values: ArrayLike, level: float = 0.95) -> tuple[float, float] | None:
    """Distribution-free interval [x_(j), x_(n+1-j)] for the median.

    ``j`` is the largest rank with P(Binomial(n, 1/2) < j) <= (1 - level)/2, so
    the coverage is at least ``level``; None when n is too small for any j.
    """
    from scipy import stats

    ordered = np.sort(np.asarray(values, dtype=float))
    n = ordered.size
    j = 0
    while j + 1 <= n and stats.binom.cdf(j, n, 0.5) <= (1 - level) / 2:
        j += 1
    if j == 0:
        return None
    return float(ordered[j - 1]), float(ordered[n - j])


def bootstrap_mean_interval(values: ArrayLike, level: float = 0.95) -> tuple[float, float] | None:
    """BCa bootstrap interval of the mean: stays inside the data's range for skewed samples.

    A t-interval of evaluations-to-solve can reach below zero when one trial is
    slow; the bootstrap does not. None with fewer than three distinct values, where
    resampling cannot say anything useful.
    """
    from scipy import stats

    sample = np.asarray(values, dtype=float)
    if np.unique(sample).size < 3:
        return None
    result = stats.bootstrap(
        (sample,),
        np.mean,
        n_resamples=BOOTSTRAP_RESAMPLES,
        confidence_level=level,
        method="BCa",
        rng=np.random.default_rng(BOOTSTRAP_SEED),
    )
    low, high = result.confidence_interval
    if not (math.isfinite(low) and math.isfinite(high)):
        return None
    return float(low), float(high)


def welch(
    first: ArrayLike, second: ArrayLike, level: float = 0.95
) -> tuple[float, list[float]] | tuple[None, None]:
    """Welch's t-test: (two-sided p, interval of mean(second) - mean(first)); (None, None)
    if undefined."""
    from scipy import stats

    a, b = np.asarray(first, float), np.asarray(second, float)
    if a.size < 2 or b.size < 2:
        return None, None
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    diff = float(b.mean() - a.mean())
    if va + vb == 0.0:
        return (1.0 if diff == 0.0 else 0.0), [diff, diff]
    se = math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
    p = float(2 * stats.t.sf(abs(diff) / se, df))
    half = float(stats.t.ppf(0.5 + level / 2, df)) * se
    return p, [diff - half, diff + half]


def mann_whitney(first: ArrayLike, second: ArrayLike) -> tuple[float, float] | None:
    """Two-sided Mann-Whitney U test: (U of first, p); p = 1 when every value is the same."""
    from scipy import stats

    a, b = np.asarray(first, float), np.asarray(second, float)
    if a.size < 1 or b.size < 1:
        return None
    if np.all(a == a[0]) and np.all(b == a[0]):
        return float(a.size * b.size / 2.0), 1.0
    result = stats.mannwhitneyu(a, b, alternative="two-sided")
    return float(result.statistic), float(result.pvalue)


def wilson_interval(successes: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (stays inside [0, 1], fine at 0 or n)."""
    from scipy import stats

    if n < 1 or not 0 <= successes <= n:
        raise ValueError("need 0 <= successes <= n and n >= 1")
    z = float(stats.norm.ppf(0.5 + level / 2))
    p = successes / n
    denominator = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    # At 0 (or n) successes the bound is exactly 0 (or 1); centre - half only rounds to it.
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return low, high


def two_proportions(
    successes_a: int, n_a: int, successes_b: int, n_b: int
) -> tuple[float | None, float | None, float]:
    """Pearson chi-square (no continuity correction) and Fisher's exact test of a 2x2 table.

    Returns (chi2, chi-square p, Fisher p). The chi-square test is undefined when a
    column of the table is empty (both samples all successes or all failures): then
    chi2 and its p are None and only Fisher's p (1.0 there) is given.
    """
    from scipy import stats

    table = np.array([[successes_a, n_a - successes_a], [successes_b, n_b - successes_b]])
    fisher_p = float(stats.fisher_exact(table)[1])
    if np.any(table.sum(axis=0) == 0):
        return None, None, fisher_p
    chi2, p, _, _ = stats.chi2_contingency(table, correction=False)
    return float(chi2), float(p), fisher_p


# ----------------------------------------------------------------------------- intervals


@dataclass(frozen=True)
class Interval:
    """A point estimate and a 95% confidence interval (None when undefined)."""

    estimate: float | None
    low: float | None
    high: float | None
    method: str
    n: int = 0  # values the estimate is over (0: none, so every number above is null)


def _interval(
    values: ArrayLike,
    method: str,
    estimate: Callable[[np.ndarray], float],
    bounds_of: Callable[[np.ndarray], tuple[float, float] | None],
) -> Interval:
    """``estimate(values)`` in the ``method`` interval ``bounds_of`` gives (None: no values)."""
    a = np.asarray(values, dtype=np.float64)
    if a.size == 0:
        return Interval(None, None, None, method, 0)
    low, high = bounds_of(a) or (None, None)
    return Interval(float(estimate(a)), low, high, method, int(a.size))


def mean_ci(
    values: ArrayLike, level: float = 0.95, support: tuple[float, float] | None = None
) -> Interval:
    """Mean with a Student-t interval over independent trials, kept inside ``support``."""
    return _interval(values, "t", np.mean, lambda a: t_interval(a, level, support))


def skewed_mean_ci(values: ArrayLike, level: float = 0.95) -> Interval:
    """Mean with a BCa bootstrap interval (for skewed positive values, e.g. evaluations)."""
    return _interval(values, "BCa bootstrap", np.mean, lambda a: bootstrap_mean_interval(a, level))


def median_ci(values: ArrayLike, level: float = 0.95) -> Interval:
    """Median with the distribution-free order-statistic interval (``median_interval``)."""
    return _interval(values, "order statistics", np.median, lambda a: median_interval(a, level))


# ----------------------------------------------------------------------------- riverswim


def mean_sd_ci(
    values: ArrayLike, level: float = 0.95, support: tuple[float, float] | None = None
) -> dict[str, object]:
    """``{"n", "mean", "sd", "ci95"}`` of a sample as summary.json states it.

    The mean, the sample standard deviation and the Student-t interval of the mean
    (``t_interval``), intersected with ``support``, the range the quantity can take (a
    non-negative quantity's interval never reaches below 0); ``sd`` and ``ci95`` are
    None with fewer than two values, and the mean is NaN for none.
    """
    x = np.asarray(values, dtype=float)
    n = x.size
    mean = float(x.mean()) if n else math.nan
    if n < 2:
        return {"n": n, "mean": mean, "sd": None, "ci95": None}
    bounds = t_interval(x, level, support)  # two values or more: never None
    interval = None if bounds is None else list(bounds)
    return {"n": n, "mean": mean, "sd": float(x.std(ddof=1)), "ci95": interval}
