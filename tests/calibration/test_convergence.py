"""The convergence check of a fit: the decrease a further Gauss-Newton step predicts, as a chi-square.

The oracle is a linear least-squares problem ``r(x) = A x - y``: its Jacobian is ``A`` everywhere, one
Gauss-Newton step from any point reaches the exact optimum ``x*`` (``np.linalg.lstsq``), so the decrease
it predicts is ``|r(x)|^2 - |r(x*)|^2`` in closed form, and a point ``x* + t d`` has a chi-square
``t^2 |A d|^2 / s^2`` that can be put on either side of the limit.
"""

from __future__ import annotations

import numpy as np
import pytest

from twin.calibration.convergence import CONVERGENCE_LIMIT, convergence

pytestmark = pytest.mark.xdist_group("convergence")

N, P = 400, 5


@pytest.fixture(scope="module")
def linear():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(N, P)) * np.array([1.0, 10.0, 0.1, 3.0, 0.5])  # badly scaled columns
    y = A @ rng.normal(size=P) + rng.normal(0.0, 0.6, N)
    x_opt = np.linalg.lstsq(A, y, rcond=None)[0]
    return A, y, x_opt


def _cost(A, y, x) -> float:
    r = A @ x - y
    return float(r @ r)


def _at_chi2(A, y, x_opt, target: float, direction) -> np.ndarray:
    """The point ``x* + t d`` whose predicted decrease is ``target`` residual variances:
    ``t^2 a (n - p) = target (R + t^2 a)`` with ``a = |A d|^2``, ``R = |r(x*)|^2``."""
    a, R = float(np.sum((A @ direction) ** 2)), _cost(A, y, x_opt)
    t = np.sqrt(target * R / (a * (N - P - target)))
    return x_opt + t * direction


def test_the_predicted_decrease_is_the_exact_one_of_a_linear_model(linear):
    A, y, x_opt = linear
    x = x_opt + np.array([0.3, -0.02, 2.0, 0.1, -0.5])
    c = convergence(A, A @ x - y)
    assert c.predicted_decrease == pytest.approx(_cost(A, y, x) - _cost(A, y, x_opt), rel=1e-9)
    assert c.sum_of_squares == pytest.approx(_cost(A, y, x), rel=1e-12)
    assert c.residual_variance == pytest.approx(_cost(A, y, x) / (N - P), rel=1e-12)
    assert c.chi2 == pytest.approx(c.predicted_decrease / c.residual_variance, rel=1e-12)
    assert not c.ok and "has not converged" in c.message()
    at_optimum = convergence(A, A @ x_opt - y)
    assert at_optimum.predicted_decrease == pytest.approx(0.0, abs=1e-9) and at_optimum.ok


@pytest.mark.parametrize("factor, ok", [(0.9, True), (1.1, False)])
def test_the_limit_bites_on_both_sides(linear, factor, ok):
    A, y, x_opt = linear
    direction = np.array([1.0, -0.5, 3.0, 0.2, 1.0])
    x = _at_chi2(A, y, x_opt, factor * CONVERGENCE_LIMIT, direction)
    c = convergence(A, A @ x - y)
    assert c.chi2 == pytest.approx(factor * CONVERGENCE_LIMIT, rel=1e-9)
    assert c.ok is ok
    assert c.document()["converged"] is ok and c.document()["limit"] == CONVERGENCE_LIMIT
    assert c.message().startswith("the fit converged" if ok else "the fit has not converged")


def test_a_coordinate_on_a_bound_is_held_in_the_step(linear):
    A, y, x_opt = linear
    x = x_opt + np.array([0.0, 0.0, 0.0, 0.0, 1.0])
    free = np.array([True, True, True, True, False])
    c = convergence(A, A @ x - y, free)
    # the step over the free coordinates: the optimum of the problem with x[4] held at its value
    sub = np.linalg.lstsq(A[:, :4], y - A[:, 4] * x[4], rcond=None)[0]
    held = np.concatenate([sub, x[4:]])
    assert c.predicted_decrease == pytest.approx(_cost(A, y, x) - _cost(A, y, held), rel=1e-9)
    assert c.predicted_decrease < convergence(A, A @ x - y).predicted_decrease
    assert c.free == 4 and c.coordinates == P


def test_an_unidentified_direction_adds_no_decrease(linear):
    A, y, x_opt = linear
    twin = np.column_stack([A, A[:, 0]])  # a sixth coordinate that moves the residual exactly as the first
    x = np.concatenate([x_opt + np.array([0.2, 0.0, 0.0, 0.0, 0.0]), [0.0]])
    c = convergence(twin, twin @ x - y)
    assert np.isfinite(c.chi2)
    assert c.predicted_decrease == pytest.approx(_cost(A, y, x[:P]) - _cost(A, y, x_opt), rel=1e-9)
