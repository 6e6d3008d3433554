"""The three named designs of the paper scenario through the design pass: certified, stable, within the torque limit."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from controllers.augmentation import DesignModel, servo_model
from controllers.certificate import sampled_loop
from controllers.design import runtime_controller_from_dict
from controllers.registry import default_names
from controllers.lti import spectral_radius
from controllers.spec import DesignSpec, LQSpec
from twin.design.designs import controllers_json, design_all, design_one
from twin.design.problem import grid_cases
from twin.errors import ParameterError
from twin.reduced.model import design_model
from twin.scenario import Scenario

# its module-scoped fixtures are built once: the whole file runs on one xdist worker (pyproject.toml)
pytestmark = pytest.mark.xdist_group("design_designs")

SCENARIO = Scenario()


@pytest.fixture(scope="module")
def timed():
    """The designs, and what ``on_design`` was told: each design's own time (the progress lines)."""
    import time

    calls = []
    start = time.perf_counter()
    designs = design_all(SCENARIO, on_design=lambda name, d, seconds: calls.append((name, d, seconds)))
    return designs, calls, time.perf_counter() - start


@pytest.fixture(scope="module")
def designs(timed):
    return timed[0]


def test_each_design_is_reported_with_its_own_time(timed):
    designs, calls, total = timed
    assert [(name, d) for name, d, _ in calls] == list(designs.items())
    seconds = [s for _, _, s in calls]
    assert all(s > 0 for s in seconds) and sum(seconds) <= total  # each its own, not the sum so far
    assert max(seconds) < sum(seconds)  # no one design is charged with all three


def test_all_three_are_certified_with_an_optimal_solve(designs):
    assert tuple(designs) == default_names()
    for name, d in designs.items():
        assert d.name == name and d.certificate.ok, d.certificate.failures
        assert d.solver.status == "optimal" and d.lmi_residual < 0
        assert len(d.K) == len(d.state_names) and d.state_names[-1] == "int_e"
        assert len(d.certificate.vertices) == 4
        assert [p.name for p in d.certificate.grid] == [c.name for c in grid_cases(SCENARIO)]
    assert len(designs["hinf"].state_names) == 7 and designs["hinf"].bristle_poles is not None
    assert len(designs["robust_lq"].state_names) == 5 and designs["robust_lq"].gamma is None


def test_stable_continuous_and_sampled_at_vertices_grid_and_random_points(designs):
    rng = np.random.default_rng(7)
    (dmin, dmax), (lmin, lmax) = SCENARIO.box.J_d_star, SCENARIO.box.J_l
    random_points = [(rng.uniform(dmin, dmax), rng.uniform(lmin, lmax)) for _ in range(6)]
    for name, d in designs.items():
        limit = d.spec.region.radius(d.sample_time)
        for p in d.certificate.points:
            assert p.max_real_part <= -d.spec.region.min_decay_rate
            assert p.max_pole_magnitude <= limit
            assert p.sampled_spectral_radius < 1 and p.sampled_spectral_radius_estimated < 1
        for J_d, J_l in random_points:  # independently of the certificate
            m = servo_model(DesignModel(*(getattr(design_model(SCENARIO.plant, J_d, J_l,
                                                               friction_states=name == "hinf"), k)
                                          for k in ("A", "B1", "B2", "C"))))
            ev = np.linalg.eigvals(m.A + m.B2 @ d.K[None, :])
            assert ev.real.max() < 0 and np.abs(ev).max() <= limit
            for velocity in ("exact", "estimated"):
                M, _ = sampled_loop(m, d.runtime_controller(torque_limit=None, velocity=velocity))
                assert spectral_radius(M) < 1


def test_unsaturated_step_stays_within_the_torque_limit(designs):
    for d in designs.values():
        for p in d.certificate.points:
            assert 0 < p.step.peak_torque <= SCENARIO.plant.torque_limit
            assert p.step.settling_time < p.step.horizon


def test_to_dict_is_json_with_the_issue_keys(designs):
    data = json.loads(controllers_json(designs))
    assert list(data) == list(default_names())
    for name, entry in data.items():
        for key in ("state_names", "K", "sample_time", "solver_status", "certificate", "vertices"):
            assert key in entry
        assert entry["gamma" if name != "robust_lq" else "cost_bound"] > 0
        assert entry["certificate"]["ok"] is True
        n = len(entry["state_names"])
        assert len(entry["vertices"]) == 4
        for v in entry["vertices"]:
            assert np.array(v["A"]).shape == (n, n) and np.array(v["B1"]).shape == (n, 2)
            assert np.array(v["B2"]).shape == (n, 1) and np.array(v["C2"]).shape == (n + 1, n)
            assert np.array(v["D2"]).shape == (n + 1, 1)


def test_runtime_from_json_runs_the_same_law(designs):
    entry = json.loads(controllers_json(designs))["hinf"]
    a = runtime_controller_from_dict(entry, torque_limit=0.5)
    b = designs["hinf"].runtime_controller(torque_limit=0.5)
    rng = np.random.default_rng(1)
    for th_d, th_l in rng.normal(size=(200, 2)) * 0.1:
        assert a.step(th_d, th_l, 1.5) == b.step(th_d, th_l, 1.5)


def test_same_scenario_same_numbers(designs):
    again = design_one(SCENARIO, "hinf_backlash")
    assert np.array_equal(again.K, designs["hinf_backlash"].K) and again.gamma == designs["hinf_backlash"].gamma


def test_twin_turns_design_errors_into_parameter_errors():
    bad = dataclasses.replace(SCENARIO, design=DesignSpec(robust_lq=LQSpec(W_e=100.0), torque_margin=0.0))
    with pytest.raises(ParameterError, match=r"design\.robust_lq = 'specification'.*torque limit"):
        design_one(bad, "robust_lq")


def test_friction_free_check_agrees_with_the_continuous_loop(designs):
    """hinf feeds back the bristle estimates to cancel the linearized friction; without that
    friction its loop is unstable. The certificate's sampled radius must say so consistently
    with the continuous loop (plant without friction + the eq. 22 filter + integrator)."""
    d = designs["hinf"]
    a_d, a_l = d.bristle_poles
    for case, p in zip(SCENARIO.box.vertices(), d.certificate.vertices):
        m = design_model(SCENARIO.plant, case.J_d_star, case.J_l, friction_states=False)
        A = np.zeros((7, 7))
        A[:4, :4] = m.A
        A[4, 2], A[4, 4], A[5, 3], A[5, 5], A[6, 1] = 1.0, -a_d, 1.0, -a_l, -1.0
        B = np.zeros((7, 1))
        B[:4] = m.B2
        growth = np.linalg.eigvals(A + B @ d.K[None, :]).real.max()
        assert p.friction_free_spectral_radius == pytest.approx(math.exp(growth * d.sample_time), rel=1e-4)
    assert all(p.friction_free_spectral_radius is None for p in designs["robust_lq"].certificate.vertices)
