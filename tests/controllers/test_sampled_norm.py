"""The sampled loop's H-infinity norm: against a dense sweep of the unit circle and the loop's own transfer function."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from controllers.augmentation import PerformanceOutput, ServoModel
from controllers.lti import hinf_norm
from controllers.sampled_norm import discrete_hinf_norm, sampled_closed_loop, sampled_worst_case


def _sigma(A, B, C, D, z) -> float:
    return float(np.linalg.svd(C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B) + D, compute_uv=False)[0])


def _sweep(A, B, C, D, n=4001) -> float:
    """The largest ``sigma_max`` on ``n`` points of the upper half circle, then polished by a scalar search."""
    t = np.linspace(0.0, math.pi, n)
    s = [_sigma(A, B, C, D, np.exp(1j * x)) for x in t]
    i = int(np.argmax(s))
    r = minimize_scalar(lambda x: -_sigma(A, B, C, D, np.exp(1j * x)), method="bounded",
                        bounds=(t[max(i - 1, 0)], t[min(i + 1, n - 1)]), options={"xatol": 1e-12})
    return max(s[i], -r.fun)


def test_the_norm_equals_a_dense_sweep_of_the_unit_circle():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(5, 5))
    A *= 0.95 / np.abs(np.linalg.eigvals(A)).max()
    B, C, D = rng.normal(size=(5, 2)), rng.normal(size=(3, 5)), 0.1 * rng.normal(size=(3, 2))
    value, swept = discrete_hinf_norm(A, B, C, D), _sweep(A, B, C, D)
    assert swept <= value * (1 + 1e-9)  # the sweep is a lower bound
    assert value == pytest.approx(swept, rel=1e-6)


def test_a_loop_outside_the_unit_circle_has_no_norm():
    assert discrete_hinf_norm(np.diag([0.5, 1.0001]), np.ones((2, 1)), np.ones((1, 2)), np.zeros((1, 1))) == math.inf
    assert math.isfinite(discrete_hinf_norm(np.diag([0.5, 0.9999]), np.ones((2, 1)), np.ones((1, 2)),
                                            np.zeros((1, 1))))


# a lightly damped mode (zeta 0.1, 10 rad/s) with an integrator, torque u and disturbance w
MODEL = ServoModel(A=np.array([[0.0, 1.0, 0.0], [-100.0, -2.0, 0.0], [1.0, 0.0, 0.0]]),
                   B1=np.array([[0.0], [1.0], [0.0]]), B2=np.array([[0.0], [1.0], [0.0]]))
OUTPUT = PerformanceOutput(C2=np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]]),
                           D2=np.array([[0.0], [0.0], [0.1]]))
K = np.array([[-50.0, -1.0, -30.0]])  # the resonance (12 rad/s, damping 0.11) sets the norm


def test_the_sampled_loop_tends_to_the_continuous_one_as_the_period_shrinks():
    Acl, Ccl = MODEL.A + MODEL.B2 @ K, OUTPUT.C2 + OUTPUT.D2 @ K
    continuous = hinf_norm(Acl, MODEL.B1, Ccl)
    gaps = [abs(sampled_worst_case([MODEL], OUTPUT, K, T, (0,))[0] / continuous - 1) for T in (1e-2, 1e-3, 1e-4)]
    assert gaps[0] > 0.05 and gaps[2] < 1e-3  # sampling at 10 ms costs 9 %, at 0.1 ms under 0.1 %
    assert gaps[0] > gaps[1] > gaps[2]


def test_the_delayed_loop_is_the_transfer_function_with_the_torque_one_sample_late():
    """``X = (zI - Phi - G2 K / z)^-1 G1 W``, ``Z = (C2 + D2 K / z) X``: written here from the difference equations."""
    T = 5e-3
    A, B, C, D = sampled_closed_loop(MODEL, OUTPUT, K, T, 1)
    A0, G1, _, _ = sampled_closed_loop(MODEL, OUTPUT, np.zeros_like(K), T, 0)  # Phi, G1
    G2 = sampled_closed_loop(MODEL, OUTPUT, K, T, 0)[0] - A0  # G2 K
    for theta in (0.01, 0.3, 1.7, 3.0):
        z = np.exp(1j * theta)
        X = np.linalg.solve(z * np.eye(3) - A0 - G2 / z, G1)
        direct = float(np.linalg.svd((OUTPUT.C2 + OUTPUT.D2 @ K / z) @ X, compute_uv=False)[0])
        assert _sigma(A, B, C, D, z) == pytest.approx(direct, rel=1e-10)
    both = sampled_worst_case([MODEL], OUTPUT, K, T)
    assert both[1] > both[0] * 1.05  # the delay costs the resonance damping
    assert both[1] == pytest.approx(_sweep(A, B, C, D), rel=1e-4)
    with pytest.raises(ValueError, match="delay 2"):
        sampled_closed_loop(MODEL, OUTPUT, K, T, 2)
