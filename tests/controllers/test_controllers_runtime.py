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
