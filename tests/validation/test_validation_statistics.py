"""The Monte Carlo's statistics against their oracles: scipy's exact interval, a simulated coverage, known indices."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from twin.validation.statistics import (bins_for, exceedance, first_order_index, order_statistic_ranks,
                                        quantile_interval, spearman)


@pytest.mark.parametrize("k,n", [(0, 1), (0, 50), (1, 50), (7, 100), (100, 100), (3, 1000)])
@pytest.mark.parametrize("confidence", [0.95, 0.9])
def test_the_exceedance_interval_is_scipys_clopper_pearson(k, n, confidence):
    e = exceedance(k, n, confidence=confidence)
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=confidence, method="exact")
    assert (e["low"], e["high"]) == (ci.low, ci.high)
    assert e["estimate"] == k / n and e["exceedances"] == k and e["samples"] == n


def test_zero_exceedances_in_300_samples_bound_the_probability_below_one_and_a_quarter_percent():
    # the rule of three: 0 of n gives an upper bound of about 3.7 / n at 95 % two-sided (-ln 0.025 / n)
    e = exceedance(0, 300)
    assert e["low"] == 0.0 and e["high"] == pytest.approx(1 - 0.025 ** (1 / 300), rel=1e-9)
    assert e["high"] < 0.0125
    assert exceedance(0, 0)["estimate"] is None


def test_the_order_statistic_ranks_are_the_tightest_with_both_tails_in_bounds():
    n, q = 100, 0.5
    low, high, coverage = order_statistic_ranks(n, q)
    b = stats.binom(n, q)
    assert b.cdf(low - 1) <= 0.025 < b.cdf(low)  # one rank higher breaks the lower tail
    assert b.sf(high - 1) <= 0.025 < b.sf(high - 2)
    assert coverage == pytest.approx(b.cdf(high - 1) - b.cdf(low - 1), abs=1e-15) and coverage >= 0.95
    assert (low, high) == (40, 61)  # the textbook ranks for the median of 100
    assert order_statistic_ranks(100, 0.99)[1] is None  # 100 samples cannot bound the 99 % quantile from above


@pytest.mark.parametrize("q", [0.5, 0.95, 0.99])
def test_quantile_intervals_cover_the_true_quantile_at_their_stated_rate(q):
    rng = np.random.default_rng(20261225)
    n, reps = 400, 2000
    truth = stats.expon.ppf(q)
    draws = np.sort(rng.exponential(size=(reps, n)), axis=1)
    low, high, coverage = order_statistic_ranks(n, q)
    lo = draws[:, low - 1] if low is not None else np.full(reps, -np.inf)
    hi = draws[:, high - 1] if high is not None else np.full(reps, np.inf)
    covered = np.mean((lo <= truth) & (truth <= hi))
    assert coverage >= 0.95
    assert abs(covered - coverage) < 3.5 * np.sqrt(coverage * (1 - coverage) / reps)
    one = quantile_interval(draws[0], q)  # the same ranks through the public function
    assert (one["low_rank"], one["high_rank"], one["coverage"]) == (low, high, coverage)
    assert one["low"] == draws[0, low - 1] and one["estimate"] == np.quantile(draws[0], q, method="inverted_cdf")


def test_an_unbounded_sample_leaves_the_interval_valid_and_marks_its_side():
    values = [0.01 * i for i in range(1, 100)] + [np.inf]
    r = quantile_interval(values, 0.5)
    assert r["low"] == pytest.approx(0.01 * r["low_rank"]) and r["estimate"] == pytest.approx(0.5)
    top = quantile_interval(values, 0.95)
    assert top["high"] is None or top["high_rank"] < 100
    assert quantile_interval([], 0.5)["estimate"] is None


def test_the_sensitivity_index_recovers_a_linear_functions_indices():
    rng = np.random.default_rng(7)
    x = rng.uniform(size=(3, 4000))
    y = x[0] + 0.1 * x[1]  # S1 = 1 / 1.01 = 0.990, S2 = 0.0099, S3 = 0 (x[2] unused)
    s = [first_order_index(xi, y, bins=20) for xi in x]
    assert s[0] == pytest.approx(1 / 1.01, abs=0.01)
    assert s[1] == pytest.approx(0.01 / 1.01, abs=0.006)
    assert s[2] < 0.006
    assert spearman(x[0], y) > 0.98 and abs(spearman(x[2], y)) < 0.05


def test_the_index_sees_an_influence_the_rank_correlation_misses():
    rng = np.random.default_rng(8)
    x = rng.uniform(-1.0, 1.0, size=4000)
    y = x ** 2  # E[Y | X] = Y: S = 1, but no monotone trend
    assert first_order_index(x, y, bins=20) > 0.97
    assert abs(spearman(x, y)) < 0.05


def test_the_index_refuses_what_it_cannot_estimate():
    assert first_order_index(np.ones(100), np.arange(100.0), bins=10) is None
    assert first_order_index(np.arange(10.0), np.arange(10.0), bins=10) is None
    assert bins_for(100, 10) == 10 and bins_for(30, 10) == 6 and bins_for(9, 10) is None
    assert spearman([1.0, 2.0], [1.0, 2.0]) is None
