"""The certificate of the loop that runs: its sampled loop is the runtime law, its checks bite."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from controllers.loop_certificate import (LoopPlant, OperatingPoint, bristle_update, certify_loop,
                                          deflated_spectral_radius, loop_matrix, sliding_jacobian)
from controllers.lti import zoh
from controllers.runtime import BristleCurve, RuntimeController, linear_realization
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


# --- survivors of the complete mutation run of controllers/loop_certificate.py (docs/maintainers/mutation.md) ---

# exponent 1.5 (not 2: s ** (n - 1) and s * (n - 1) agree at n = 2), Stribeck speed 2 rad/s: 1 rad/s slides on the slope
_CURVE = BristleCurve(sigma0=50.0, coulomb=0.05, static=0.07, stribeck_velocity=2.0, stribeck_exponent=1.5)


def _lugre_rate(c: BristleCurve, z: float, v: float) -> float:
    """``z' = v - sigma0 |v| z / g(v)`` (eq. 18), written out here."""
    g = c.coulomb + (c.static - c.coulomb) * math.exp(-abs(v / c.stribeck_velocity) ** c.stribeck_exponent)
    return v - c.sigma0 * abs(v) * z / g


@pytest.mark.parametrize("v", [1.0, -1.0, 0.7, -0.7, 3.0])
def test_the_sliding_and_observer_linearizations_are_the_derivatives_at_either_sign(v):
    """At steady sliding (``z = sgn(v) g / sigma0``) ``(a, b)`` are ``-d z'/dz`` and ``d z'/dv`` of eq. 18, and the
    observer's ``(phi, b)`` the derivatives of its exact update, by central differences (relative 1e-6)."""
    from controllers.loop_certificate import _stribeck

    c, T = _CURVE, 1e-3
    g, _ = _stribeck(c, v)
    assert g == pytest.approx(c.coulomb + (c.static - c.coulomb) * math.exp(-abs(v / 2.0) ** 1.5), rel=1e-14)
    z = math.copysign(g / c.sigma0, v)
    assert _lugre_rate(c, z, v) == pytest.approx(0.0, abs=1e-12)
    hz, hv = 1e-6 * abs(z), 1e-6 * abs(v)
    a_fd = -(_lugre_rate(c, z + hz, v) - _lugre_rate(c, z - hz, v)) / (2 * hz)
    b_fd = (_lugre_rate(c, z, v + hv) - _lugre_rate(c, z, v - hv)) / (2 * hv)
    a, b = sliding_jacobian(c, v)
    assert a == pytest.approx(a_fd, rel=1e-6) and b == pytest.approx(b_fd, rel=1e-6)
    assert b < 0  # the Stribeck slope: negative damping of the bristle at either sign
    phi_fd = (c.advance(z + hz, v, T) - c.advance(z - hz, v, T)) / (2 * hz)
    bu_fd = (c.advance(z, v + hv, T) - c.advance(z, v - hv, T)) / (2 * hv)
    phi, bu = bristle_update(c, v, T)
    assert phi == pytest.approx(phi_fd, rel=1e-6) and bu == pytest.approx(bu_fd, rel=1e-6)


def test_at_rest_the_bristle_is_the_pre_sliding_spring():
    """At ``v = 0``, ``z = 0``: ``z' = v`` to first order (one-sided differences of eq. 18 and of the update)."""
    c, T, h = _CURVE, 1e-3, 1e-9
    assert sliding_jacobian(c, 0.0) == (0.0, 1.0)
    assert _lugre_rate(c, 0.0, h) / h == pytest.approx(1.0, rel=1e-6)
    assert bristle_update(c, 0.0, T) == (1.0, T)
    assert c.advance(0.0, h, T) / h == pytest.approx(T, rel=1e-6)


def test_the_invariant_support_is_the_angles_and_bristles_of_plant_and_observer():
    """The plant's ``theta_d, theta_l, z_d, z_l`` (six states) and, for the LuGre observer, the memory's
    ``theta_d_prev, theta_l_prev, z_d_hat, z_l_hat`` (by name, from the realization)."""
    from controllers.loop_certificate import invariant_support

    ctl = RuntimeController(K=[1.0] * 7, state_names=("theta_d", "theta_l", "omega_d", "omega_l", "z_d", "z_l",
                                                       "int_e"), sample_time=1e-3, bristle_poles=(100.0, 100.0))
    memory = linear_realization(ctl).memory
    observer = [memory.index(name) for name in ("theta_d_prev", "theta_l_prev", "z_d_hat", "z_l_hat")]
    for n in (4, 6):
        plant = [0, 1, 4, 5] if n == 6 else []
        assert invariant_support(n, "lugre") == plant + [n + i for i in observer]
        assert invariant_support(n, "linear") == plant and invariant_support(n, "none") == plant


def _rotated(M: np.ndarray, seed: int = 3) -> np.ndarray:
    Q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=M.shape))
    return Q @ M @ Q.T


def test_deflation_scales_its_tolerance_with_the_matrix_and_keeps_it_tight():
    """An exact invariant hidden by a rotation in a matrix with entries of 1e6 (its singular value is rounding, about
    1e-10) is found; an eigenvalue 1 + 1.5e-10 relative to a matrix of norm below 1, above the tolerance, is not."""
    from controllers.loop_certificate import INVARIANT_TOLERANCE

    M = np.array([[1.0, 0.0], [1e6, 0.5]])  # e0' M = e0'
    rho, k = deflated_spectral_radius(_rotated(M), None)
    assert k == 1 and rho == pytest.approx(0.5, rel=1e-6)
    eps = 1.5 * INVARIANT_TOLERANCE
    N = np.array([[1.0 + eps, 0.0], [0.3, 0.5]])
    s = np.linalg.svd((N - np.eye(2)).T, compute_uv=False)
    assert s[0] < 1.0 and INVARIANT_TOLERANCE < s[-1] < 2 * INVARIANT_TOLERANCE
    assert deflated_spectral_radius(N, None) == (pytest.approx(1.0 + eps, rel=1e-15), 0)


def test_deflation_keeps_an_invariant_that_reaches_outside_the_support():
    """Two invariants, e0 (inside the support [0, 1]) and e2 (outside): only e0 is deflated; a 1x1 invariant
    deflated whole leaves nothing, radius 0."""
    M = np.diag([1.0, 0.5, 1.0])
    M[1, 0], M[1, 2] = 0.3, 0.2
    assert deflated_spectral_radius(M, [0, 1]) == (pytest.approx(1.0, rel=1e-12), 1)
    assert deflated_spectral_radius(np.array([[1.0]]), [0]) == (0.0, 1)


@pytest.mark.parametrize("delay", [-1, 1.5, True, "1"])
def test_a_bad_delay_is_refused_with_its_name(delay):
    from controllers.errors import SpecError

    plant = LoopPlant("p", np.zeros((4, 4)), np.zeros((4, 1)))
    ctl = RuntimeController(K=[1.0] * 5, state_names=("theta_d", "theta_l", "omega_d", "omega_l", "int_e"),
                            sample_time=1e-3)
    law = linear_realization(ctl)
    with pytest.raises(SpecError) as bad:
        loop_matrix(plant, law, sample_time=1e-3, delay=delay)
    assert (bad.value.name, bad.value.value, bad.value.expected) == ("delay", delay, "a whole number of samples >= 0")
    assert loop_matrix(plant, law, sample_time=1e-3, delay=np.int64(2)).shape == (14, 14)


@pytest.fixture(scope="module")
def paper_loops():
    """The paper's hinf runtime law (LuGre observer) as certify_loop takes it, and the rigid hinf_backlash's."""
    from support.paper_problem import loop_law, paper_design

    return loop_law(paper_design("hinf", loop=False)), loop_law(paper_design("hinf_backlash", loop=False))


def test_the_refusals_of_the_decay_rate_and_the_plants_name_them(paper_loops):
    from controllers.errors import SpecError

    args = dict(paper_loops[1], delays=(0,))
    for rate in (-1.0, math.inf, math.nan):
        with pytest.raises(SpecError) as bad:
            certify_loop(**dict(args, min_decay_rate=rate))
        assert bad.value.name == "min_decay_rate" and bad.value.expected == "a decay rate >= 0 (1/s)"
        assert bad.value.value == rate or math.isnan(rate)
    assert certify_loop(**dict(args, min_decay_rate=0.0)).radius_bound == 1.0  # no margin: plain stability
    n = len(args["friction_free"])
    for plants in ({}, {"rest": args["plants"]["rest"][:-1]}):
        with pytest.raises(SpecError) as bad:
            certify_loop(**dict(args, plants=plants))
        assert (bad.value.name, bad.value.value, bad.value.expected) == (
            "plants", "rest", f"{n} linearized plants at operating point 'rest'")


def test_the_invariants_at_rest_count_the_bristles_that_integrate_the_angle(paper_loops):
    """At rest each plant bristle obeys z' = v (z - theta conserved: 2), the LuGre observer integrates the angle
    increment (2 more), the eq. 22 filter leaks (none), a plant without friction has no bristle (0); a rigid law
    on the plant with friction still sees the plant's 2."""
    friction, rigid = paper_loops
    expect = {"lugre": {True: 4, False: 2}, "linear": {True: 2, False: 0}, "none": {True: 2, False: 0}}
    for observer, args in (("lugre", friction), ("linear", dict(friction, bristle_friction=None)), ("none", rigid)):
        cert = certify_loop(**dict(args, delays=(0,)))
        assert {c.observer for c in cert.checks} == {observer}
        assert {c.friction: c.invariants for c in cert.checks} == expect[observer], observer


def test_the_lugre_observer_s_realization_at_rest_integrates_the_angle_increment(paper_loops):
    """At rest the LuGre observer's update is ``z_hat_k = z_hat_{k-1} + (theta_k - theta_{k-1})``; sliding at a speed
    its ``z_hat`` row is the update's derivative (:func:`bristle_update`, checked above against differences)."""
    from controllers.loop_certificate import operating_law

    args = paper_loops[0]
    ctl = RuntimeController(K=args["K"], state_names=args["state_names"], sample_time=args["sample_time"],
                            bristle_poles=args["bristle_poles"], velocity=args["velocity"])
    curves = args["bristle_friction"]
    law = operating_law(ctl, curves, (0.0, 0.0))
    m, y = law.memory, law.inputs
    for z, th, prev in (("z_d_hat", "theta_d", "theta_d_prev"), ("z_l_hat", "theta_l", "theta_l_prev")):
        assert law.A[m.index(z), m.index(z)] == pytest.approx(1.0, rel=1e-12)
        assert law.A[m.index(z), m.index(prev)] == pytest.approx(-1.0, rel=1e-12)
        assert law.B[m.index(z), y.index(th)] == pytest.approx(1.0, rel=1e-12)
    speeds = (0.3, -0.05)
    law = operating_law(ctl, curves, speeds)
    for i, z in enumerate(("z_d_hat", "z_l_hat")):
        phi, b = bristle_update(curves[i], speeds[i], ctl.sample_time)
        assert law.A[m.index(z), m.index(z)] == pytest.approx(phi, rel=1e-12)
        assert law.B[m.index(z), y.index(("theta_d", "theta_l")[i])] == pytest.approx(b / ctl.sample_time, rel=1e-12)
    linear = operating_law(ctl, None, speeds)  # the eq. 22 filter, whatever the speed
    assert linear.A[m.index("z_d_hat"), m.index("z_d_hat")] == pytest.approx(
        math.exp(-args["bristle_poles"][0] * ctl.sample_time), rel=1e-12)


def test_the_loop_certificate_reports_its_worst_points_its_bound_and_its_reliance_on_friction(paper_loops):
    """The paper's hinf law: stable at rest with the friction it cancels, unstable without (relies on it); each
    check's radius is the largest over the points of the deflated radius, at the point it names; each failure
    names its combination; the rigid law relies on nothing. Its dictionary is its fields."""
    friction, rigid = paper_loops
    cert = certify_loop(**friction)
    T, rate = friction["sample_time"], friction["min_decay_rate"]
    assert (cert.velocity, cert.sample_time, cert.min_decay_rate) == ("estimated", T, rate)
    assert cert.radius_bound == pytest.approx(math.exp(-rate * T), rel=1e-15)
    assert cert.points == len(friction["friction_free"]) == 121
    assert cert.relies_on_friction and not cert.ok
    ctl = RuntimeController(K=friction["K"], state_names=friction["state_names"], sample_time=T,
                            bristle_poles=friction["bristle_poles"], velocity="estimated")
    from controllers.loop_certificate import invariant_support, operating_law

    law = operating_law(ctl, friction["bristle_friction"], (0.0, 0.0))
    failures = []
    for c in cert.checks:
        pool = friction["plants"]["rest"] if c.friction else friction["friction_free"]
        radii = {p.name: deflated_spectral_radius(loop_matrix(p, law, sample_time=T, delay=c.delay),
                                                  invariant_support(p.A.shape[0], "lugre")) for p in pool}
        worst = max(radii, key=lambda name: radii[name][0])
        assert (c.operating_point, c.spectral_radius, c.worst_point, c.invariants) == (
            "rest", radii[worst][0], worst, radii[worst][1])
        assert c.ok == (c.spectral_radius <= cert.radius_bound) == c.friction
        if not c.ok:
            failures.append(f"without friction at rest, delay {c.delay}: sampled spectral radius "
                            f"{c.spectral_radius:.6g} at {worst} > {cert.radius_bound:.6g} (decay {rate:g} 1/s)")
    assert [c.delay for c in cert.checks] == [0, 1, 0, 1]
    assert list(cert.failures) == failures and len(failures) == 2
    assert cert.worst() is max(cert.checks, key=lambda c: c.spectral_radius)
    assert cert.worst(friction=True) is max((c for c in cert.checks if c.friction), key=lambda c: c.spectral_radius)
    assert cert.worst(friction=False).friction is False
    d = cert.to_dict()
    assert d == {"ok": False, "failures": failures, "velocity": "estimated", "sample_time": T, "min_decay_rate": rate,
                 "radius_bound": cert.radius_bound, "points": 121, "relies_on_friction": True,
                 "checks": [dataclasses.asdict(c) for c in cert.checks], "margins": None}
    assert not certify_loop(**rigid).relies_on_friction  # stable with and without the plant's friction


def test_the_certificate_certifies_the_law_it_is_given(paper_loops):
    """Exact velocities are reported and certified as such; a velocity low-pass changes the loop: each check's radius is
    then that of the realization with the low-pass (the paper's rigid law, every point of the box)."""
    from controllers.loop_certificate import invariant_support

    args = dict(paper_loops[1], delays=(0,))
    exact = certify_loop(**dict(args, velocity="exact"))
    assert exact.velocity == "exact"
    assert exact.checks[0].spectral_radius != certify_loop(**args).checks[0].spectral_radius
    tau = 2e-3
    filtered = certify_loop(**dict(args, velocity_filter_time_constant=tau))
    ctl = RuntimeController(K=args["K"], state_names=args["state_names"], sample_time=args["sample_time"],
                            velocity="estimated", velocity_filter_time_constant=tau)
    law = linear_realization(ctl)
    for c in filtered.checks:
        pool = args["plants"]["rest"] if c.friction else args["friction_free"]
        rho = max(deflated_spectral_radius(loop_matrix(p, law, sample_time=ctl.sample_time, delay=0),
                                           invariant_support(p.A.shape[0], "none"))[0] for p in pool)
        assert c.spectral_radius == rho
    assert filtered.checks[0].spectral_radius != certify_loop(**args).checks[0].spectral_radius


def test_a_check_that_fails_with_the_friction_is_named_so(paper_loops):
    """The paper's hinf gain with the eq. 22 filter as observer: the loop at rest decays more slowly than the margin
    with the plant's friction too; its failures say with or without."""
    cert = certify_loop(**dict(paper_loops[0], bristle_friction=None, delays=(0,)))
    assert [f.split(" at rest")[0] for f in cert.failures] == ["with friction", "without friction"]
    assert not cert.relies_on_friction  # unstable without, but not stable with either


def test_the_dictionary_carries_the_margins(paper_loops):
    """Margins computed (the rigid law at rest on one point of the box) are written as their own dictionaries."""
    from controllers.margins import box_margins

    args = paper_loops[1]
    cert = certify_loop(**dict(args, delays=(0,)))
    ctl = RuntimeController(K=args["K"], state_names=args["state_names"], sample_time=args["sample_time"])
    margins = (box_margins(linear_realization(ctl), "none", "rest", args["friction_free"][:1], args["sample_time"],
                           friction=False),)
    with_margins = dataclasses.replace(cert, margins=margins)
    assert with_margins.to_dict()["margins"] == [margins[0].to_dict()]
    assert cert.to_dict()["margins"] is None
