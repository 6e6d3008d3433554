"""The certificate's numerical tools against closed forms and scipy, and its honesty."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.signal as sig

from controllers import lti
from controllers.certificate import MAX_STEP_SAMPLES, StepResponse, certify, step_response
from controllers.errors import SpecError
from controllers.lti import hinf_norm, l1_norms, lq_cost, zoh
from controllers.spec import DesignSpec, PoleRegion
from support.paper_problem import paper_design, scalar

# its module-scoped fixtures are built once: the whole file runs on one xdist worker (pyproject.toml)
pytestmark = pytest.mark.xdist_group("controllers_certificate")


def _sweep(A, B, C, D=None, w=None):
    """max sigma_max(G(jw)) over a dense logarithmic grid (a lower bound of the norm)."""
    D = np.zeros((C.shape[0], B.shape[1])) if D is None else D
    w = np.logspace(-3, 4, 4000) if w is None else w
    n = A.shape[0]
    return max(np.linalg.svd(C @ np.linalg.solve(1j * x * np.eye(n) - A, B) + D, compute_uv=False)[0]
               for x in w)


def test_hinf_norm_of_a_first_order_lag_is_its_dc_gain():
    a = 3.0
    assert hinf_norm(np.array([[-a]]), np.array([[1.0]]), np.array([[1.0]])) == pytest.approx(1 / a, rel=1e-7)


@pytest.mark.parametrize("zeta", [0.05, 0.2, 0.5])
def test_hinf_norm_of_a_resonance_is_the_resonant_peak(zeta):
    wn = 40.0
    A = np.array([[0.0, 1.0], [-wn**2, -2 * zeta * wn]])
    B = np.array([[0.0], [wn**2]])
    C = np.array([[1.0, 0.0]])
    peak = 1.0 / (2 * zeta * math.sqrt(1 - zeta**2))  # |G| at w = wn sqrt(1 - 2 zeta^2)
    assert hinf_norm(A, B, C) == pytest.approx(peak, rel=1e-6)


def test_hinf_norm_of_random_mimo_systems_matches_a_dense_sweep():
    rng = np.random.default_rng(11)
    for _ in range(5):
        n = 6
        A = rng.normal(size=(n, n))
        A -= (np.linalg.eigvals(A).real.max() + rng.uniform(0.05, 1.0)) * np.eye(n)
        B, C, D = rng.normal(size=(n, 2)), rng.normal(size=(3, n)), 0.1 * rng.normal(size=(3, 2))
        norm = hinf_norm(A, B, C, D)
        sweep = _sweep(A, B, C, D, w=np.concatenate([[0.0], np.logspace(-3, 3, 6000)]))
        assert sweep <= norm * (1 + 1e-6)
        assert sweep >= norm * (1 - 1e-3)


def test_the_norm_of_an_unstable_system_is_not_trusted():
    A = np.array([[0.1, 0.0], [0.0, -1.0]])  # finite frequency response, unstable
    assert hinf_norm(A, np.ones((2, 1)), np.ones((1, 2))) == math.inf
    assert lq_cost(A, np.eye(2), np.eye(2)) == math.inf


def test_zoh_matches_scipy():
    rng = np.random.default_rng(2)
    A, B = rng.normal(size=(4, 4)), rng.normal(size=(4, 1))
    Phi, Gam = zoh(A, B, 1e-3)
    Ad, Bd, *_ = sig.cont2discrete((A, B, np.eye(4), np.zeros((4, 1))), 1e-3, method="zoh")
    np.testing.assert_allclose(Phi, Ad, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Gam, Bd, rtol=1e-10, atol=1e-14)



def test_a_remembered_zoh_is_the_computed_one_owned_by_its_caller_and_bounded(monkeypatch):
    """The memo returns the bits of the matrix exponential itself, in new arrays each call (a caller that
    writes into one leaves the next call's alone), keyed by the exact bits (a change in the last bit of ``A``
    or of ``T`` is a new hold), and drops its oldest entry at its size."""
    monkeypatch.setattr(lti, "_zoh_memo", {})
    monkeypatch.setattr(lti, "ZOH_MEMO_SIZE", 3)
    rng = np.random.default_rng(5)
    A, B, T = rng.normal(size=(4, 4)), rng.normal(size=(4, 1)), 1e-3
    E = sla.expm(np.block([[A, B], [np.zeros((1, 5))]]) * T)
    Phi, Gam = zoh(A, B, T)
    np.testing.assert_array_equal(Phi, E[:4, :4])
    np.testing.assert_array_equal(Gam, E[:4, 4:])
    Phi[:] = 0.0
    again, _ = zoh(A, B, T)
    np.testing.assert_array_equal(again, E[:4, :4])
    assert len(lti._zoh_memo) == 1
    A2 = A.copy()
    A2[0, 0] = np.nextafter(A2[0, 0], np.inf)
    zoh(A2, B, T)
    assert len(lti._zoh_memo) == 2  # one bit of A: a hold of its own, not the remembered one
    zoh(A, B, np.nextafter(T, 1.0))
    assert len(lti._zoh_memo) == 3
    zoh(A, 2 * B, T)
    held = [(a, b, t) for _, _, a, b, t in lti._zoh_memo]
    assert len(held) == 3 and (A.tobytes(), B.tobytes(), T) not in held  # the oldest, the first hold, dropped
    np.testing.assert_array_equal(zoh(A, B, T)[0], E[:4, :4])  # dropped first, computed again: the same bits

def test_l1_norm_is_the_sum_of_the_impulse_response():
    rng = np.random.default_rng(4)
    M = rng.normal(size=(5, 5))
    M *= 0.995 / np.abs(np.linalg.eigvals(M)).max()
    N, c = rng.normal(size=(5, 2)), rng.normal(size=5)
    w, total = N.copy(), np.zeros(2)
    for _ in range(20000):
        total += np.abs(c @ w)
        w = M @ w
    np.testing.assert_allclose(l1_norms(M, N, c), total, rtol=1e-8)
    assert np.all(l1_norms(M * 1.02, N, c) == math.inf)


@pytest.fixture(scope="module")
def designs():
    """The paper's designs (tests/support/paper_problem.npz), and its reference step (rad)."""
    return scalar("reference"), {name: paper_design(name) for name in ("hinf", "hinf_backlash", "robust_lq")}


def test_step_response_matches_lsim(designs):
    reference, ds = designs
    d = ds["hinf_backlash"]
    m = d.vertices[2]
    K = d.K[None, :]
    res = step_response(m, K, reference=reference, time_step=2.5e-4)
    t = np.arange(0, 3.0, 2.5e-4)
    A = m.A + m.B2 @ K
    _, y, x = sig.lsim((A, m.B1[:, [1]], np.vstack([K, np.eye(5)[[1]]]), np.zeros((2, 1))),
                       np.full_like(t, reference), t)
    assert res.peak_torque == pytest.approx(np.abs(y[:, 0]).max(), rel=1e-6)
    assert res.overshoot_pct == pytest.approx(100 * (y[:, 1].max() - reference) / reference, abs=1e-6)


def _certify(d, K, *, torque_limit: float | None = None, **kw):
    spec = d.spec
    return certify(K=K, state_names=d.state_names, vertices=d.vertices, grid=(), output=d.output,
                   bound_name=d.bound_name, bound=d.bound, region=spec.region, sample_time=d.sample_time,
                   torque_limit=scalar("torque_limit") if torque_limit is None else torque_limit,
                   reference=scalar("reference"), encoder_resolution=scalar("encoder_resolution"),
                   bristle_poles=d.bristle_poles,
                   initial_covariance=getattr(spec, "initial_covariance", None), **kw)


@pytest.mark.parametrize("name", ["hinf_backlash", "robust_lq"])
def test_a_gain_that_destabilizes_a_vertex_is_reported_unstable(designs, name):
    _, ds = designs
    d = ds[name]
    for factor in np.concatenate([np.logspace(0, 3, 61), [-1.0]]):  # robust_lq: vertex4 alone at 15.8
        K = d.K * factor
        unstable = [i for i, m in enumerate(d.vertices)
                    if np.linalg.eigvals(m.A + m.B2 @ K[None, :]).real.max() >= 0]
        if unstable:
            break
    assert unstable, "no scaling of K destabilized a vertex"
    cert = _certify(d, K)
    assert not cert.ok
    for i, p in enumerate(cert.vertices):
        reported = any(f.startswith(f"{p.name}: unstable") for f in cert.failures)
        assert reported == (i in unstable)
        if i in unstable:
            assert p.max_real_part >= 0
            assert (p.hinf_norm if d.bound_name == "gamma" else p.lq_cost) == math.inf


def test_a_gain_that_exceeds_the_torque_limit_is_reported(designs):
    _, ds = designs
    d = ds["robust_lq"]
    cert = _certify(d, d.K, torque_limit=0.1)
    assert any("torque limit 0.1 N m" in f for f in cert.failures)


def test_norm_never_above_gamma_and_cost_never_above_the_bound(designs):
    _, ds = designs
    for name in ("hinf", "hinf_backlash"):
        d = ds[name]
        norms = [p.hinf_norm for p in d.certificate.points]
        assert len(norms) == 4 + DesignSpec().grid_points ** 2
        assert max(norms) <= d.gamma
        # the Hamiltonian norm is the frequency response's peak
        m, K = d.vertices[0], d.K[None, :]
        C = d.output.C2 + d.output.D2 @ K
        sweep = _sweep(m.A + m.B2 @ K, m.B1, C, w=np.concatenate([[0.0], np.logspace(-3, 3.5, 3000)]))
        assert sweep <= norms[0] * (1 + 1e-6) and sweep >= norms[0] * (1 - 1e-3)
    d = ds["robust_lq"]
    costs = [p.lq_cost for p in d.certificate.points]
    assert max(costs) <= d.cost_bound
    assert max(costs) >= 0.5 * d.cost_bound  # the guarantee is not vacuous


def test_lq_cost_is_the_integrated_quadratic_cost():
    """``trace(Sigma0 P)`` against ``integral trace(Q e^{At} Sigma0 e^{A't}) dt`` (Simpson, no Lyapunov solve)."""
    from scipy.integrate import simpson
    from scipy.linalg import expm

    rng = np.random.default_rng(8)
    A = rng.normal(size=(4, 4))
    A -= (np.linalg.eigvals(A).real.max() + 0.5) * np.eye(4)  # slowest pole at -0.5
    R = rng.normal(size=(4, 4))
    Q, S = R @ R.T, np.diag([1.0, 2.0, 0.5, 0.1])
    dt, n = 4e-3, 20001  # 80 s: e^{-0.5 * 80} is 4e-18
    Phi = expm(A * dt)
    values, Sigma = np.empty(n), S.copy()
    for k in range(n):
        values[k] = np.trace(Q @ Sigma)
        Sigma = Phi @ Sigma @ Phi.T
    assert lq_cost(A, Q, S) == pytest.approx(float(simpson(values, dx=dt)), rel=1e-7)
    assert lq_cost(A + 0.6 * np.eye(4), Q, S) == math.inf  # no longer Hurwitz


# A two-inertia belt drive written out here (drive J_d, load J_l, belt k, c; load torque d),
# with the integral of e = r - theta_l appended, and a gain placed by hand: the certificate's
# checks on a design whose poles are known exactly.
_J_D, _J_L, _K_BELT, _C_BELT = 2e-4, 8e-4, 4.0, 2e-3
_NAMES = ("theta_d", "theta_l", "omega_d", "omega_l", "int_e")


def _pair(zeta: float, wn: float) -> list[complex]:
    w = wn * math.sqrt(1 - zeta * zeta)
    return [complex(-zeta * wn, w), complex(-zeta * wn, -w)]


def _two_inertia_design(zeta: float):
    """``(servo model, K, output)``: slowest-damped pole pair ``zeta`` at 40 rad/s, 0.8 at 60, -20."""
    from controllers.augmentation import PerformanceOutput, ServoModel

    A = np.zeros((5, 5))
    A[0, 2] = A[1, 3] = 1.0
    kd, cd, kl, cl = _K_BELT / _J_D, _C_BELT / _J_D, _K_BELT / _J_L, _C_BELT / _J_L
    A[2, :4] = [-kd, kd, -cd, cd]
    A[3, :4] = [kl, -kl, cl, -cl]
    A[4, 1] = -1.0
    B1 = np.zeros((5, 2))
    B1[3, 0], B1[4, 1] = 1 / _J_L, 1.0
    B2 = np.zeros((5, 1))
    B2[2, 0] = 1 / _J_D
    K = -sig.place_poles(A, B2, _pair(zeta, 40.0) + _pair(0.8, 60.0) + [-20.0]).gain_matrix[0]
    return ServoModel(A=A, B1=B1, B2=B2), K, PerformanceOutput(C2=np.eye(5)[[1, 4]], D2=np.zeros((2, 1)))


def _certify_one(m, K, output, *, sample_time, region):
    return certify(K=K, state_names=_NAMES, vertices=[m], grid=(), output=output, bound_name="gamma",
                   bound=math.inf, region=region, sample_time=sample_time, torque_limit=1.0, reference=0.1,
                   encoder_resolution=1e-3, torque_check=False)


def _hand_sampled_loop(m, K, T, *, estimated: bool) -> np.ndarray:
    """The sampled loop of ``u_k = K [x_k, q_k]``, ``q_k = q_{k-1} + T (e_{k-1} + e_k) / 2``,
    ``e = -theta_l`` (reference 0), the plant held over the period; velocities exact, or the
    backward difference ``(theta_k - theta_{k-1}) / T``. State ``[x_k, (theta_{k-1},) q_{k-1}, e_{k-1}]``."""
    from scipy.linalg import expm

    E = expm(np.block([[m.A[:4, :4], m.B2[:4]], [np.zeros((1, 5))]]) * T)
    Phi, Gam = E[:4, :4], E[:4, 4]
    Kx, Kq = K[:4], K[4]
    n = 8 if estimated else 6
    iq, ie = n - 2, n - 1
    # rows: e_k and q_k as linear maps of the loop state
    e_k = np.zeros(n)
    e_k[1] = -1.0
    q_k = np.zeros(n)
    q_k[iq], q_k[ie] = 1.0, T / 2
    q_k += T / 2 * e_k
    u_k = Kq * q_k
    u_k[:2] += Kx[:2]
    if estimated:
        for i in (0, 1):  # omega_hat_i = (theta_i,k - theta_i,k-1) / T
            u_k[i] += Kx[2 + i] / T
            u_k[4 + i] -= Kx[2 + i] / T
    else:
        u_k[2:4] += Kx[2:4]
    M = np.zeros((n, n))
    M[:4, :4] = Phi
    M[:4] += np.outer(Gam, u_k)
    if estimated:
        M[4, 0] = M[5, 1] = 1.0
    M[iq], M[ie] = q_k, e_k
    return M


def test_the_certificate_reports_each_velocity_source_s_own_sampled_loop():
    """The exact and estimated radii are those of the two loops built by hand, which differ."""
    m, K, output = _two_inertia_design(0.5)
    T = 5e-3  # |s| T up to 0.3: the backward difference's lag shows in the spectral radius
    p = _certify_one(m, K, output, sample_time=T, region=PoleRegion.none()).vertices[0]
    radius = {est: float(np.abs(np.linalg.eigvals(_hand_sampled_loop(m, K, T, estimated=est))).max())
              for est in (False, True)}
    assert abs(radius[True] - radius[False]) > 5e-3  # the two sources are told apart
    assert p.sampled_spectral_radius == pytest.approx(radius[False], rel=1e-9)
    assert p.sampled_spectral_radius_estimated == pytest.approx(radius[True], rel=1e-9)


def test_the_damping_check_passes_at_the_cone_and_fails_just_inside_it():
    """Poles placed with damping 0.5: a cone of 0.5 holds them (rounding is forgiven), one of
    0.5 (1 + 1e-7), a damping below the bound by far more than the tolerance, does not."""
    m, K, output = _two_inertia_design(0.5)
    ev = np.linalg.eigvals(m.A + m.B2 @ K[None, :])
    assert float(np.min(-ev.real / np.abs(ev))) == pytest.approx(0.5, rel=1e-11)  # the placement held
    T = 1e-3
    at = _certify_one(m, K, output, sample_time=T, region=PoleRegion(min_damping=0.5))
    assert at.ok, at.failures
    assert at.vertices[0].min_damping == pytest.approx(0.5, rel=1e-11)
    below = _certify_one(m, K, output, sample_time=T, region=PoleRegion(min_damping=0.5 * (1 + 1e-7)))
    assert len(below.failures) == 1 and below.failures[0].startswith("vertex1: damping 0.5 < min_damping")


def test_the_decay_and_disc_margins_refuse_a_stable_loop_between_them_and_plain_stability():
    """Poles placed by hand (slowest real part -20 1/s, fastest |s| = 60 rad/s): a stable loop, so plain
    stability passes it; a decay margin of 25 1/s and a disc of 50 rad/s, both beyond it, each refuse it,
    and a margin of 15 1/s or a disc of 70 rad/s, both short of it, do not."""
    m, K, output = _two_inertia_design(0.5)
    ev = np.linalg.eigvals(m.A + m.B2 @ K[None, :])
    assert ev.real.max() == pytest.approx(-20.0, rel=1e-9) and np.abs(ev).max() == pytest.approx(60.0, rel=1e-9)
    T = 1e-3
    plain = _certify_one(m, K, output, sample_time=T, region=PoleRegion.none())
    assert plain.ok, plain.failures
    inside = _certify_one(m, K, output, sample_time=T,
                          region=PoleRegion(min_decay_rate=15.0, max_pole_magnitude_per_sample=70.0 * T))
    assert inside.ok, inside.failures
    slow = _certify_one(m, K, output, sample_time=T,
                        region=PoleRegion(min_decay_rate=25.0, max_pole_magnitude_per_sample=math.inf))
    assert len(slow.failures) == 1 and slow.failures[0].startswith("vertex1: slowest pole decays at 20 1/s"), \
        slow.failures
    fast = _certify_one(m, K, output, sample_time=T,
                        region=PoleRegion(min_decay_rate=0.0, max_pole_magnitude_per_sample=50.0 * T))
    assert len(fast.failures) == 1 and fast.failures[0].startswith("vertex1: fastest pole 60 rad/s outside"), \
        fast.failures


def test_the_loop_certificate_s_decay_margin_refuses_a_loop_between_it_and_plain_stability():
    """The runtime loop's spectral radius rho (the hand-built sampled loop, estimated velocities) is a decay
    of -ln(rho)/T 1/s: a stated margin 20 % above it must refuse the loop although rho < 1, one 20 % below
    must pass it, and the bound reported is exp(-margin T)."""
    from controllers.loop_certificate import LoopPlant, OperatingPoint, certify_loop

    m, K, _ = _two_inertia_design(0.5)
    T = 5e-3
    rho = float(np.abs(np.linalg.eigvals(_hand_sampled_loop(m, K, T, estimated=True))).max())
    assert 0.9 < rho < 1.0  # stable, decaying at about 6 1/s (the backward difference slows it)
    decay = -math.log(rho) / T
    plant = LoopPlant("vertex1", m.A[:4, :4], m.B2[:4])

    def cert(rate):
        return certify_loop(K=K, state_names=_NAMES, sample_time=T, bristle_poles=None, velocity="estimated",
                            velocity_filter_time_constant=0.0, bristle_friction=None,
                            operating_points=[OperatingPoint("rest", (0.0, 0.0))], plants={"rest": [plant]},
                            friction_free=[plant], min_decay_rate=rate, delays=(0,))

    below, above = cert(0.8 * decay), cert(1.2 * decay)
    assert all(c.spectral_radius == pytest.approx(rho, rel=1e-9) for c in below.checks)
    assert below.ok, below.failures
    assert not above.ok and len(above.failures) == 2, above.failures  # with and without friction (the same plant)
    assert "sampled spectral radius" in above.failures[0]
    assert above.radius_bound == pytest.approx(math.exp(-1.2 * decay * T), rel=1e-12)


def _lsim_settling(m, K, reference: float, horizon: float, time_step: float) -> tuple[float, float, float]:
    """``(settling, overshoot_pct, peak_torque)`` of the step by scipy.signal.lsim on a grid of ``time_step``:
    settling is the end of the last sample outside the 2 % band of theta_l around the reference."""
    t = np.arange(0.0, horizon + time_step / 2, time_step)
    A = m.A + m.B2 @ K
    n = A.shape[0]
    _, y, _ = sig.lsim((A, m.B1[:, [1]], np.vstack([K, np.eye(n)[[1]]]), np.zeros((2, 1))),
                       np.full_like(t, reference), t)
    out = np.nonzero(np.abs(y[:, 1] - reference) > 0.02 * abs(reference))[0]
    settling = (out[-1] + 1) * time_step if out.size else 0.0
    return settling, 100 * (y[:, 1].max() - reference) / reference, float(np.abs(y[:, 0]).max())


@pytest.mark.parametrize("zeta", [0.2, 0.7])
def test_step_figures_of_the_certificate_match_lsim_and_the_closed_form(zeta):
    """The certificate's settling time, overshoot and peak torque against scipy.signal.lsim on the same grid
    (settling to one grid step); the lightly damped loop (its slowest pole pair at 40 rad/s with damping zeta)
    settles after at least the pair's 2 % envelope time ln(50) / (zeta 40) less one period of the pair."""
    m, k, output = _two_inertia_design(zeta)
    K = k[None, :]
    reference, time_step = 0.1, 2.5e-4
    res = step_response(m, K, reference=reference, time_step=time_step)
    settling, overshoot, peak = _lsim_settling(m, K, reference, res.horizon, time_step)
    assert res.settling_time == pytest.approx(settling, abs=1.01 * time_step)
    assert res.overshoot_pct == pytest.approx(overshoot, abs=1e-6)
    assert res.peak_torque == pytest.approx(peak, rel=1e-6)
    assert res.settling_time < 0.5 * res.horizon  # the horizon does not cut the settling short
    if zeta == 0.2:  # the pair dominates: its envelope bounds the settling from below
        wd = 40.0 * math.sqrt(1 - zeta ** 2)
        assert res.settling_time > math.log(50) / (zeta * 40.0) - 2 * math.pi / wd
    # the certificate reports the same figures it simulates
    p = _certify_one(m, k, output, sample_time=1e-3, region=PoleRegion.none()).vertices[0]
    assert p.step.settling_time == pytest.approx(settling, abs=1e-3)
    assert p.step.overshoot_pct == pytest.approx(overshoot, abs=0.05)


def test_step_figures_of_a_paper_design_match_lsim(designs):
    """The settling time of a paper design's step (the certificate's figure) against lsim, to one grid step."""
    reference, ds = designs
    d = ds["hinf_backlash"]
    m, K = d.vertices[2], d.K[None, :]
    res = step_response(m, K, reference=reference, time_step=2.5e-4)
    settling, _, _ = _lsim_settling(m, K, reference, res.horizon, 2.5e-4)
    assert 0.05 < settling < res.horizon
    assert res.settling_time == pytest.approx(settling, abs=1.01 * 2.5e-4)


def test_the_quantization_bound_is_reached_by_the_worst_encoder_errors():
    """The runtime controller's own step() on the ZOH plant, with errors of at most one count added to both
    measured angles: the sequence of signs of the loop's impulse responses (measured on that simulation,
    one unit error at sample 1) moves theta_l at the last sample by the certificate's quantization bound, to
    1e-4 (the horizon's tail), and no sequence can move it further (the bound is the l1 norm, attained)."""
    from controllers.runtime import RuntimeController

    m, K, output = _two_inertia_design(0.7)
    T, q, steps = 1e-3, 1e-3, 1500  # the estimated-velocity loop decays at about 17 1/s: e^-25 at the end
    from scipy.linalg import expm

    E = expm(np.block([[m.A[:4, :4], m.B2[:4]], [np.zeros((1, 5))]]) * T)
    Phi, Gam = E[:4, :4], E[:4, 4]

    def theta_l(errors: np.ndarray) -> np.ndarray:
        """theta_l at every sample, reference 0 from rest, ``errors[k] = (e_d, e_l)`` added at sample k."""
        ctl = RuntimeController(K=K, state_names=_NAMES, sample_time=T, velocity="estimated")
        x, out = np.zeros(4), np.empty(len(errors))
        for k, (e_d, e_l) in enumerate(errors):
            out[k] = x[1]
            u = ctl.step(float(x[0] + e_d), float(x[1] + e_l), 0.0)
            x = Phi @ x + Gam * u
        return out

    impulse = {}
    for j in (0, 1):
        errors = np.zeros((steps + 1, 2))
        errors[1, j] = q
        impulse[j] = theta_l(errors)[1:] / q  # h[i]: theta_l i samples after the unit error (h[0] = 0)
    worst = np.zeros((steps + 1, 2))
    for j in (0, 1):  # e[k] = sign(h[N - k]) at samples 1..N moves theta_l(N) by sum |h|
        worst[1:, j] = q * np.sign(impulse[j][::-1])
    reached = theta_l(worst)[-1]
    bound = _certify_one(m, K, output, sample_time=T, region=PoleRegion.none()).vertices[0].quantization_bound
    l1 = q * sum(np.abs(h).sum() for h in impulse.values())
    assert reached == pytest.approx(l1, rel=1e-9)  # the loop is linear: the worst sequence adds up
    assert bound == pytest.approx(reached, rel=1e-8), (bound, reached)
    assert np.abs(impulse[0][-50:]).max() < 1e-9 * np.abs(impulse[0]).max()  # the horizon holds the response


# --- survivors of the complete mutation run of controllers/certificate.py (docs/maintainers/mutation.md) ---


def _second_order_servo(a: float, b: float):
    """``(servo model, K)``: ``theta' = u``, ``q' = r - theta``, ``u = a b q - (a + b) theta``, state ``[q, theta]``
    (theta is row 1, where :func:`step_response` reads theta_l): closed-loop poles ``-a`` and ``-b``, and from rest
    ``theta(t) = r (1 - (b e^{-at} - a e^{-bt}) / (b - a))``, ``u(t) = r a b (e^{-at} - e^{-bt}) / (b - a)``."""
    from controllers.augmentation import ServoModel

    A = np.array([[0.0, -1.0], [0.0, 0.0]])
    B1 = np.array([[0.0, 1.0], [0.0, 0.0]])  # w = [d, r]: r drives the integrator
    B2 = np.array([[0.0], [1.0]])
    return ServoModel(A=A, B1=B1, B2=B2), np.array([[a * b, -(a + b)]])


def _closed_form_figures(a: float, b: float, reference: float) -> tuple[float, float]:
    """``(settling, peak_torque)`` of :func:`_second_order_servo`: the 2 % settling time (theta rises monotonically,
    so the last exit is the one crossing) and the torque's peak at ``t* = ln(b / a) / (b - a)``."""
    from scipy.optimize import brentq

    def gap(t):
        return (b * math.exp(-a * t) - a * math.exp(-b * t)) / (b - a) - 0.02

    settling = brentq(gap, 0.0, 50.0 / a, xtol=1e-14)
    t_peak = math.log(b / a) / (b - a)
    return settling, abs(reference) * a * b * (math.exp(-a * t_peak) - math.exp(-b * t_peak)) / (b - a)


@pytest.mark.parametrize("a, b, horizon", [(0.5, 2.0, 16.0), (20.0, 40.0, 1.0)])
def test_step_response_of_real_poles_against_the_closed_form(a, b, horizon):
    """Poles ``-a``, ``-b``: the horizon is 8 / a (at least 1 s), the settling time the end of the grid step holding the
    closed form's crossing of the 2 % band, the peak torque the closed form's (the grid passes within dt of t*)."""
    m, K = _second_order_servo(a, b)
    dt = 1e-3
    settling, peak = _closed_form_figures(a, b, 0.1)
    res = step_response(m, K, reference=0.1, time_step=dt)
    assert res.horizon == pytest.approx(horizon, rel=1e-12)
    assert settling < res.settling_time <= settling + dt * (1 + 1e-9)
    assert res.peak_torque == pytest.approx(peak, rel=(a * dt) ** 2 + 1e-9)
    assert -0.1 < res.overshoot_pct <= 0.0  # theta rises monotonically: no overshoot, settled near r at the horizon
    # a step of -r is the mirror image: the same torque magnitude, settling and overshoot
    neg = step_response(m, K, reference=-0.1, time_step=dt)
    assert neg.peak_torque == pytest.approx(res.peak_torque, rel=1e-12)
    assert neg.settling_time == pytest.approx(res.settling_time, rel=1e-12)
    assert neg.overshoot_pct == pytest.approx(res.overshoot_pct, rel=1e-9, abs=1e-12)


def test_a_step_that_does_not_settle_within_the_120_s_cap_reports_the_end_of_the_horizon():
    """Slowest pole -0.01 1/s: 8 / 0.01 = 800 s is capped at 120 s; theta is still 30 % short of r there, so the last
    sample outside the band is the horizon's own (lsim on the same grid, to a hundredth of a step)."""
    m, K = _second_order_servo(0.01, 1.0)
    dt = 0.01
    res = step_response(m, K, reference=0.1, time_step=dt)
    assert res.horizon == 120.0
    settling, overshoot, peak = _lsim_settling(m, K, 0.1, res.horizon, dt)
    assert settling == pytest.approx(120.0 + dt, abs=1e-9)
    assert res.settling_time == pytest.approx(settling, abs=0.01 * dt)
    assert res.overshoot_pct == pytest.approx(overshoot, abs=1e-6)
    assert overshoot == pytest.approx(-100 * (math.exp(-1.2) - 0.01 * math.exp(-120.0)) / 0.99, rel=1e-9)  # closed form


@pytest.mark.parametrize("a", [-0.5, 0.0])
def test_an_unstable_or_marginal_loop_is_not_simulated(a):
    """A pole at +0.5 or at the origin: no step is simulated, every figure infinite and the horizon 0."""
    m, K = _second_order_servo(a, 2.0)
    assert step_response(m, K, reference=0.1, time_step=1e-3) == StepResponse(math.inf, math.inf, math.inf, 0.0)


def test_a_step_that_needs_more_than_the_sample_limit_is_not_simulated():
    """16 s at 4e-6 s is 4e6 samples, twice MAX_STEP_SAMPLES: refused; at 1e-5 s (1.6e6) simulated."""
    m, K = _second_order_servo(0.5, 2.0)
    assert step_response(m, K, reference=0.1, time_step=4e-6) == StepResponse(math.inf, math.inf, math.inf, 0.0)
    assert step_response(m, K, reference=0.1, time_step=16.0 / (0.8 * MAX_STEP_SAMPLES)).horizon == 16.0


def test_the_refusals_name_the_parameter():
    m, K, output = _two_inertia_design(0.5)
    args = dict(K=K, state_names=_NAMES, vertices=[m], grid=(), output=output, bound=1.0, region=PoleRegion.none(),
                sample_time=1e-3, torque_limit=1.0, reference=0.1, encoder_resolution=1e-3)
    with pytest.raises(SpecError) as bad:
        certify(bound_name="mu", **args)
    assert (bad.value.name, bad.value.value, bad.value.expected) == ("bound_name", "mu", "gamma or cost_bound")
    with pytest.raises(SpecError) as bad:
        certify(bound_name="cost_bound", **args)
    assert (bad.value.name, bad.value.value, bad.value.expected) == (
        "initial_covariance", None, "the LQ design's initial-state variances")


def test_the_certificate_carries_its_inputs_and_names_its_points():
    """The bound, limits, period and resolution it was given; the grid points named grid1, grid2, ... in order;
    its dictionary is its fields (the JSON the run folder stores)."""
    m, K, output = _two_inertia_design(0.5)
    m2, K2, _ = _two_inertia_design(0.7)
    cert = certify(K=K, state_names=_NAMES, vertices=[m], grid=[m, m2], output=output, bound_name="gamma",
                   bound=7.5, region=PoleRegion.none(), sample_time=1e-3, torque_limit=0.3, reference=0.1,
                   encoder_resolution=2e-3, torque_check=False)
    assert (cert.bound_name, cert.bound, cert.torque_limit, cert.sample_time, cert.encoder_resolution) == (
        "gamma", 7.5, 0.3, 1e-3, 2e-3)
    assert [p.name for p in cert.vertices] == ["vertex1"] and [p.name for p in cert.grid] == ["grid1", "grid2"]
    assert cert.grid[0].hinf_norm == pytest.approx(cert.vertices[0].hinf_norm, rel=1e-12)  # the same model
    assert cert.grid[1].min_damping < 0.7  # the other gain on the same plant: another loop
    d = cert.to_dict()
    assert set(d) == {"ok", "failures", "bound_name", "bound", "torque_limit", "sample_time", "encoder_resolution",
                      "vertices", "grid"}
    assert (d["ok"], d["failures"], d["bound_name"], d["bound"], d["torque_limit"], d["sample_time"],
            d["encoder_resolution"]) == (cert.ok, list(cert.failures), "gamma", 7.5, 0.3, 1e-3, 2e-3)
    assert [p["name"] for p in d["vertices"]] == ["vertex1"] and [p["name"] for p in d["grid"]] == ["grid1", "grid2"]
    v = d["vertices"][0]
    assert set(v) == {f.name for f in dataclasses.fields(cert.vertices[0])}
    assert v["step"]["horizon"] == cert.vertices[0].step.horizon and v["hinf_norm"] == cert.vertices[0].hinf_norm
    json.dumps(d)  # plain numbers, lists and dicts


def test_the_damping_of_slow_poles_is_their_own():
    """The least damped pair (0.2) placed at 0.8 rad/s, inside the unit circle of the s-plane: reported 0.2."""
    from controllers.augmentation import ServoModel

    m, _, output = _two_inertia_design(0.5)
    K = -sig.place_poles(m.A, m.B2, _pair(0.2, 0.8) + _pair(0.8, 60.0) + [-20.0]).gain_matrix[0]
    p = _certify_one(ServoModel(m.A, m.B1, m.B2), K, output, sample_time=1e-3, region=PoleRegion.none()).vertices[0]
    assert p.min_damping == pytest.approx(0.2, rel=1e-9)


def test_a_pole_at_the_origin_is_unstable_and_a_real_pole():
    """No integral gain leaves the integrator's pole at 0 exactly: refused as unstable; a loop with every pole at
    the origin (A = 0, K = 0) reports the damping of a real pole, 1."""
    from controllers.augmentation import ServoModel

    m, K, output = _two_inertia_design(0.5)
    K0 = K.copy()
    K0[4] = 0.0
    cert = _certify_one(m, K0, output, sample_time=1e-3, region=PoleRegion.none())
    assert cert.vertices[0].max_real_part == 0.0
    assert cert.failures == ("vertex1: unstable (largest real part of the poles 0 1/s)",)
    zero = ServoModel(np.zeros((5, 5)), m.B1, m.B2)
    p = _certify_one(zero, np.zeros(5), output, sample_time=1e-3, region=PoleRegion.none()).vertices[0]
    assert p.max_pole_magnitude == 0.0 and p.min_damping == 1.0


def test_the_hinf_norm_and_the_lq_cost_count_the_torque_in_the_output():
    """``z = C2 x + D2 u`` with a torque weight, in a row of its own and in one shared with theta_l (where the sign
    of ``D2 K`` against ``C2`` matters): the certificate's norm is the frequency sweep's of ``C2 + D2 K``, its LQ
    cost ``trace(Sigma0 P)`` of the Lyapunov equation with ``Q + K' R K`` (scipy)."""
    from scipy.linalg import solve_continuous_lyapunov

    from controllers.augmentation import PerformanceOutput

    m, K, _ = _two_inertia_design(0.5)
    C2 = np.eye(5)[[1, 4]]
    out = PerformanceOutput(C2=np.vstack([C2, np.zeros((1, 5)), np.eye(5)[[1]]]),
                            D2=np.array([[0.0], [0.0], [30.0], [30.0]]))
    A = m.A + m.B2 @ K[None, :]
    Cz = out.C2 + out.D2 @ K[None, :]
    p = _certify_one(m, K, out, sample_time=1e-3, region=PoleRegion.none()).vertices[0]
    sweep = _sweep(A, m.B1, Cz, w=np.concatenate([[0.0], np.logspace(-1, 3, 4000)]))
    assert sweep <= p.hinf_norm * (1 + 1e-6) and sweep >= p.hinf_norm * (1 - 1e-3)
    for other in (out.C2, out.C2 - out.D2 @ K[None, :]):  # without the torque, or with its sign flipped
        assert abs(_sweep(A, m.B1, other, w=np.concatenate([[0.0], np.logspace(-1, 3, 4000)])) - sweep) > 0.01 * sweep
    # the LQ cost is x' Q x + u' R u, Q = C2' C2, R = D2' D2: an output whose rows keep x and u apart (C2' D2 = 0)
    out = PerformanceOutput(C2=out.C2[:3], D2=out.D2[:3])
    Cz = out.C2 + out.D2 @ K[None, :]
    S = np.diag([1e-4, 1e-4, 1e-2, 1e-2, 1e-6])
    lq = certify(K=K, state_names=_NAMES, vertices=[m], grid=(), output=out, bound_name="cost_bound", bound=math.inf,
                 region=PoleRegion.none(), sample_time=1e-3, torque_limit=1.0, reference=0.1, encoder_resolution=1e-3,
                 initial_covariance=np.diag(S), torque_check=False).vertices[0]
    P = solve_continuous_lyapunov(A.T, -Cz.T @ Cz)
    assert lq.lq_cost == pytest.approx(float(np.trace(S @ P)), rel=1e-8)


def _hand_filtered_loop(m, K, T, tau):
    """:func:`_hand_sampled_loop` (estimated velocities) with the low-pass ``w_k = beta w_{k-1} + (1 - beta) v_k``,
    ``beta = exp(-T / tau)``, on the backward difference ``v_k``. State ``[x_k, theta_{k-1}, w_{k-1}, q_{k-1}, e_{k-1}]``."""
    from scipy.linalg import expm

    E = expm(np.block([[m.A[:4, :4], m.B2[:4]], [np.zeros((1, 5))]]) * T)
    Phi, Gam = E[:4, :4], E[:4, 4]
    beta = math.exp(-T / tau)
    n = 10
    e_k = np.zeros(n)
    e_k[1] = -1.0
    q_k = np.zeros(n)
    q_k[8], q_k[9] = 1.0, T / 2
    q_k += T / 2 * e_k
    w_k = np.zeros((2, n))
    for i in (0, 1):
        w_k[i, 6 + i] = beta
        w_k[i, i] += (1 - beta) / T
        w_k[i, 4 + i] -= (1 - beta) / T
    u_k = K[4] * q_k + K[2] * w_k[0] + K[3] * w_k[1]
    u_k[:2] += K[:2]
    M = np.zeros((n, n))
    M[:4, :4] = Phi
    M[:4] += np.outer(Gam, u_k)
    M[4, 0] = M[5, 1] = 1.0
    M[6:8] = w_k
    M[8], M[9] = q_k, e_k
    return M


def test_the_velocity_filter_and_the_friction_free_loop_are_the_runtime_loop():
    """With a 3 ms low-pass on the estimated velocities the estimated radius is the hand-built filtered loop's (and
    differs from the unfiltered one); the friction-free radius of a vertex given itself as the friction-free model is
    its own estimated radius."""
    m, K, output = _two_inertia_design(0.5)
    T, tau = 5e-3, 3e-3
    cert = certify(K=K, state_names=_NAMES, vertices=[m], grid=(), output=output, bound_name="gamma", bound=math.inf,
                   region=PoleRegion.none(), sample_time=T, torque_limit=1.0, reference=0.1, encoder_resolution=1e-3,
                   velocity_filter_time_constant=tau, friction_free=[m], torque_check=False)
    p = cert.vertices[0]
    filtered = float(np.abs(np.linalg.eigvals(_hand_filtered_loop(m, K, T, tau))).max())
    plain = float(np.abs(np.linalg.eigvals(_hand_sampled_loop(m, K, T, estimated=True))).max())
    assert abs(filtered - plain) > 1e-3
    assert p.sampled_spectral_radius_estimated == pytest.approx(filtered, rel=1e-9)
    assert p.friction_free_spectral_radius == pytest.approx(filtered, rel=1e-9)


def test_the_step_is_resolved_to_a_tenth_of_the_fastest_pole_s_time_constant():
    """At T = 5 ms the fastest pole (60 rad/s) sets the step's grid, 0.1 / 60 s: the reported settling time lies
    within that of the true one (lsim at 1e-5 s); T's own grid would be 3 ms late."""
    m, K, output = _two_inertia_design(0.5)
    p = _certify_one(m, K, output, sample_time=5e-3, region=PoleRegion.none()).vertices[0]
    fine, _, _ = _lsim_settling(m, K[None, :], 0.1, 0.5, 1e-5)  # settled by 0.26 s
    assert fine < p.step.settling_time <= fine + 0.1 / 60.0 + 1e-5


@pytest.mark.parametrize("T, unstable", [(0.02, ("estimated",)), (0.025, ("exact", "estimated"))])
def test_a_sampled_loop_that_diverges_is_named_and_its_step_not_simulated(T, unstable):
    """The continuous loop is stable; at T = 20 ms the estimated-velocity loop's radius is 1.12 (exact 0.96), at 25 ms
    both are above 1 (1.24, 1.22): each unstable source is named, nothing else fails, and no step is simulated."""
    m, K, output = _two_inertia_design(0.5)
    radius = {"exact": float(np.abs(np.linalg.eigvals(_hand_sampled_loop(m, K, T, estimated=False))).max()),
              "estimated": float(np.abs(np.linalg.eigvals(_hand_sampled_loop(m, K, T, estimated=True))).max())}
    assert all((1.0 < radius[s] < 2.0) == (s in unstable) for s in radius), radius
    cert = _certify_one(m, K, output, sample_time=T, region=PoleRegion.none())
    assert [f.split(" unstable")[0] for f in cert.failures] == [
        f"vertex1: sampled loop with {s} velocities" for s in unstable]
    assert cert.vertices[0].step == StepResponse(math.inf, math.inf, math.inf, 0.0)


def test_a_step_too_long_for_the_sample_limit_is_named():
    """Poles at 3000 and 2000 rad/s and a slow one at -0.1 1/s: 80 s on a grid of 0.1 / 3000 s is 2.4e6 samples."""
    m, _, output = _two_inertia_design(0.5)
    K = -sig.place_poles(m.A, m.B2, _pair(0.7, 3000.0) + _pair(0.7, 2000.0) + [-0.1]).gain_matrix[0]
    cert = _certify_one(m, K, output, sample_time=1e-4, region=PoleRegion.none())
    assert cert.failures == (f"vertex1: unsaturated step not simulated: its fastest pole 3000 rad/s needs more than "
                             f"{MAX_STEP_SAMPLES} samples (bound the poles: the region's max_pole_magnitude_per_sample)",)


def test_each_bound_holds_at_equality_and_names_what_exceeds_it():
    """A norm, a cost or a peak torque equal to its bound passes; the norm above its bound is named with both."""
    m, K, output = _two_inertia_design(0.5)
    p = _certify_one(m, K, output, sample_time=1e-3, region=PoleRegion.none()).vertices[0]
    args = dict(K=K, state_names=_NAMES, vertices=[m], grid=(), output=output, region=PoleRegion.none(),
                sample_time=1e-3, reference=0.1, encoder_resolution=1e-3)
    assert certify(bound_name="gamma", bound=p.hinf_norm, torque_limit=p.step.peak_torque, **args).ok
    cost = certify(bound_name="cost_bound", bound=math.inf, torque_limit=1.0, initial_covariance=[1.0] * 5,
                   **args).vertices[0].lq_cost
    assert certify(bound_name="cost_bound", bound=cost, torque_limit=1.0, initial_covariance=[1.0] * 5, **args).ok
    low = certify(bound_name="gamma", bound=0.5 * p.hinf_norm, torque_limit=1.0, **args)
    assert low.failures == (f"vertex1: H-infinity norm {p.hinf_norm:.6g} above the certified gamma "
                            f"{0.5 * p.hinf_norm:.6g}",)


def test_poles_on_the_decay_and_disc_margins_pass():
    """Slowest real part -20 1/s and fastest |s| = 60 rad/s exactly (to rounding): a decay margin of 20 1/s and a
    disc of 60 rad/s hold them (rounding is forgiven, as for the damping cone)."""
    m, K, output = _two_inertia_design(0.5)
    T = 1e-3
    edge = _certify_one(m, K, output, sample_time=T,
                        region=PoleRegion(min_decay_rate=20.0, max_pole_magnitude_per_sample=60.0 * T))
    assert edge.ok, edge.failures
