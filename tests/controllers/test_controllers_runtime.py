"""The sampled runtime controller: estimates, sampled law, anti-windup, quantization, contract."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla

from controllers.certificate import sampled_loop
from controllers.errors import SpecError
from controllers.lti import zoh
from controllers.runtime import RuntimeController, linear_realization
from support.paper_problem import bristle_curves, bristle_poles, paper_design, scalar

# its module-scoped fixtures are built once: the whole file runs on one xdist worker (pyproject.toml)
pytestmark = pytest.mark.xdist_group("controllers_runtime")

T = scalar("sample_time")
REFERENCE = scalar("reference")  # rad
NAMES4 = ("theta_d", "theta_l", "omega_d", "omega_l", "int_e")
NAMES6 = ("theta_d", "theta_l", "omega_d", "omega_l", "z_d", "z_l", "int_e")
POLES = bristle_poles()


@pytest.fixture(scope="module")
def designs():
    """The paper's designs, by ``controllers`` alone (tests/support/paper_problem.npz)."""
    return {name: paper_design(name) for name in ("hinf", "robust_lq")}


def _continuous_step(design, vertex: int, steps: int):
    """Samples of ``x_e`` of the continuous loop ``u = K x_e`` after the reference step."""
    m, K = design.vertices[vertex], design.K[None, :]
    n = m.n_states
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = m.A + m.B2 @ K
    M[:n, n] = m.B1[:, -1] * REFERENCE
    E = sla.expm(M * design.sample_time)
    x = np.zeros(n + 1)
    x[n] = 1.0
    out = np.zeros((steps, n))
    for k in range(steps):
        out[k] = x[:n]
        x = E @ x
    return out


@pytest.mark.parametrize("name", ["hinf", "robust_lq"])
def test_exact_measurements_give_the_continuous_law_sampled(designs, name):
    """Bristle filter (first-order hold) and trapezoidal integral are second order in T:
    the torque agrees with ``K x_e(t_k)`` to 1e-4 of its peak (measured: 1e-5)."""
    d = designs[name]
    xs = _continuous_step(d, 1, 3000)
    ctl = d.runtime_controller(torque_limit=None, velocity="exact")
    u = np.array([ctl.step(x[0], x[1], REFERENCE, x[2], x[3]) for x in xs])
    want = xs @ d.K
    assert np.abs(u - want).max() <= 1e-4 * np.abs(want).max()
    assert ctl.integrator == pytest.approx(xs[-1, -1], rel=1e-4)
    if name == "hinf":
        np.testing.assert_allclose(ctl.bristle_estimates, xs[-1, 4:6], rtol=1e-3, atol=1e-9)


def test_backward_difference_and_bristle_filter_are_exact_on_a_ramp():
    c = 0.7  # rad/s on both discs from t = 0
    ctl = RuntimeController(K=[0.0] * 7, state_names=NAMES6, sample_time=T, bristle_poles=POLES)
    for k in range(400):
        ctl.step(c * k * T, c * k * T, 0.0)
        if k >= 1:
            assert ctl.velocity_estimates == pytest.approx((c, c), rel=1e-9)
    # z' = c - a z from z(0) = 0: z(t) = c/a (1 - exp(-a t)), exactly at the samples
    want = [c / a * (1 - math.exp(-a * 399 * T)) for a in POLES]
    assert ctl.bristle_estimates == pytest.approx(want, rel=1e-9)


def test_velocity_filter_is_a_first_order_lag():
    tau = 5e-3
    ctl = RuntimeController(K=[0.0] * 5, state_names=NAMES4, sample_time=T,
                            velocity_filter_time_constant=tau)
    for k in range(200):
        ctl.step(k * T, 0.0, 0.0)  # unit ramp on the drive from k = 0
    beta = math.exp(-T / tau)
    assert ctl.velocity_estimates[0] == pytest.approx(1.0 - beta**199, rel=1e-9)


@pytest.mark.parametrize("velocity", ["estimated", "exact"])
def test_linear_realization_is_the_step_code(velocity):
    rng = np.random.default_rng(3)
    K = rng.normal(size=7)
    ctl = RuntimeController(K=K, state_names=NAMES6, sample_time=T, bristle_poles=POLES,
                            velocity=velocity, velocity_filter_time_constant=2e-3)
    real = linear_realization(ctl)
    ys = rng.normal(size=(50, len(real.inputs)))
    kw = lambda y: dict(omega_d=y[3], omega_l=y[4]) if velocity == "exact" else {}  # noqa: E731
    ctl.step(*ys[0][:3], **kw(ys[0]))
    m = np.array(ctl._p)
    for y in ys[1:]:
        u = ctl.step(*y[:3], **kw(y))
        u_real = float((real.C @ m + real.D @ y)[0])
        m = real.A @ m + real.B @ y
        assert u == pytest.approx(u_real, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(ctl._p, m, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("velocity", ["estimated", "exact"])
def test_the_realization_names_its_memory_by_what_the_controller_reports(velocity):
    """``LinearRealization.memory`` labels the rows of ``A``: the memory built by those names
    from the controller's public estimates (and the last sample's inputs) advances, through
    the realization, to the estimates the controller reports after the next sample."""
    rng = np.random.default_rng(5)
    ctl = RuntimeController(K=rng.normal(size=7), state_names=NAMES6, sample_time=T, bristle_poles=POLES,
                            velocity=velocity, velocity_filter_time_constant=2e-3)
    real = linear_realization(ctl)
    exact = velocity == "exact"
    ys = rng.normal(size=(20, len(real.inputs)))
    kw = lambda y: dict(omega_d=y[3], omega_l=y[4]) if exact else {}  # noqa: E731
    ctl.step(*ys[0][:3], **kw(ys[0]))
    for y_last, y in zip(ys[:-1], ys[1:]):
        theta_d, theta_l, r = y_last[:3]
        named = {"theta_d_prev": theta_d, "theta_l_prev": theta_l,
                 "omega_d_hat": ctl.velocity_estimates[0], "omega_l_hat": ctl.velocity_estimates[1],
                 "z_d_hat": ctl.bristle_estimates[0], "z_l_hat": ctl.bristle_estimates[1],
                 "q": ctl.integrator, "e_prev": r - theta_l}
        if exact:
            named["omega_d_prev"], named["omega_l_prev"] = y_last[3], y_last[4]
        assert set(real.memory) <= set(named) and len(set(real.memory)) == 8
        m = np.array([named[name] for name in real.memory])
        u_real = float((real.C @ m + real.D @ y)[0])
        after = dict(zip(real.memory, real.A @ m + real.B @ y))
        u = ctl.step(*y[:3], **kw(y))
        assert u == pytest.approx(u_real, rel=1e-12, abs=1e-12)
        assert ctl.bristle_estimates == pytest.approx((after["z_d_hat"], after["z_l_hat"]), rel=1e-12, abs=1e-12)
        assert ctl.velocity_estimates == pytest.approx((after["omega_d_hat"], after["omega_l_hat"]),
                                                       rel=1e-12, abs=1e-12)
        assert ctl.integrator == pytest.approx(after["q"], rel=1e-12, abs=1e-12)
        assert after["e_prev"] == pytest.approx(y[2] - y[1], rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("anti_windup", [True, False])
def test_anti_windup_bounds_the_integrator_under_long_saturation(anti_windup):
    """A blocked load (angles stuck at 0) and a pi/2 reference for 20 s."""
    K = [-1.0, -2.0, -0.1, -0.1, 5.0]
    limit, e = 0.5, math.pi / 2
    ctl = RuntimeController(K=K, state_names=NAMES4, sample_time=T, torque_limit=limit,
                            anti_windup=anti_windup)
    torques = [ctl.step(0.0, 0.0, e) for _ in range(20000)]
    assert max(abs(u) for u in torques) <= limit and torques[-1] == limit and ctl.saturated
    if anti_windup:
        # held where the torque reaches the limit: K_q q = limit (the angles are 0)
        assert K[-1] * ctl.integrator == pytest.approx(limit, rel=1e-12)
    else:
        assert ctl.integrator == pytest.approx(e * 19999 * T, rel=1e-9)  # winds up without bound


def test_anti_windup_releases_when_the_error_reverses():
    ctl = RuntimeController(K=[0.0, 0.0, 0.0, 0.0, 5.0], state_names=NAMES4, sample_time=T,
                            torque_limit=0.5)
    for _ in range(2000):
        ctl.step(0.0, 0.0, 1.0)
    q_sat = ctl.integrator
    assert 5.0 * q_sat == pytest.approx(0.5)  # held where the torque meets the limit
    for _ in range(3):
        u = ctl.step(0.0, 2.0, 1.0)  # e = -1: integrating now reduces the torque
    assert ctl.integrator < q_sat and u < 0.5 and not ctl.saturated


def test_quantization_alone_changes_the_steady_state_within_the_certified_bound(designs):
    """The same sampled linear loop (ZOH plant at vertex2, estimated velocities) with exact
    and with encoder-quantized angles: the difference of theta_l stays within the
    certificate's bound, from the l1 norm of the loop, at every sample and at the end."""
    d = designs["robust_lq"]
    m = d.vertices[1]
    n = m.n_states - 1
    Phi, Gam = zoh(m.A[:n, :n], m.B2[:n], T)
    q = scalar("encoder_resolution")
    bound = d.certificate.vertices[1].quantization_bound
    assert q < bound < 10 * q  # a few counts

    def run(quantized: bool):
        ctl = d.runtime_controller(torque_limit=None)
        x = np.zeros(n)
        out = np.zeros(4000)
        for k in range(4000):
            th_d, th_l = x[0], x[1]
            if quantized:
                th_d, th_l = math.floor(th_d / q) * q, math.floor(th_l / q) * q  # whole counts
            u = ctl.step(th_d, th_l, REFERENCE)
            out[k] = x[1]
            x = Phi @ x + Gam[:, 0] * u
        return out

    exact, quantized = run(False), run(True)
    diff = np.abs(quantized - exact)
    assert diff.max() <= bound
    assert abs(exact[-1] - REFERENCE) < 1e-6  # the exact loop has settled
    assert abs(quantized[-800:].mean() - REFERENCE) <= bound


def test_certificate_sampled_loop_is_the_runtime_loop(designs):
    """The certificate's closed-loop matrix reproduces a step-by-step run of the controller."""
    d = designs["hinf"]
    m = d.vertices[0]
    n = m.n_states - 1
    ctl = d.runtime_controller(torque_limit=None)
    M, N = sampled_loop(m, ctl)
    Phi, Gam = zoh(m.A[:n, :n], m.B2[:n], T)
    rng = np.random.default_rng(5)
    x = rng.normal(size=n) * 1e-2
    ctl.step(x[0], x[1], 0.0)
    x = Phi @ x + Gam[:, 0] * 0.0  # the first call only initializes (u = K x with v = z = q = 0)
    xi = np.concatenate([x, ctl._p])
    for _ in range(30):
        u = ctl.step(x[0], x[1], 0.0)
        x = Phi @ x + Gam[:, 0] * u
        xi = M @ xi
        np.testing.assert_allclose(xi[:n], x, rtol=1e-9, atol=1e-12)
    assert N.shape == (M.shape[0], 2)


def test_bad_use_is_refused_with_the_parameter_named():
    with pytest.raises(SpecError, match="omega_d, omega_l"):
        RuntimeController(K=[0.0] * 5, state_names=NAMES4, sample_time=T, velocity="exact").step(0, 0, 0)
    with pytest.raises(SpecError, match="state_names"):
        RuntimeController(K=[0.0] * 5, state_names=("a", "b", "c", "d", "int_e"), sample_time=T)
    with pytest.raises(SpecError, match="bristle_poles"):
        RuntimeController(K=[0.0] * 7, state_names=NAMES6, sample_time=T)
    with pytest.raises(SpecError, match="K"):
        RuntimeController(K=[0.0] * 4, state_names=NAMES4, sample_time=T)
    with pytest.raises(SpecError, match="torque_limit"):
        RuntimeController(K=[0.0] * 5, state_names=NAMES4, sample_time=T, torque_limit=-1.0)
    with pytest.raises(SpecError, match="velocity"):
        RuntimeController(K=[0.0] * 5, state_names=NAMES4, sample_time=T, velocity="psychic")
    with pytest.raises(SpecError, match="sample_time"):
        RuntimeController(K=[0.0] * 5, state_names=NAMES4, sample_time=0.0)


def test_reset_starts_from_rest():
    ctl = RuntimeController(K=[1.0, 2.0, 3.0, 4.0, 5.0], state_names=NAMES4, sample_time=T)
    first = ctl.step(0.3, 0.1, 1.0)
    for k in range(10):
        ctl.step(0.3 + k, 0.1 - k, 1.0)
    ctl.reset()
    assert ctl.step(0.3, 0.1, 1.0) == first == pytest.approx(1.0 * 0.3 + 2.0 * 0.1)


# --- found by mutation testing (docs/maintainers/mutation.md) ----------------------------------


def test_refusals_name_the_gains_and_the_curves():
    from controllers.runtime import BristleCurve

    with pytest.raises(SpecError) as info:
        RuntimeController(K=[0.0] * 4, state_names=NAMES4, sample_time=T)
    assert info.value.name == "K" and "5 gains, one per state of" in str(info.value)
    curve = BristleCurve(sigma0=10.0, coulomb=0.01, static=0.015, stribeck_velocity=0.02, stribeck_exponent=2.0)
    for curves in ((curve,), (curve, curve, curve), (curve, "load")):
        with pytest.raises(SpecError) as info:
            RuntimeController(K=[0.0] * 7, state_names=NAMES6, sample_time=T, bristle_poles=POLES,
                              bristle_friction=curves)
        assert info.value.name == "bristle_friction"
    with pytest.raises(SpecError) as info:  # no friction states: no curves
        RuntimeController(K=[0.0] * 5, state_names=NAMES4, sample_time=T, bristle_friction=(curve, curve))
    assert info.value.name == "bristle_friction"


def test_the_lugre_observer_with_exact_speeds_follows_eq_18():
    """Exact velocities, held constant: the bristle estimates are eq. 18's exact solution from z = 0.

    ``z(t) = (g(v)/sigma0) (1 - exp(-sigma0 |v| t / g(v)))`` (tests/support/oracles.py for g), one sample
    period per step (the first starts the memory at z = 0, then advances it by one period).
    """
    from support.oracles import stribeck

    curves = bristle_curves()
    ctl = RuntimeController(K=[0.0] * 7, state_names=NAMES6, sample_time=T, bristle_poles=POLES,
                            bristle_friction=curves, velocity="exact")
    speeds = (0.3, -0.05)  # rad/s at the drive and the load
    for n in range(1, 41):
        ctl.step(0.0, 0.0, 0.0, omega_d=speeds[0], omega_l=speeds[1])
        for z, f, v in zip(ctl.bristle_estimates, curves, speeds):
            g = float(stribeck(f, v))
            expected = math.copysign(g / f.sigma0, v) * (1.0 - math.exp(-f.sigma0 * abs(v) * n * T / g))
            assert z == pytest.approx(expected, rel=1e-9, abs=1e-15), n
    assert abs(ctl.bristle_estimates[0]) > 0.5 * curves[0].coulomb / curves[0].sigma0


# --- survivors of the complete mutation run of controllers/runtime.py (docs/maintainers/mutation.md) ----------

_CURVE_FIELDS = ("sigma0", "coulomb", "static", "stribeck_velocity", "stribeck_exponent")


@pytest.mark.parametrize("field", _CURVE_FIELDS)
def test_a_curve_parameter_that_is_not_a_positive_number_is_refused_by_name(field):
    from controllers.runtime import BristleCurve

    good = dict(sigma0=10.0, coulomb=0.01, static=0.015, stribeck_velocity=0.02, stribeck_exponent=2.0)
    for bad in (0.0, -1.0):
        with pytest.raises(SpecError) as info:
            BristleCurve(**dict(good, **{field: bad}))
        assert (info.value.name, info.value.value, info.value.expected) == (field, bad, "a finite number > 0")
    for bad in (math.inf, math.nan, True):
        with pytest.raises(SpecError) as info:
            BristleCurve(**dict(good, **{field: bad}))
        assert info.value.name == field and info.value.expected == "a finite real number"


@pytest.mark.parametrize("v, z0", [(1.0, 0.0), (-1.0, 2e-4), (0.3, -1e-3)])
def test_the_bristle_advance_is_the_integrated_ode_at_unit_speed(v, z0):
    """eq. 18 at frozen speed integrated by Radau (the Stribeck speed 2 rad/s puts 1 rad/s on the slope)."""
    from scipy.integrate import solve_ivp

    from controllers.runtime import BristleCurve

    c = BristleCurve(sigma0=50.0, coulomb=0.05, static=0.07, stribeck_velocity=2.0, stribeck_exponent=1.5)
    g = c.coulomb + (c.static - c.coulomb) * math.exp(-abs(v / 2.0) ** 1.5)
    ref = solve_ivp(lambda t, z: [v - c.sigma0 * abs(v) * z[0] / g], (0, 2e-3), [z0], method="Radau",
                    rtol=1e-12, atol=1e-15).y[0, -1]
    assert c.advance(z0, v, 2e-3) == pytest.approx(ref, rel=1e-8, abs=1e-14)


def test_exact_velocities_need_both():
    ctl = RuntimeController(K=[0.0] * 5, state_names=NAMES4, sample_time=T, velocity="exact")
    for given in ((1.0, None), (None, 1.0)):
        with pytest.raises(SpecError) as info:
            ctl.step(0.0, 0.0, 0.0, *given)
        assert (info.value.name, info.value.value, info.value.expected) == (
            "omega_d, omega_l", given, "both velocities with velocity = exact")


def test_negative_saturation_mirrors_the_positive_one():
    """The blocked load of the anti-windup test with a reference of -pi/2: the torque sits at -limit, saturated, and
    the integrator is held where K_q q = -limit."""
    K = [-1.0, -2.0, -0.1, -0.1, 5.0]
    limit = 0.5
    ctl = RuntimeController(K=K, state_names=NAMES4, sample_time=T, torque_limit=limit)
    assert ctl.saturated is False  # no torque yet
    first = ctl.step(0.0, 0.0, -math.pi / 2)
    assert first == 0.0 and ctl.saturated is False  # q_0 = 0: nothing to clip yet, and a plain bool
    torques = [ctl.step(0.0, 0.0, -math.pi / 2) for _ in range(2000)]
    assert min(torques) >= -limit and torques[-1] == -limit and ctl.saturated is True
    assert K[-1] * ctl.integrator == pytest.approx(-limit, rel=1e-12)
    ctl.reset()
    assert ctl.saturated is False and ctl.integrator == 0.0


def test_without_integral_gain_saturation_does_not_stop_the_integral():
    """K_q = 0: no increment of the integrator pushes the torque out, so q stays the trapezoidal integral of e."""
    limit, e = 0.5, 0.8
    ctl = RuntimeController(K=[-1.0, 0.0, 0.0, 0.0, 0.0], state_names=NAMES4, sample_time=T, torque_limit=limit)
    for _ in range(100):
        u = ctl.step(-2.0, 0.0, e)  # K theta_d = 2 N m: saturated throughout
    assert u == limit and ctl.saturated
    assert ctl.integrator == pytest.approx(e * 99 * T, rel=1e-12)


@pytest.mark.parametrize("tau", [0.0, 3e-3])
def test_the_first_sample_starts_from_rest_whatever_the_measured_speeds(tau):
    """Exact velocities (0.3, -0.05) rad/s at the first sample: the bristle estimates and the integral start at 0;
    with estimated velocities and a low-pass the velocity estimates do too (v_0 = 0)."""
    K = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]
    exact = RuntimeController(K=K, state_names=NAMES6, sample_time=T, bristle_poles=POLES, velocity="exact",
                              velocity_filter_time_constant=tau)
    u = exact.step(0.2, 0.1, 0.5, omega_d=0.3, omega_l=-0.05)
    # z_0 = 0 to rounding (a first estimate of the mean speed alone would be g0 omega ~ 1e-6 rad)
    assert exact.bristle_estimates == pytest.approx((0.0, 0.0), abs=1e-15) and exact.integrator == 0.0
    assert u == pytest.approx(0.2 + 2 * 0.1 + 3 * 0.3 + 4 * -0.05, rel=1e-12)
    est = RuntimeController(K=K, state_names=NAMES6, sample_time=T, bristle_poles=POLES,
                            velocity_filter_time_constant=tau)
    assert est.step(0.2, 0.1, 0.5) == pytest.approx(0.2 + 2 * 0.1, rel=1e-12)
    assert est.velocity_estimates == (0.0, 0.0) and est.bristle_estimates == (0.0, 0.0)


def test_the_exact_velocity_realization_takes_the_linearized_update_on_the_interval_s_mean_speed():
    """With exact velocities the bristle update linearized at a point, ``dz_k = phi dz_{k-1} + b dv``, takes
    ``dv = (omega_{k-1} + omega_k) / 2``: the realization's rows (hand values of phi and b)."""
    ctl = RuntimeController(K=[1.0] * 7, state_names=NAMES6, sample_time=T, bristle_poles=POLES, velocity="exact")
    (phi_d, b_d), (phi_l, b_l) = (0.9, 2e-4), (0.8, 3e-4)
    real = linear_realization(ctl, bristle_update=((phi_d, b_d), (phi_l, b_l)))
    m, y = real.memory, real.inputs
    for z, w, prev, phi, b in (("z_d_hat", "omega_d", "omega_d_prev", phi_d, b_d),
                               ("z_l_hat", "omega_l", "omega_l_prev", phi_l, b_l)):
        assert real.A[m.index(z), m.index(z)] == pytest.approx(phi, rel=1e-15)
        assert real.A[m.index(z), m.index(prev)] == pytest.approx(b / 2, rel=1e-15)
        assert real.B[m.index(z), y.index(w)] == pytest.approx(b / 2, rel=1e-15)


@pytest.mark.parametrize("velocity", ["estimated", "exact"])
def test_the_realization_s_inputs_are_the_angles_the_reference_and_the_exact_speeds(velocity):
    """Named in order; the reference enters only the error: ``q_k = q_{k-1} + T (e_{k-1} + e_k) / 2``, ``e = r - theta_l``."""
    ctl = RuntimeController(K=[1.0] * 5, state_names=NAMES4, sample_time=T, velocity=velocity)
    real = linear_realization(ctl)
    assert real.inputs == ("theta_d", "theta_l", "reference") + (("omega_d", "omega_l") if velocity == "exact" else ())
    r, th = real.inputs.index("reference"), real.inputs.index("theta_l")
    q, e = real.memory.index("q"), real.memory.index("e_prev")
    assert (real.B[q, r], real.B[e, r], real.B[q, th], real.B[e, th]) == pytest.approx((T / 2, 1.0, -T / 2, -1.0))
    assert np.count_nonzero(real.B[:, r]) == 2


def test_the_low_pass_lags_both_velocity_estimates_alike():
    """Ramps of 0.4 and -0.7 rad/s on the two angles from rest: the backward difference is the slope from the
    second sample on (0 at the first), so the low-pass gives ``w_k = s (1 - beta^k)``, ``beta = exp(-T / tau)``."""
    tau = 4e-3
    beta = math.exp(-T / tau)
    ctl = RuntimeController(K=[0.0] * 5, state_names=NAMES4, sample_time=T, velocity_filter_time_constant=tau)
    slopes = (0.4, -0.7)
    for k in range(30):
        ctl.step(slopes[0] * k * T, slopes[1] * k * T, 0.0)
        expected = tuple(s * (1 - beta ** k) for s in slopes)
        assert ctl.velocity_estimates == pytest.approx(expected, rel=1e-9, abs=1e-15), k


def _refusal(**kw) -> tuple:
    args = dict(K=[1.0] * 5, state_names=NAMES4, sample_time=T)
    args.update(kw)
    with pytest.raises(SpecError) as info:
        RuntimeController(**args)
    return info.value.name, info.value.value, info.value.expected


def test_every_refusal_of_the_controller_names_the_parameter_the_value_and_what_was_expected():
    names = ("theta_d", "theta_l", "omega_d", "omega_l", "q")
    assert _refusal(state_names=names) == ("state_names", names, f"{NAMES4} or {NAMES6}")
    assert _refusal(K=[1.0] * 4) == ("K", [1.0] * 4, f"5 gains, one per state of {NAMES4}")
    name, value, expected = _refusal(K=[1.0, 2.0, math.nan, 4.0, 5.0])
    assert (name, math.isnan(value), expected) == ("K[2]", True, "a finite real number")
    assert _refusal(sample_time=math.inf) == ("sample_time", math.inf, "a finite real number")
    assert _refusal(sample_time="1 ms") == ("sample_time", "1 ms", "a finite real number")  # not a number at all
    assert _refusal(sample_time=0.0) == ("sample_time", 0.0, "a period > 0 s")
    assert _refusal(sample_time=-T) == ("sample_time", -T, "a period > 0 s")
    assert _refusal(velocity="psychic") == ("velocity", "psychic", "one of estimated, exact")
    assert _refusal(velocity_filter_time_constant=-1e-3) == (
        "velocity_filter_time_constant", -1e-3, "a time constant >= 0 s")
    assert _refusal(velocity_filter_time_constant=math.inf) == (
        "velocity_filter_time_constant", math.inf, "a finite real number")
    for limit in (0.0, -1.0):
        assert _refusal(torque_limit=limit) == ("torque_limit", limit, "a torque > 0 N m, or None for no limit")
    assert _refusal(torque_limit=math.inf) == ("torque_limit", math.inf, "a finite real number")
    six = dict(K=[1.0] * 7, state_names=NAMES6)
    for poles in (None, (1.0,), (1.0, 2.0, 3.0)):
        assert _refusal(bristle_poles=poles, **six) == (
            "bristle_poles", poles, "(a_d, a_l) in 1/s for the friction states")
    for poles in ((0.0, 5.0), (5.0, -1.0)):
        assert _refusal(bristle_poles=poles, **six) == (
            "bristle_poles", poles, "poles a > 0 (1/s) of z' = omega - a z")
    assert _refusal(bristle_poles=(5.0, math.nan), **six)[::2] == ("bristle_poles[1]", "a finite real number")
    curves = bristle_curves()
    assert _refusal(bristle_friction=curves[:1], bristle_poles=POLES, **six) == (
        "bristle_friction", curves[:1], "(drive, load) BristleCurve for a design with friction states")


def test_integer_gains_and_periods_are_numbers():
    ctl = RuntimeController(K=[1, 2, 3, 4, 5], state_names=NAMES4, sample_time=1)
    assert ctl.K == (1.0, 2.0, 3.0, 4.0, 5.0) and ctl.sample_time == 1.0
    assert ctl.step(1, 2, 0) == pytest.approx(5.0)


@pytest.mark.parametrize("velocity", ["estimated", "exact"])
def test_each_disc_s_lugre_observer_follows_its_own_curve_on_the_stribeck_slope(velocity):
    """Speeds of 0.02 and -0.015 rad/s, on the Stribeck slope where the drive's and the load's curves differ
    (above it their g / sigma0 and sigma0 / g coincide): each estimate is eq. 18's solution with its disc's curve.
    Estimated velocities: the first sample's speed is 0 (z stays 0), then the angle increments give the speed."""
    from support.oracles import stribeck

    curves = bristle_curves()
    speeds = (0.02, -0.015)
    ctl = RuntimeController(K=[0.0] * 7, state_names=NAMES6, sample_time=T, bristle_poles=POLES,
                            bristle_friction=curves, velocity=velocity)
    targets = [math.copysign(float(stribeck(f, v)) / f.sigma0, v) for f, v in zip(curves, speeds)]
    swapped = float(stribeck(curves[1], speeds[0])) / curves[1].sigma0  # the drive's speed on the load's curve
    assert abs(swapped - targets[0]) > 0.02 * targets[0]  # the curves differ here
    for k in range(60):
        if velocity == "exact":
            ctl.step(0.0, 0.0, 0.0, omega_d=speeds[0], omega_l=speeds[1])
            t = (k + 1) * T  # the first sample starts at z = 0 and advances one period
        else:
            ctl.step(speeds[0] * k * T, speeds[1] * k * T, 0.0)
            t = k * T
        for z, f, v, target in zip(ctl.bristle_estimates, curves, speeds, targets):
            g = float(stribeck(f, v))
            assert z == pytest.approx(target * (1.0 - math.exp(-f.sigma0 * abs(v) * t / g)), rel=1e-9, abs=1e-15), k


def test_a_law_without_friction_states_has_no_bristle_poles_and_ignores_a_bristle_update():
    ctl = RuntimeController(K=[1.0] * 5, state_names=NAMES4, sample_time=T, bristle_poles=POLES)
    assert ctl.bristle_poles is None
    plain, updated = linear_realization(ctl), linear_realization(ctl, bristle_update=((0.5, 1e-3), (0.5, 1e-3)))
    for a, b in ((plain.A, updated.A), (plain.B, updated.B), (plain.C, updated.C), (plain.D, updated.D)):
        np.testing.assert_array_equal(a, b)


def test_slow_bristle_poles_are_accepted():
    """Any pole a > 0 is a decaying filter, however slow (0.5 1/s: phi = exp(-a T) just below 1)."""
    ctl = RuntimeController(K=[1.0] * 7, state_names=NAMES6, sample_time=T, bristle_poles=(0.5, 0.8))
    assert ctl.bristle_poles == (0.5, 0.8)
    assert ctl._phi == pytest.approx((math.exp(-0.5 * T), math.exp(-0.8 * T)), rel=1e-15)


def test_the_step_that_integrates_up_to_the_limit_is_not_a_clip_and_the_law_is_odd():
    """A blocked load, references of +-pi/2: the first sample that reaches the limit gets there by keeping part of
    the integrator's increment, exactly at +-limit and not flagged as clipped; negating the reference negates every
    torque bit for bit and leaves every flag as it is (the law is odd)."""
    K = [-1.0, -2.0, -0.1, -0.1, 5.0]
    limit = 0.5
    runs = {}
    for sign in (1.0, -1.0):
        ctl = RuntimeController(K=K, state_names=NAMES4, sample_time=T, torque_limit=limit)
        runs[sign] = [(ctl.step(0.0, 0.0, sign * math.pi / 2), ctl.saturated) for _ in range(400)]
    for sign, run in runs.items():
        k = next(i for i, (u, _) in enumerate(run) if abs(u) >= limit)
        assert run[k] == (sign * limit, False)  # integrated up to the edge: not clipped
        assert all(abs(u) < limit and not s for u, s in run[:k])
    assert [(-u, s) for u, s in runs[1.0]] == runs[-1.0]
