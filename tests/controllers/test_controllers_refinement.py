"""Vertex-dependent Lyapunov synthesis, refinement on the true worst case, and the certified bound.

Independent oracles: the H-infinity norm by a dense frequency sweep (numpy) and by
python-control's singular-value response against the Hamiltonian test of :func:`controllers.lti.hinf_norm`;
the gradients of the norm and of the LQ cost against central differences.
Cost: about 15 s, the module fixtures (five designs on the paper's scenario, two refined with
their partitioned certificate), shared by every test here.
"""

from __future__ import annotations

import dataclasses

import control
import numpy as np
import pytest

from controllers.errors import SpecError
from controllers.lti import hinf_norm
from controllers.refinement import hinf_value_and_gradient, lq_value_and_gradient, region_margins
from controllers.spec import DesignSpec, HinfSpec, LQSpec, PoleRegion
from controllers.vertex_lmi import sub_box
from support.paper_problem import dense_servo_models, paper_design

pytestmark = pytest.mark.xdist_group("controllers_refinement")


def _with(spec: DesignSpec, **options) -> DesignSpec:
    """``spec`` with ``options`` on ``hinf_backlash`` and ``robust_lq``, the design-model torque check off."""
    return dataclasses.replace(spec, torque_margin=0.0, linear_torque_check=False, **{
        n: dataclasses.replace(getattr(spec, n), **options) for n in ("hinf_backlash", "robust_lq")})


@pytest.fixture(scope="module")
def refined():
    spec = _with(DesignSpec(), lyapunov="vertex", refine=True)
    return {n: paper_design(n, spec=spec, loop=False) for n in ("hinf_backlash", "robust_lq")}


@pytest.fixture(scope="module")
def common():
    """The paper's designs (tests/support/paper_problem.npz), by ``controllers`` alone."""
    return {n: paper_design(n, loop=False) for n in ("hinf", "hinf_backlash", "robust_lq")}


def _points(d):
    return [*d.vertices, *dense_servo_models(d.name)]


def test_common_lyapunov_reproduces_the_papers_synthesis(common):
    assert common["hinf"].spec.lyapunov == "common" and not common["hinf"].spec.refine
    assert common["hinf"].gamma == pytest.approx(6.0325, abs=5e-5)
    assert common["hinf_backlash"].gamma == pytest.approx(6.3803, abs=5e-5)
    assert common["robust_lq"].cost_bound == pytest.approx(4.8260, abs=5e-4)
    for d in common.values():  # the record states the LMI's conservatism on its own gain
        r = d.synthesis_record
        assert r.bound == d.bound and r.lmi_bound == d.bound and r.worst <= r.bound
        assert r.points == len(d.vertices) + 121


def test_refined_hinf_bound_is_certified_within_1_10_of_the_true_worst_case(refined, common):
    d = refined["hinf_backlash"]
    r = d.synthesis_record
    assert r.refinement_accepted and r.lyapunov == "vertex"
    assert 1.0 <= r.tightness <= 1.10, r.to_dict()
    assert r.worst <= r.lmi_worst  # never worse than its LMI start
    assert r.lmi_bound < common["hinf_backlash"].gamma  # the vertex-dependent LMI beats the common X
    # every grid point: the Hamiltonian norm below the certified bound, the region kept
    K = d.K[None]
    pts = _points(d)
    norms = [hinf_norm(m.A + m.B2 @ K, m.B1, d.output.C2 + d.output.D2 @ K) for m in pts]
    assert max(norms) == pytest.approx(r.worst, rel=1e-9) and max(norms) <= d.gamma
    radius = d.spec.region.radius(d.sample_time)
    assert all(region_margins(m.A + m.B2 @ K, d.spec.region, radius, 1.0, inset=0.0).min() >= 0 for m in pts)
    assert d.certificate.ok


def test_the_worst_norm_agrees_with_a_frequency_sweep_and_python_control(refined):
    d = refined["hinf_backlash"]
    K = d.K[None]
    pts = _points(d)
    worst = max(pts, key=lambda m: hinf_norm(m.A + m.B2 @ K, m.B1, d.output.C2 + d.output.D2 @ K))
    A, B, C = worst.A + worst.B2 @ K, worst.B1, d.output.C2 + d.output.D2 @ K
    value = hinf_norm(A, B, C)
    w = np.logspace(-3, 4, 4000)
    sweep = max(np.linalg.svd(C @ np.linalg.solve(1j * x * np.eye(len(A)) - A, B), compute_uv=False)[0] for x in w)
    assert sweep <= value * (1 + 1e-6) and sweep >= 0.995 * value
    # python-control's own frequency response (its norm() breaks on a non-square D in 0.10.2), at the
    # sweep's frequencies and densely around the sweep's peak
    sys = control.ss(A, B, C, np.zeros((C.shape[0], B.shape[1])))
    peak = w[np.argmax([np.linalg.svd(C @ np.linalg.solve(1j * x * np.eye(len(A)) - A, B), compute_uv=False)[0]
                        for x in w])]
    sv = control.singular_values_response(sys, np.linspace(0.9 * peak, 1.1 * peak, 4001)).magnitude
    assert sv.max() == pytest.approx(value, rel=1e-5)


def test_refined_lq_cost_never_rises_and_its_bound_holds(refined, common):
    r = refined["robust_lq"].synthesis_record
    assert r.objective == "lq_cost" and r.worst <= r.lmi_worst
    assert r.worst <= r.bound <= 1.01 * r.worst
    assert r.bound < common["robust_lq"].cost_bound


def test_gradients_equal_central_differences(common):
    for d, lq in ((common["hinf_backlash"], False), (common["robust_lq"], True)):
        m, K = d.vertices[0], d.K[None].copy()
        cov = np.diag(d.spec.initial_covariance) if lq else None
        f = (lambda K: lq_value_and_gradient(m, d.output, K, cov)) if lq else \
            (lambda K: hinf_value_and_gradient(m, d.output, K))
        value, grad = f(K)
        for j in range(K.shape[1]):
            h = 1e-6 * max(1.0, abs(K[0, j]))
            E = np.zeros_like(K)
            E[0, j] = h
            fd = (f(K + E)[0] - f(K - E)[0]) / (2 * h)
            assert grad[0, j] == pytest.approx(fd, rel=2e-3, abs=1e-6 * abs(value))


def test_sub_box_interpolates_the_vertices(common):
    V = common["hinf_backlash"].vertices
    whole = sub_box(V, (0.0, 0.0), (1.0, 1.0))
    for a, b in zip(whole, V):
        np.testing.assert_allclose(a.A, b.A, rtol=1e-14)
    centre = sub_box(V, (0.5, 0.5), (0.5, 0.5))[0]
    np.testing.assert_allclose(centre.A, np.mean([m.A for m in V], axis=0), rtol=1e-12)


@pytest.mark.parametrize("field, value", [("lyapunov", "diagonal"), ("refine", "yes"), ("objective_loop", "discrete")])
def test_synthesis_options_are_checked(field, value):
    for cls in (HinfSpec, LQSpec):
        with pytest.raises(SpecError, match=field):
            cls(**{field: value})
    with pytest.raises(SpecError, match="min_damping"):
        HinfSpec(lyapunov="vertex", region=PoleRegion(min_damping=0.3))


@pytest.mark.parametrize("value", [0, -1, 2.0, True])
def test_partition_boxes_is_checked(value):
    with pytest.raises(SpecError, match="partition_boxes"):
        DesignSpec(partition_boxes=value)


def test_the_whole_box_alone_certifies_the_same_refined_gain_more_loosely(refined):
    """``partition_boxes = 1`` (the comparison's front points): the same gain, one analysis, a bound no tighter."""
    partitioned = refined["hinf_backlash"]
    spec = dataclasses.replace(_with(DesignSpec(), lyapunov="vertex", refine=True), partition_boxes=1)
    whole = paper_design("hinf_backlash", spec=spec, loop=False)
    assert DesignSpec().partition_boxes == 13
    assert partitioned.synthesis_record.boxes > 1 and whole.synthesis_record.boxes == 1
    np.testing.assert_array_equal(whole.K, partitioned.K)  # the refinement does not depend on the partition
    assert whole.gamma >= partitioned.gamma * (1 - 1e-9) and whole.gamma >= whole.synthesis_record.worst
    assert whole.certificate.ok


def test_cross_objective_table_scores_each_gain_on_each_objective(common):
    from controllers.cross_objective import cross_objectives, embed_gain

    names = ("hinf", "hinf_backlash", "robust_lq")
    table = cross_objectives({n: common[n] for n in names}, {n: dense_servo_models(n) for n in names})
    for n in names:  # the diagonal is each design's own true worst case
        assert table.values[n][n] == pytest.approx(common[n].synthesis_record.objective_worst, rel=1e-12)
        best = min(v for v in table.values[n].values() if v is not None)
        assert table.own_gap(n) == pytest.approx(table.values[n][n] / best - 1.0, rel=1e-12)
        assert table.to_dict()["own_is_best"][n] == (table.best(n) == n)
    # robust_lq's gain on hinf_backlash's objective, by hand: the same states, the loop sampled at the
    # control period (python-control's zero-order hold), the discrete-time norm on every point
    from controllers.sampled_norm import discrete_hinf_norm
    d, K = common["hinf_backlash"], common["robust_lq"].K[None]
    assert d.spec.objective_loop == "sampled"
    want = 0.0
    for m in _points(d):
        held = control.c2d(control.ss(m.A, np.hstack([m.B2, m.B1]), np.eye(len(m.A)), 0), d.sample_time, "zoh")
        Phi, G2, G1 = held.A, held.B[:, :1], held.B[:, 1:]
        C = d.output.C2 + d.output.D2 @ K
        want = max(want, discrete_hinf_norm(Phi + G2 @ K, G1, C, np.zeros((C.shape[0], 1))))
    assert table.values["hinf_backlash"]["robust_lq"] == pytest.approx(want, rel=1e-9)
    # the paper's hinf feeds back the bristle estimates: not scorable on the four-state models
    assert table.values["robust_lq"]["hinf"] is None
    six = embed_gain([1.0, 2.0, 3.0], ("theta_d", "omega_d", "int_e"), ("theta_d", "omega_d", "z_d", "int_e"))
    np.testing.assert_array_equal(six, [[1.0, 2.0, 0.0, 3.0]])



def test_a_sub_box_never_certifies_more_than_its_parent(monkeypatch):
    """A sub-box solved less accurately than its parent keeps the parent's bound (it holds on the sub-box).

    The analyses are stubbed by the box they are given: the whole box certifies 2.0, its lower-left
    quarter comes out at 3.0 (as a retry with a wider margin can), the other quarters at 1.0.
    """
    import types

    import controllers.vertex_lmi as vl

    monkeypatch.setattr(vl, "sub_box", lambda vertices, lo, hi: (tuple(lo), tuple(hi)))
    monkeypatch.setattr(vl, "Problem", types.SimpleNamespace(scaled=lambda vertices, **_: vertices))

    def analyse(box, K, **_):
        lo, hi = box
        bound = 2.0 if hi == (1.0, 1.0) and lo == (0.0, 0.0) else (3.0 if lo == (0.0, 0.0) else 1.0)
        return types.SimpleNamespace(bound=bound, residual=-1e-8)

    monkeypatch.setattr(vl, "analyse", analyse)
    bound, _, boxes = vl.box_analysis([], np.zeros((1, 2)), goal=1.5, max_boxes=5, margin=1e-6, tolerance=1e-7)
    assert boxes == 5 and bound == 2.0  # not 3.0: the parent's certificate covers its quarter


def test_a_refinement_asked_again_is_handed_back_and_a_changed_input_is_solved(monkeypatch):
    """The memo (controllers.refinement): the same inputs, the same result once computed; any change, a new solve."""
    import controllers.refinement as rf

    solved = []

    def fake(**args):  # the refinement itself: counts its calls, returns a result built from K0
        solved.append(args["K0"].copy())
        K = 2.0 * args["K0"]
        return rf.Refinement(K_start=args["K0"].copy(), K=K, start_worst=2.0, worst=1.0, worst_point=0,
                             accepted=True, rounds=1, iterations=3)

    monkeypatch.setattr(rf, "_refine", fake)
    monkeypatch.setattr(rf, "_MEMO", type(rf._MEMO)())
    kw = dict(points=[np.eye(2)], n_vertices=1, output=None, scaling=None, region=PoleRegion(), sample_time=1e-3)
    first = rf.refine(K0=np.array([[1.0, 2.0]]), **kw)
    again = rf.refine(K0=np.array([[1.0, 2.0]]), **kw)
    assert again is first and len(solved) == 1 and first.seconds >= 0.0
    assert not first.K.flags.writeable  # a caller cannot change what the memo hands to the next one
    other = rf.refine(K0=np.array([[1.0, 2.0 + 1e-15]]), **kw)
    changed_loop = rf.refine(K0=np.array([[1.0, 2.0]]), loop="continuous", **kw)
    assert len(solved) == 3 and other is not first and changed_loop is not first
    np.testing.assert_array_equal(other.K, 2.0 * np.array([[1.0, 2.0 + 1e-15]]))


@pytest.mark.parametrize("failures, expected", [
    (0, [(1.0, 1.0)]),
    (1, [(1.0, 1.0), (1.0, 10.0)]),
    (2, [(1.0, 1.0), (1.0, 10.0), (100.0, 10.0)]),
])
def test_the_analysis_loosens_the_tolerance_before_it_widens_the_margin(monkeypatch, failures, expected):
    """The retry ladder (ANALYSIS_ATTEMPTS): the solver's tolerance alone first, the margin only if that fails.

    The wider margin raises the bound (4.74 against 4.16 on a sub-box of the matched hinf_backlash), so a
    ladder that widened it first would certify looser bounds than it needs to. The solves are stubbed:
    the first ``failures`` attempts fail, the next succeeds; the (margin, tolerance) of each are recorded.
    """
    import types

    import controllers.vertex_lmi as vl
    from controllers.errors import DesignError

    asked = []

    def solve(problem, dec, *, margin, tolerance, **_):
        asked.append((margin / 1e-3, tolerance / 1e-8))
        if len(asked) <= failures:
            raise DesignError("hinf", "optimal_inaccurate")
        return "point"

    problem = types.SimpleNamespace(scaled_gain=lambda K: K, _decision=lambda kind: _Decision(), regions=(),
                                    _P=lambda dec, v: None, physical_bound=lambda b: b)
    monkeypatch.setattr(vl, "_solve", solve)
    monkeypatch.setattr(vl, "_checked", lambda *a, **k: -1e-9)
    bound = vl.analyse(problem, np.zeros((1, 3)), margin=1e-3, tolerance=1e-8).bound
    assert [(round(m, 9), round(t, 9)) for m, t in asked] == expected and bound == pytest.approx(4.0 * (1 + 1e-6))


@pytest.mark.parametrize("centre_holds, expected", [
    (True, [(1.0, 1.0, None), (1.0, 1.0, 4.0 * (1 + 1e-3))]),
    (False, [(1.0, 1.0, None), (1.0, 1.0, 4.0 * (1 + 1e-3)), (1.0, 10.0, None)]),
])
def test_an_optimum_on_an_lmis_boundary_is_backed_off_before_any_retry(monkeypatch, centre_holds, expected):
    """The first solve reaches bound 4 but fails the re-evaluation: the LMIs are solved again with the bound
    held ANALYSIS_BACKOFF above 4 and no objective, and that bound is the certified one; only if that point
    fails too does the retry ladder start (its looser tolerance first)."""
    import types

    import controllers.vertex_lmi as vl
    from controllers.errors import DesignError

    assert vl.ANALYSIS_BACKOFF == 1e-3
    asked = []

    def solve(problem, dec, *, margin, tolerance, fixed_bound=None, **_):
        asked.append((margin / 1e-3, tolerance / 1e-8, fixed_bound))
        return "point"

    def checked(problem, K_hat, P, slacks, b, **_):
        if len(asked) == 1 or (len(asked) == 2 and not centre_holds):
            raise DesignError("hinf", "a dilated LMI is not negative definite at the solution")
        return -1e-9

    problem = types.SimpleNamespace(scaled_gain=lambda K: K, _decision=lambda kind: _Decision(), regions=(),
                                    _P=lambda dec, v: None, physical_bound=lambda b: b)
    monkeypatch.setattr(vl, "_solve", solve)
    monkeypatch.setattr(vl, "_checked", checked)
    bound = vl.analyse(problem, np.zeros((1, 3)), margin=1e-3, tolerance=1e-8).bound
    assert [(round(m, 9), round(t, 9), f) for m, t, f in asked] == expected
    assert bound == pytest.approx(4.0 * (1 + 1e-3) if centre_holds else 4.0 * (1 + 1e-6), rel=1e-12)


class _Decision:
    """The decision variables of a stubbed analysis: any name, the bound 4."""

    def __getitem__(self, name):
        return name

    @staticmethod
    def value(name, v):
        return np.array([[4.0]])
