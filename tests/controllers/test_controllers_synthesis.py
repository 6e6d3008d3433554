"""LMI synthesis against Riccati references, and the tightness of the certified gamma.

References: the optimal state-feedback H-infinity gamma by bisection on the
Riccati equation (Doyle, Glover, Khargonekar, Francis 1989), computed by
``controllers.riccati`` with scipy's ordered Schur form, and the LQR of
``scipy.linalg.solve_continuous_are``.
"""

from __future__ import annotations

import numpy as np
import pytest

from controllers.augmentation import DesignModel, performance_output, servo_model, servo_state_names
from controllers.errors import DesignError
from controllers.hinf import hinf_margin, synthesize_hinf
from controllers.lmi import Affine, Decision, block, max_equilibrated_eigenvalue, sym, trace
from controllers.lti import hinf_norm
from controllers.riccati import hinf_riccati, lqr, optimal_hinf_gamma
from controllers.robust_lq import synthesize_robust_lq
from controllers.runtime import FRICTION_NAMES, RIGID_NAMES
from controllers.spec import DesignSpec, PoleRegion
from support.paper_problem import scalar, vertices

SPEC = DesignSpec()
T = scalar("sample_time")


def _servo(friction: bool):
    """The paper's vertices (tests/support/paper_problem.npz), servo-augmented, and their state names."""
    names = servo_state_names(RIGID_NAMES + FRICTION_NAMES if friction else RIGID_NAMES)
    return names, [servo_model(m) for m in vertices("hinf" if friction else "robust_lq")]


NAMES4, VERTICES4 = _servo(False)
NAMES6, VERTICES6 = _servo(True)


def _output(spec):
    return performance_output(W_x=spec.W_x, W_e=spec.W_e, W_u=spec.W_u)


def test_affine_expressions_evaluate_like_numpy():
    rng = np.random.default_rng(0)
    dec = Decision(X=("sym", 3), Y=("full", 1, 3), g=("scalar",))
    A, B = rng.normal(size=(3, 3)), rng.normal(size=(3, 1))
    expr = block([[sym(A @ dec["X"] + B @ dec["Y"]) * 2.0, dec["Y"].T], [dec["Y"], dec["g"] * -1.0]])
    v = rng.normal(size=dec.size)
    X, Y, g = dec.value("X", v), dec.value("Y", v), dec.value("g", v)
    assert np.allclose(X, X.T)
    M = A @ X + B @ Y
    want = np.block([[M + M.T, Y.T], [Y, -g]])
    np.testing.assert_allclose(expr.value(v), want, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(trace(dec["X"]).value(v), [[np.trace(X)]], rtol=1e-13)
    assert isinstance(A @ dec["X"], Affine)


def test_equilibrated_eigenvalue_keeps_the_sign_of_badly_scaled_matrices():
    D = np.diag([1e-4, 1.0, 1e6])
    negative = D @ np.array([[-2.0, 1.0, 0.0], [1.0, -2.0, 1.0], [0.0, 1.0, -2.0]]) @ D
    indefinite = D @ np.array([[-1.0, 2.0, 0.0], [2.0, -1.0, 0.0], [0.0, 0.0, -1.0]]) @ D
    assert max_equilibrated_eigenvalue(negative) < 0
    assert max_equilibrated_eigenvalue(indefinite) > 0


@pytest.mark.parametrize("vertex", [0, 3])
@pytest.mark.parametrize("weights", [(1.0, 1.0), (4.0, 1.0), (0.5, 2.0)])
def test_single_vertex_lmi_gamma_is_the_riccati_optimum(vertex, weights):
    W_e, W_u = weights
    out = performance_output(W_x=(0.1, 0.1, 0.01, 0.01), W_e=W_e, W_u=W_u)
    m = VERTICES4[vertex]
    ref = optimal_hinf_gamma(m.A, m.B1, m.B2, out.C2[:-1], out.D2.T @ out.D2, rtol=1e-9)
    sol = synthesize_hinf(vertices=[m], output=out, state_names=NAMES4, region=PoleRegion.none(),
                          sample_time=T, margin=SPEC.lmi_margin, tolerance=SPEC.solver_tolerance)
    assert sol.report.status == "optimal" and sol.residual < 0
    assert sol.gamma == pytest.approx(ref.gamma, rel=1e-3)
    assert sol.gamma >= ref.lower * (1 - 1e-6)  # the LMI never beats the true optimum


def test_riccati_test_brackets_the_optimum():
    out = _output(SPEC.hinf_backlash)
    m = VERTICES4[0]
    R = out.D2.T @ out.D2
    ref = optimal_hinf_gamma(m.A, m.B1, m.B2, out.C2[:-1], R, rtol=1e-9)
    assert hinf_riccati(m.A, m.B1, m.B2, out.C2[:-1], R, ref.gamma * 1.001) is not None
    assert hinf_riccati(m.A, m.B1, m.B2, out.C2[:-1], R, ref.gamma * 0.999) is None


@pytest.mark.parametrize("vertex", [0, 1, 2, 3])
def test_single_vertex_lq_lmi_is_the_lqr(vertex):
    out = _output(SPEC.robust_lq)
    m = VERTICES4[vertex]
    ref = lqr(m.A, m.B2, out.C2.T @ out.C2, out.D2.T @ out.D2)
    sol = synthesize_robust_lq(vertices=[m], output=out, initial_covariance=[1.0] * 5, state_names=NAMES4,
                               region=PoleRegion.none(), sample_time=T, margin=SPEC.lmi_margin,
                               tolerance=SPEC.solver_tolerance)
    # Sigma0 = I: E[x0' P x0] = trace(P)
    assert sol.cost_bound == pytest.approx(np.trace(ref.P), rel=1e-4)
    assert sol.cost_bound >= np.trace(ref.P) * (1 - 1e-9)
    np.testing.assert_allclose(sol.K, ref.K, rtol=1e-2)


def test_gamma_is_tight_on_the_polytope_with_the_pole_region():
    spec = SPEC.hinf_backlash
    kw = dict(vertices=VERTICES4, output=_output(spec), region=spec.region, sample_time=T)
    sol = synthesize_hinf(**kw, state_names=NAMES4, margin=SPEC.lmi_margin, tolerance=SPEC.solver_tolerance)
    below = hinf_margin(**kw, gamma=sol.gamma * (1 - 1e-3), around=sol, tolerance=1e-6)
    above = hinf_margin(**kw, gamma=sol.gamma * (1 + 1e-3), around=sol, tolerance=1e-6)
    assert below < 0 < above


def test_gamma_is_tight_on_one_vertex():
    out = _output(SPEC.hinf_backlash)
    kw = dict(vertices=VERTICES4[:1], output=out, region=PoleRegion.none(), sample_time=T)
    sol = synthesize_hinf(**kw, state_names=NAMES4, margin=SPEC.lmi_margin, tolerance=SPEC.solver_tolerance)
    assert hinf_margin(**kw, gamma=sol.gamma * (1 - 1e-3), around=sol, tolerance=1e-6) < 0
    assert hinf_margin(**kw, gamma=sol.gamma * (1 + 1e-3), around=sol, tolerance=1e-6) > 0


def test_the_pole_region_costs_little_gamma_and_bounds_the_poles():
    spec = SPEC.hinf_backlash
    out = _output(spec)
    kw = dict(vertices=VERTICES4, output=out, state_names=NAMES4, sample_time=T,
              margin=SPEC.lmi_margin, tolerance=SPEC.solver_tolerance)
    bounded = synthesize_hinf(**kw, region=spec.region)
    radius = spec.region.radius(T)
    for m in VERTICES4:
        ev = np.linalg.eigvals(m.A + m.B2 @ bounded.K)
        assert np.abs(ev).max() <= radius and ev.real.max() <= -spec.region.min_decay_rate
    # without the region the optimum is a high-gain limit; Clarabel solves it on the scaled
    # LMIs (measured: gamma 6.3741 against 6.3803 with the region, fastest pole 1.1e7 1/s)
    free = synthesize_hinf(**kw, region=PoleRegion.none())
    assert free.gamma <= bounded.gamma <= free.gamma * 1.01
    fastest = max(np.abs(np.linalg.eigvals(m.A + m.B2 @ free.K)).max() for m in VERTICES4)
    assert fastest > 10 * radius  # without the region the optimum is a high-gain limit


def test_the_structured_law_feeds_back_no_bristle_state_and_keeps_its_bound():
    spec = SPEC.hinf
    out = _output(spec)
    kw = dict(vertices=VERTICES6, output=out, state_names=NAMES6, region=spec.region, sample_time=T,
              margin=SPEC.lmi_margin, tolerance=SPEC.solver_tolerance)
    fed = tuple(n not in ("z_d", "z_l") for n in NAMES6)
    full = synthesize_hinf(**kw)
    structured = synthesize_hinf(**kw, fed_back=fed, backoff=0.01)
    z, m = [4, 5], [0, 1, 2, 3, 6]
    assert NAMES6[4:6] == ("z_d", "z_l")
    assert np.all(structured.K[0, z] == 0.0) and np.all(structured.K[0, m] != 0.0)  # exact zeros
    assert np.all(structured.X[np.ix_(z, m)] == 0.0)  # X = blkdiag(X_m, X_z)
    np.testing.assert_allclose(structured.K, structured.Y @ np.linalg.inv(structured.X), rtol=1e-9, atol=1e-12)
    assert structured.residual < 0 and structured.fed_back == fed
    assert structured.gamma >= full.gamma * (1 - 1e-6)  # a restriction of X never beats the full optimum
    for v in VERTICES6:  # the backed-off bound holds at every vertex, by the Hamiltonian test
        A_cl = v.A + v.B2 @ structured.K
        assert np.linalg.eigvals(A_cl).real.max() <= -spec.region.min_decay_rate
        assert hinf_norm(A_cl, v.B1, out.C2 + out.D2 @ structured.K) <= structured.gamma


def test_an_infeasible_region_is_a_clear_design_error():
    spec = SPEC.hinf_backlash
    region = PoleRegion(min_decay_rate=100.0, max_pole_magnitude_per_sample=0.05)  # Re s <= -100, |s| <= 50
    with pytest.raises(DesignError, match=r"design 'hinf_backlash'.*(infeasible|optimal|numerically)"):
        synthesize_hinf(vertices=VERTICES4, output=_output(spec), state_names=NAMES4, region=region,
                        sample_time=T, margin=SPEC.lmi_margin, tolerance=SPEC.solver_tolerance,
                        design="hinf_backlash")
