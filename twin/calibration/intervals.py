"""The 95 % intervals of a fit: the estimate's covariance for residuals correlated over a few
samples (Newey-West), and the values' covariance, correlation and half-widths through ``v = A x + b``.

``sysid.calculate_intervals`` assumes independent residuals (``s^2 (J^T J)^-1``);
encoder readings of a disc that turns slowly or rests are not (the same count
for many samples), so the covariance here is the sandwich over the residual's
correlated lags, which is the toolbox's for independent residuals.
"""

from __future__ import annotations

import numpy as np
from scipy.special import stdtrit

from twin.calibration.parameters import ParameterMap

NULL_WEIGHT = 1e-3  # a coordinate's weight in an unidentified direction that makes it unidentified


def correlation_lag(residual: np.ndarray, *, cap: int) -> int:
    """Samples over which the residual stays correlated: the first lag where its autocorrelation
    (the larger of the two angles') falls below 0.05, at most ``cap``."""
    worst = 1
    for column in residual.T:
        c = column - column.mean()
        denom = float(c @ c)
        if denom == 0:
            continue
        spectrum = np.fft.rfft(c, 2 * c.size)
        acf = np.fft.irfft(spectrum * np.conj(spectrum))[: c.size] / denom
        below = np.flatnonzero(acf[: cap + 1] < 0.05)
        worst = max(worst, int(below[0]) if below.size else cap)
    return min(worst, cap)


def sandwich_covariance(jacobian: np.ndarray, residual: np.ndarray, *, lag: int) -> np.ndarray:
    """Covariance of the least-squares estimate for residuals correlated over ``lag`` samples.

    Newey-West: ``H^-1 S H^-1`` with ``H = J^T J`` and ``S`` the Bartlett-weighted
    sum of the per-sample score products ``g_k g_(k-l)^T``, ``g_k = J_k^T r_k``
    (the rows of both angles at sample ``k``) up to ``lag``. For independent
    residuals it is the usual ``s^2 H^-1``; for an encoder's reading error,
    which stays the same for many samples while a disc turns slowly, it is
    larger by about the correlation's length. Directions of ``H`` with an
    eigenvalue below 1e-12 of the largest are not identified: the parameters
    whose coordinate weighs more than :data:`NULL_WEIGHT` in one of them get an
    infinite variance, the others' variances are those of the identified directions.
    """
    n = jacobian.shape[1]
    J = jacobian.reshape(-1, 2, n)
    g = np.einsum("kan,ka->kn", J, residual.reshape(-1, 2))
    S = g.T @ g
    for lag_k in range(1, lag + 1):
        gamma = g[lag_k:].T @ g[:-lag_k]
        S += (1.0 - lag_k / (lag + 1.0)) * (gamma + gamma.T)
    dof = residual.size / (residual.size - n)
    lam, V = np.linalg.eigh(jacobian.T @ jacobian)
    small = lam <= 1e-12 * lam.max()
    inv = V @ np.diag(np.where(small, 0.0, 1.0 / np.where(small, 1.0, lam))) @ V.T
    cov = dof * inv @ S @ inv
    if small.any():
        touched = np.abs(V[:, small]).max(axis=1) > NULL_WEIGHT
        cov[touched, :] = np.inf
        cov[:, touched] = np.inf
    return cov


def value_intervals(pmap: ParameterMap, cov_x: np.ndarray, dof: int):
    """Covariance, correlation and 95 % half-widths of the values, from the covariance ``cov_x``
    of their coordinates (the marginal block, without the offsets), mapped by ``v = A x + b``."""
    finite = np.isfinite(np.diag(cov_x))
    A = pmap.A
    cov = A @ np.where(np.isfinite(cov_x), cov_x, 0.0) @ A.T
    reach = ((np.abs(A) > 0) @ ~finite) > 0  # a value that depends on an unidentified coordinate
    t95 = float(stdtrit(dof, 0.975))
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    half = np.where(reach, np.inf, t95 * sd)
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    corr[reach, :] = np.nan
    corr[:, reach] = np.nan
    return cov, corr, half
