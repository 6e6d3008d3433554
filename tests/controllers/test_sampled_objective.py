"""The objective of the sampled loop that runs: values against a simulation and a sweep, gradients against differences.

Independent oracles: the LQ cost by simulating the held loop on fine sub-steps (trapezoidal
integral of ``z'z``), the H-infinity norm by a dense sweep of the unit circle, both gradients
by central differences, and the continuous-time objective as the period shrinks.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from controllers.augmentation import PerformanceOutput, ServoModel
from controllers.lti import hinf_norm, lq_cost, zoh
from controllers.refined import worst_case
from controllers.refinement import refine
from controllers.sampled_objective import (HeldPoint, sampled_hinf_pieces, sampled_hinf_value,
                                           sampled_lq_value_and_gradient)
from controllers.scaling import Scaling
from controllers.spec import PoleRegion

# a lightly damped mode (zeta 0.1, 10 rad/s) with an integrator, torque u and disturbance w
MODEL = ServoModel(A=np.array([[0.0, 1.0, 0.0], [-100.0, -2.0, 0.0], [1.0, 0.0, 0.0]]),
                   B1=np.array([[0.0], [1.0], [0.0]]), B2=np.array([[0.0], [1.0], [0.0]]))
OUTPUT = PerformanceOutput(C2=np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]]),
                           D2=np.array([[0.0], [0.0], [0.1]]))
K = np.array([[-50.0, -1.0, -30.0]])
COVARIANCE = np.diag([1.0, 2.0, 0.5])


def _simulated_cost(T: float, substeps: int = 400, horizon: float = 40.0) -> float:
    """``E integral z'z dt`` over the held loop from ``x_0 ~ (0, COVARIANCE)``: trapezoids on fine sub-steps."""
    held = [zoh(MODEL.A, MODEL.B2, j * T / substeps) for j in range(substeps + 1)]
    Phi = np.stack([h[0] for h in held])  # x(t_k + tau_j) = Phi_j x_k + Gam_j u_k
    Gam = np.stack([h[1] for h in held])
    X = np.diag(np.sqrt(np.diag(COVARIANCE)))  # one initial state per column
    weights = np.full(substeps + 1, T / substeps)
    weights[[0, -1]] *= 0.5
    total = 0.0
    for _ in range(int(round(horizon / T))):
        U = K @ X
        path = Phi @ X + Gam @ U  # (substeps + 1, 3, columns)
        Z = OUTPUT.C2 @ path + OUTPUT.D2 @ U
        total += float(np.einsum("j,jzc,jzc->", weights, Z, Z))
        X = path[-1]
    return total


def test_the_held_loops_lq_cost_equals_a_simulation_of_it():
    T = 1e-2
    value, _ = sampled_lq_value_and_gradient(HeldPoint.of(MODEL, OUTPUT, T), K, COVARIANCE)
    assert value == pytest.approx(_simulated_cost(T), rel=1e-6)
    continuous = lq_cost(MODEL.A + MODEL.B2 @ K, (OUTPUT.C2 + OUTPUT.D2 @ K).T @ (OUTPUT.C2 + OUTPUT.D2 @ K),
                         COVARIANCE)
    assert abs(value / continuous - 1) > 0.03  # sampling at 10 ms raises the cost by 5.2 %: the test sees it
    fine = sampled_lq_value_and_gradient(HeldPoint.of(MODEL, OUTPUT, 1e-5), K, COVARIANCE)[0]
    assert fine == pytest.approx(continuous, rel=1e-3)


def test_the_sampled_norm_equals_a_sweep_and_its_peaks_are_its_maxima():
    p = HeldPoint.of(MODEL, OUTPUT, 1e-2)
    value, pieces = sampled_hinf_pieces(p, OUTPUT, K)
    A, C = p.loop(OUTPUT, K)
    def sigma(t):
        return np.linalg.svd(C @ np.linalg.solve(np.exp(1j * t) * np.eye(3) - A, p.G1), compute_uv=False)[0]

    theta = np.linspace(0.0, math.pi, 20001)
    s = [sigma(t) for t in theta]
    i = int(np.argmax(s))
    polished = minimize_scalar(lambda t: -sigma(t), bounds=(theta[i - 1], theta[i + 1]), method="bounded",
                               options={"xatol": 1e-12})
    sweep = max(s[i], -polished.fun)
    # the norm is attained at a frequency and lies in [value, (1 + 2e-7) value] (the Hamiltonian test)
    assert value * (1 - 1e-9) <= sweep <= value * (1 + 2e-7) * (1 + 1e-9)
    assert max(s for s, _ in pieces) == pytest.approx(sweep, rel=1e-9)  # the polished peak is the maximum


@pytest.mark.parametrize("T", [1e-2, 1e-3])
def test_gradients_equal_central_differences(T):
    p = HeldPoint.of(MODEL, OUTPUT, T)
    _, pieces = sampled_hinf_pieces(p, OUTPUT, K)
    g_norm = max(pieces, key=lambda q: q[0])[1]
    g_cost = sampled_lq_value_and_gradient(p, K, COVARIANCE)[1]
    for j in range(3):
        h = 1e-6 * max(1.0, abs(K[0, j]))
        E = np.zeros_like(K)
        E[0, j] = h
        fd_norm = (sampled_hinf_value(p, OUTPUT, K + E) - sampled_hinf_value(p, OUTPUT, K - E)) / (2 * h)
        fd_cost = (sampled_lq_value_and_gradient(p, K + E, COVARIANCE)[0]
                   - sampled_lq_value_and_gradient(p, K - E, COVARIANCE)[0]) / (2 * h)
        assert g_norm[0, j] == pytest.approx(fd_norm, rel=1e-5, abs=1e-9)
        assert g_cost[0, j] == pytest.approx(fd_cost, rel=1e-6, abs=1e-9)


def test_an_unstable_held_loop_has_no_objective():
    p = HeldPoint.of(MODEL, OUTPUT, 1e-2)
    unstable = np.array([[-50.0, -1.0, 30.0]])  # the integral gain's sign flipped
    assert sampled_hinf_value(p, OUTPUT, unstable) == math.inf
    assert sampled_lq_value_and_gradient(p, unstable, COVARIANCE)[0] == math.inf


def test_refinement_on_the_sampled_loop_lowers_its_objective_where_the_continuous_one_does_not():
    """Two points (the mode at 10 and 14 rad/s), sampled at 50 ms: each refinement scored on both loops."""
    other = ServoModel(A=MODEL.A * np.array([[1, 1, 1], [1.96, 1, 1], [1, 1, 1]]), B1=MODEL.B1, B2=MODEL.B2)
    points, T = [MODEL, other], 5e-2
    sc = Scaling(time=1.0, state=np.eye(3), input=1.0)
    region = PoleRegion(min_decay_rate=0.01, max_pole_magnitude_per_sample=math.inf)
    refined = {loop: refine(points=points, n_vertices=2, output=OUTPUT, K0=K, scaling=sc, region=region,
                            sample_time=T, loop=loop) for loop in ("sampled", "continuous")}
    for loop, r in refined.items():  # each never ends above its start, and reports its own loop's objective
        assert r.accepted and r.worst < r.start_worst
        assert r.worst == pytest.approx(worst_case(points, OUTPUT, r.K, loop=loop, sample_time=T), rel=1e-9)
    assert refined["sampled"].start_worst == pytest.approx(
        worst_case(points, OUTPUT, K, loop="sampled", sample_time=T), rel=1e-12)
    # the gain refined on the continuous-time model loses 35 % in the loop that runs; the sampled one does not
    continuous_gain_sampled = worst_case(points, OUTPUT, refined["continuous"].K, loop="sampled", sample_time=T)
    assert continuous_gain_sampled > 1.2 * refined["sampled"].worst
    assert refined["continuous"].worst == pytest.approx(
        max(hinf_norm(m.A + m.B2 @ refined["continuous"].K, m.B1, OUTPUT.C2 + OUTPUT.D2 @ refined["continuous"].K)
            for m in points), rel=1e-12)
