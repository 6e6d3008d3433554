"""The fit's intervals (``twin.calibration.intervals``) against computations written out here.

The correlation length by the autocorrelation summed directly (no FFT), the
Newey-West covariance by its double sum, the unidentified directions by the
rank of the Jacobian, the values' intervals by Student's t from ``scipy.stats``.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import stats

from twin.calibration.intervals import NULL_WEIGHT, correlation_lag, sandwich_covariance, value_intervals


def _direct_lag(residual: np.ndarray, cap: int) -> int:
    """The first lag where the larger angle's autocorrelation sum_i c_i c_(i+k) / sum_i c_i^2 is below 0.05."""
    worst = 1
    for column in residual.T:
        c = column - column.mean()
        denom = float(c @ c)
        if denom == 0:
            continue
        for k in range(cap + 1):
            if float(c[: c.size - k] @ c[k:]) / denom < 0.05:
                worst = max(worst, k)
                break
        else:
            worst = max(worst, cap)
    return min(worst, cap)


def test_the_correlation_length_is_the_direct_autocorrelations_first_lag_below_5_percent():
    rng = np.random.default_rng(11)
    white = rng.normal(size=600)
    held = np.repeat(rng.normal(size=30), 20)  # an encoder count held for 20 samples
    assert correlation_lag(np.column_stack([white, white]), cap=50) == _direct_lag(
        np.column_stack([white, white]), 50) == 1
    both = np.column_stack([white, held])
    lag = correlation_lag(both, cap=50)
    assert lag == _direct_lag(both, 50) and 12 <= lag <= 20  # the held angle sets it: about its 20 samples
    assert correlation_lag(both, cap=5) == 5  # capped
    assert correlation_lag(both, cap=lag + 1) == lag  # a cap just above it: the lag itself, found within the cap
    still = np.column_stack([np.zeros(600), held])  # a disc at rest reads one count: no correlation of its own
    assert correlation_lag(still, cap=50) == lag


def _newey_west(J: np.ndarray, r: np.ndarray, lag: int) -> np.ndarray:
    """``dof H^-1 S H^-1`` by its sums: ``S = sum_k g_k g_k' + sum_l (1 - l / (L + 1)) sum_k (g_k g_(k-l)' +
    g_(k-l) g_k')``, ``g_k`` the score of sample ``k`` (its two angles' rows)."""
    n = J.shape[1]
    rows = J.reshape(-1, 2, n)
    res = r.reshape(-1, 2)
    g = [rows[k].T @ res[k] for k in range(rows.shape[0])]
    S = sum(np.outer(gk, gk) for gk in g)
    for ell in range(1, lag + 1):
        w = 1.0 - ell / (lag + 1.0)
        for k in range(ell, len(g)):
            S = S + w * (np.outer(g[k], g[k - ell]) + np.outer(g[k - ell], g[k]))
    Hi = np.linalg.inv(J.T @ J)
    return r.size / (r.size - n) * Hi @ S @ Hi


def test_the_sandwich_is_the_newey_west_double_sum():
    rng = np.random.default_rng(5)
    J = rng.normal(size=(400, 3))
    r = np.repeat(rng.normal(size=40), 10)  # correlated over 10 rows (5 samples of two angles)
    for lag in (0, 1, 4):
        np.testing.assert_allclose(sandwich_covariance(J, r, lag=lag), _newey_west(J, r, lag), rtol=1e-10)
    # the lags matter here: the Bartlett terms add to the independent-residual covariance
    assert sandwich_covariance(J, r, lag=4)[0, 0] > 1.5 * sandwich_covariance(J, r, lag=0)[0, 0]


def test_an_unidentified_direction_makes_its_parameters_infinite_and_no_other():
    rng = np.random.default_rng(8)
    x, y = rng.normal(size=(2, 300))
    r = rng.normal(size=300)
    J = np.column_stack([x, 2 * x, y])  # columns 0 and 1 move the readings together: only 2 x0 + x1 is seen
    cov = sandwich_covariance(J, r, lag=2)
    assert np.isinf(cov[0, 0]) and np.isinf(cov[1, 1]) and np.isinf(cov[0, 2]) and np.isinf(cov[2, 1])
    # the third parameter's variance is that of the identified problem (columns 2 x and y), its own dof kept
    reduced = _newey_west(np.column_stack([x, y]), r, 2)
    assert cov[2, 2] == pytest.approx(reduced[1, 1] * (300 - 2) / (300 - 3), rel=1e-9)


@pytest.mark.parametrize("weight, touched", [(0.3 * NULL_WEIGHT, False), (3 * NULL_WEIGHT, True)])
def test_the_null_weight_decides_which_parameters_an_unidentified_direction_reaches(weight, touched):
    """A coordinate that weighs less than NULL_WEIGHT in the null direction keeps a finite variance, one that
    weighs more does not (between the threshold and the plain limit 0, where either would be infinite)."""
    rng = np.random.default_rng(9)
    x, y = rng.normal(size=(2, 300))
    eps = weight * math.sqrt(2.0)  # the null direction (1, -1, eps) / norm: eps / sqrt(2) is the weight
    J = np.column_stack([x, x + eps * y, y])
    r = rng.normal(size=300)
    cov = sandwich_covariance(J, r, lag=0)
    assert np.isinf(cov[0, 0]) and np.isinf(cov[1, 1])
    assert np.isinf(cov[2, 2]) == touched
    if not touched:  # its variance is that of the identified directions: numpy's pseudo-inverse of J^T J
        P = np.linalg.pinv(J.T @ J, rcond=1e-12, hermitian=True)
        g = J * r[:, None]
        S = g.reshape(-1, 2, 3).sum(axis=1)
        oracle = 300 / (300 - 3) * P @ (S.T @ S) @ P
        assert cov[2, 2] == pytest.approx(oracle[2, 2], rel=1e-6)


def test_the_value_intervals_are_students_t_through_the_map():
    A = np.array([[2.0, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 1.0, 3.0]])  # v3 depends on x2 and x3
    cov_x = np.array([[0.04, 0.0, 0.0], [0.0, 0.09, 0.01], [0.0, 0.01, 0.01]])
    cov, corr, half = value_intervals(SimpleNamespace(A=A), cov_x, dof=12)
    np.testing.assert_allclose(cov, A @ cov_x @ A.T, rtol=1e-14)
    sd = np.sqrt(np.diag(A @ cov_x @ A.T))
    np.testing.assert_allclose(half, stats.t.ppf(0.975, 12) * sd, rtol=1e-12)
    np.testing.assert_allclose(corr, (A @ cov_x @ A.T) / np.outer(sd, sd), rtol=1e-12)
    # an unidentified x2 (infinite variance): v2 and v3, which depend on it, have no interval; v1 keeps its own
    cov_x[1, :] = cov_x[:, 1] = np.inf
    cov, corr, half = value_intervals(SimpleNamespace(A=A), cov_x, dof=12)
    assert half[0] == pytest.approx(stats.t.ppf(0.975, 12) * 0.4, rel=1e-12) and np.isinf(half[1:]).all()
    assert corr[0, 0] == pytest.approx(1.0) and np.isnan(corr[1:, :]).all() and np.isnan(corr[:, 1:]).all()
