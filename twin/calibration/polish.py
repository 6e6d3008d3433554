"""Gauss-Newton steps after MuJoCo's optimizer, on a central-difference Jacobian of the residual.

The same Jacobian (step :data:`INTERVAL_STEP`, the candidates rolled out
together in one batched residual call) is the one the intervals are taken of.
"""

from __future__ import annotations

import numpy as np

INTERVAL_STEP = 1e-2  # step of the central-difference Jacobian (polish, intervals), in coordinates
POLISH_STEPS = 6  # at most, Gauss-Newton steps after the optimizer (:func:`polish_fit`)


def central_jacobian(residual_fn, params, x: np.ndarray, *, lower, upper) -> np.ndarray:
    """Jacobian of the residual at ``x`` by central differences of step :data:`INTERVAL_STEP`.

    The candidates are rolled out together (one batched residual call); at a
    bound the difference is one-sided.
    """
    n = x.size
    plus = np.minimum(x + INTERVAL_STEP, upper)
    minus = np.maximum(x - INTERVAL_STEP, lower)
    X = np.tile(x[:, None], (1, 2 * n))
    for i in range(n):
        X[i, i], X[i, n + i] = plus[i], minus[i]
    residuals, _, _ = residual_fn(X, params)
    R = np.concatenate(residuals, axis=0)
    return (R[:, :n] - R[:, n:]) / (plus - minus)


def stacked_residual(residual_fn, params, x: np.ndarray) -> np.ndarray:
    residuals, _, _ = residual_fn(np.asarray(x, dtype=float), params)
    return np.concatenate(residuals)


def polish_fit(residual_fn, params, x: np.ndarray, lower, upper) -> tuple[np.ndarray, np.ndarray, int]:
    """Gauss-Newton steps on the central-difference Jacobian from where the optimizer stopped.

    MuJoCo's optimizer differentiates forward at a small step; near the optimum
    the rollout's event-driven roughness (stick-slip transitions, impacts)
    makes that Jacobian a poor guide and it stops early ("insufficient
    reduction"). Each step here solves the linearized problem on the
    central Jacobian (step :data:`INTERVAL_STEP`), halves it until the residual
    falls (at most three times) and stops when it does not, or after
    :data:`POLISH_STEPS`. On docs/calibration.md's 12 s synthetic log, after
    three steps a fourth still predicts 0.30 counts^2 of decrease (the
    convergence check's chi2 0.92, just within its limit of 1) and takes
    0.31; after it the prediction is 0.002 (chi2 0.005) and the fifth finds
    no decrease. Returns the point, the Jacobian there (the intervals' and the
    convergence check's), and the steps taken.
    """
    r = stacked_residual(residual_fn, params, x)
    cost = float(r @ r)
    J = central_jacobian(residual_fn, params, x, lower=lower, upper=upper)
    taken = 0
    for _ in range(POLISH_STEPS):
        step = np.linalg.lstsq(J, -r, rcond=None)[0]
        for scale in (1.0, 0.5, 0.25, 0.125):
            candidate = np.clip(x + scale * step, lower, upper)
            r_new = stacked_residual(residual_fn, params, candidate)
            if float(r_new @ r_new) < cost:
                break
        else:
            break
        x, r, cost, taken = candidate, r_new, float(r_new @ r_new), taken + 1
        J = central_jacobian(residual_fn, params, x, lower=lower, upper=upper)
    return x, J, taken
