"""The certificate of the loop that runs: its sampled loop is the runtime law, its checks bite."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.loop_certificate import (LoopPlant, OperatingPoint, bristle_update, certify_loop,
                                          deflated_spectral_radius, loop_matrix, sliding_jacobian)
from controllers.lti import zoh
from controllers.runtime import RuntimeController, linear_realization
from twin.design.bristle import bristle_curves
from twin.design.designs import design_one
from twin.design.loop_models import linearized_plant, operating_points
from twin.scenario import Scenario

STEP_LOAD_SPEED = 1.5  # rad/s: the pi/2 step covered in about one second


def _step_speeds(sc: Scenario) -> tuple[float, float]:
    """Steady sliding at the step's speed: (drive, load), the drive's through g_dl."""
    return sc.plant.transmission.g_dl * STEP_LOAD_SPEED, STEP_LOAD_SPEED

# its module-scoped fixtures are built once: the whole file runs on one xdist worker (pyproject.toml)
pytestmark = pytest.mark.xdist_group("loop_certificate")


@pytest.fixture(scope="module")
def hand_hinf():
    """Today's hand-weighted hinf: it cancels the modelled friction (K_zd ~ sigma0)."""
    return design_one(Scenario(), "hinf")


def _simulate(plant: LoopPlant, ctl: RuntimeController, x0: np.ndarray, *, delay: int, steps: int):
    """The runtime controller's own step() on the ZOH-discretized linear plant, reference 0."""
    Phi, Gam = zoh(plant.A, plant.B, ctl.sample_time)
    x, past, states = x0.copy(), [0.0] * delay, []  # past: u_{k-1}, ..., u_{k-d}
    ctl.reset()
    for k in range(steps):
        u = ctl.step(float(x[0]), float(x[1]), 0.0)
        memory = list(ctl._p)
        states.append(np.concatenate([x, memory, [u], past[:-1]]))
        x = Phi @ x + Gam[:, 0] * (past[-1] if delay else u)
        past = [u, *past[:-1]]
    return states


@pytest.mark.parametrize("delay", [0, 1, 3])
def test_the_sampled_loop_is_the_runtime_controller_step_by_step(hand_hinf, delay):
    sc = Scenario()
    case = sc.box.vertices()[3]
    plant = linearized_plant(sc.plant, case, _step_speeds(sc))  # sliding at the step's speed
    ctl = hand_hinf.runtime_controller(torque_limit=None)  # eq. 22 filter, estimated velocities
    M = loop_matrix(plant, linear_realization(ctl), sample_time=ctl.sample_time, delay=delay)
    x0 = np.array([0.02, -0.01, 0.3, -0.2, 1e-4, -2e-4])
    sim = _simulate(plant, ctl, x0, delay=delay, steps=400)
    n, nm = 6, 8
    # xi_k = [x_k, memory after step k-1 (, u_{k-1})]; the first memory is the one step() starts from
    ctl.reset()
    ctl._start(x0[0], x0[1], 0.0, None, None)
    xi = np.concatenate([x0, ctl._p, np.zeros(delay)])
    for k in range(1, 400):
        xi = M @ xi
        # [x_k, memory after step k-1, u_{k-1}, ..., u_{k-d}]
        expect = np.concatenate([sim[k][:n], sim[k - 1][n:n + nm], sim[k - 1][n + nm:n + nm + delay]])
        np.testing.assert_allclose(xi, expect, rtol=0, atol=1e-9 * max(1.0, np.abs(expect).max()))


def test_the_lugre_observer_linearization_matches_finite_differences():
    sc = Scenario()
    T = sc.control_period
    for curve, v in zip(bristle_curves(sc.plant), _step_speeds(sc)):
        g = curve.coulomb + (curve.static - curve.coulomb) * math.exp(-abs(v / curve.stribeck_velocity) ** 2)
        z0 = g / curve.sigma0  # steady sliding
        h = 1e-6
        phi_fd = (curve.advance(z0 + h, v, T) - curve.advance(z0 - h, v, T)) / (2 * h)
        b_fd = (curve.advance(z0, v + h * v, T) - curve.advance(z0, v - h * v, T)) / (2 * h * v)
        phi, b = bristle_update(curve, v, T)
        assert phi == pytest.approx(phi_fd, rel=1e-7)
        assert b == pytest.approx(b_fd, abs=1e-9)
        a, _ = sliding_jacobian(curve, v)
        assert phi == pytest.approx(math.exp(-a * T), rel=1e-12)  # the bristle pole, sampled
    assert bristle_update(bristle_curves(sc.plant)[0], 0.0, T) == (1.0, T)  # at rest: z + T v


def test_deflation_removes_only_the_bristle_invariants():
    M = np.diag([1.0, 0.5, 0.2])
    M[1, 0] = 0.3  # e0' M = e0': x0 is conserved (eigenvalue 1)
    assert deflated_spectral_radius(M, [0])[1] == 1
    assert deflated_spectral_radius(M, [0])[0] == pytest.approx(0.5, rel=1e-12)
    rho, k = deflated_spectral_radius(M, [1, 2])  # conserved, but not among the bristle coordinates
    assert k == 0 and rho == pytest.approx(1.0, rel=1e-12)
    J = np.array([[1.0, 1.0], [0.0, 1.0]])  # a Jordan block at 1 grows: it must still fail
    rho, k = deflated_spectral_radius(J, [0, 1])
    assert k == 1 and rho == pytest.approx(1.0, rel=1e-12)
    M = np.diag([0.9999, 0.5])  # slow but decaying: nothing to deflate
    assert deflated_spectral_radius(M, [0, 1]) == (pytest.approx(0.9999, rel=1e-12), 0)


def test_a_design_that_cancels_friction_is_flagged(hand_hinf):
    cert = hand_hinf.loop_certificate
    assert cert.points == 121 and cert.radius_bound == pytest.approx(math.exp(-0.01e-3))
    assert cert.relies_on_friction and not cert.ok
    rest = {(c.friction, c.delay): c for c in cert.checks if c.operating_point == "rest"}
    assert rest[(True, 0)].ok and rest[(True, 1)].ok  # stable with the friction it cancels
    assert rest[(False, 0)].spectral_radius > 1.0 and rest[(False, 1)].spectral_radius > 1.0
    assert rest[(True, 0)].invariants == 4  # plant and observer bristles at rest: z - theta conserved
    # the gain that does it: the drive bristle gain close to the bristle stiffness
    assert hand_hinf.K[4] == pytest.approx(Scenario().plant.lugre_drive.sigma0, rel=0.1)


def test_the_certificate_linearizes_at_rest_alone_and_why(hand_hinf):
    """Sliding at the step's speed is the friction-free loop; at the steepest Stribeck slope it is unstable."""
    sc = Scenario()
    assert [op.name for op in operating_points(sc)] == ["rest"]
    assert all(c.operating_point == "rest" for c in hand_hinf.loop_certificate.checks)
    f = sc.plant.lugre_load
    v = f.stribeck_velocity * ((f.stribeck_exponent - 1) / f.stribeck_exponent) ** (1 / f.stribeck_exponent)
    h = 1e-7  # the load's Stribeck curve g(v) is steepest there: |g'| largest
    slope = [(abs(_g(f, v + h) - _g(f, v - h)) / (2 * h)) for v in (0.9 * v, v, 1.1 * v)]
    assert slope[1] > slope[0] and slope[1] > slope[2]
    g = sc.plant.transmission.g_dl
    ops = (OperatingPoint("step", _step_speeds(sc)), OperatingPoint("stribeck", (g * v, v)))
    cases = sc.box.vertices()
    d = hand_hinf
    cert = certify_loop(K=d.K, state_names=d.state_names, sample_time=d.sample_time, bristle_poles=d.bristle_poles,
                        velocity="estimated", velocity_filter_time_constant=d.velocity_filter_time_constant,
                        bristle_friction=bristle_curves(sc.plant), operating_points=ops,
                        plants={op.name: [linearized_plant(sc.plant, c, op.speeds) for c in cases] for op in ops},
                        friction_free=[linearized_plant(sc.plant, c, None) for c in cases], min_decay_rate=0.01,
                        delays=(0,))
    radius = {(c.operating_point, c.friction): c.spectral_radius for c in cert.checks}
    assert radius[("step", True)] == pytest.approx(radius[("step", False)], rel=1e-12)  # nothing to add
    assert radius[("stribeck", True)] > 1.005  # negative damping: steady sliding there is not held


def _g(f, v: float) -> float:
    return f.coulomb + (f.static - f.coulomb) * math.exp(-abs(v / f.stribeck_velocity) ** f.stribeck_exponent)
