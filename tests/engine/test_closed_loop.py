"""The closed-loop runner: exactness against the analytic loop, effects, divergence, determinism."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.linalg import expm

from twin.reduced.model import design_model
from twin.engine.loop import LoopSettings
from twin.engine.scalar import run_closed_loop
from twin.errors import RunDiverged
from twin.design.designs import design_one
from twin.runs.trajectory import TRAJECTORY_COLUMNS
from twin.scenario import Effects, LuGreMode, ReducedOptions, Scenario

# its module-scoped fixtures are built once: the whole file runs on one xdist worker (pyproject.toml)
pytestmark = pytest.mark.xdist_group("closed_loop")

SHORT = Scenario(duration=1.0)


@pytest.fixture(scope="module")
def designs():
    return {name: design_one(SHORT, name) for name in ("hinf_backlash", "robust_lq")}


def analytic_sampled_loop(scenario, design, case):
    """theta_l at the samples of the continuous plant under the sampled law, by matrix exponential.

    Plant ``x' = A x + B2 u`` held over each period (ZOH: ``[[A, B2], [0, 0]]``
    exponentiated); law ``u_k = K_x x_k + K_q q_k`` with ``q`` the trapezoidal
    integral of ``r - theta_l`` from ``q_0 = 0``: written here independently of
    the runtime controller and the integrator under test.
    """
    m = design_model(scenario.plant, case.J_d_star, case.J_l, friction_states=False)
    T, n = scenario.control_period, round(scenario.duration / scenario.control_period)
    M = np.zeros((5, 5))
    M[:4, :4], M[:4, 4:] = m.A, m.B2
    E = expm(M * T)
    Phi, Gamma = E[:4, :4], E[:4, 4]
    K = np.asarray(design.K)
    r = scenario.reference
    x, q, e_prev = np.zeros(4), 0.0, None
    out = []
    for _ in range(n + 1):
        e = r - x[1]
        if e_prev is not None:
            q += T * (e_prev + e) / 2
        u = K[:4] @ x + K[4] * q
        out.append(x[1])
        x = Phi @ x + Gamma * u
        e_prev = e
    return np.array(out)


@pytest.mark.parametrize("name", ["hinf_backlash", "robust_lq"])
def test_linear_reduced_loop_equals_the_matrix_exponential(designs, name):
    scenario = dataclasses.replace(SHORT, reduced=ReducedOptions(dead_zone=False, lugre=LuGreMode.OFF))
    effects = dataclasses.replace(Effects(), torque_saturation=False, encoder_quantization=False)
    case = scenario.box.paper_case()
    traj = run_closed_loop(scenario=scenario, design=designs[name], plant_kind="reduced", case=case,
                           effects=effects)
    expected = analytic_sampled_loop(scenario, designs[name], case)
    assert traj.theta_l.shape == expected.shape
    np.testing.assert_allclose(traj.theta_l, expected, rtol=0, atol=1e-6)
    assert np.max(np.abs(traj.theta_l)) > 1.0  # the step really happened


def test_trajectory_has_the_contract_columns_at_the_control_instants(designs):
    traj = run_closed_loop(scenario=SHORT, design=designs["robust_lq"], plant_kind="twin",
                           case=SHORT.box.paper_case())
    assert tuple(traj.columns()) == TRAJECTORY_COLUMNS
    np.testing.assert_allclose(np.diff(traj.t), SHORT.control_period, rtol=1e-9)
    assert len(traj.t) == round(SHORT.duration / SHORT.control_period) + 1
    assert np.all(traj.ref == SHORT.reference)


def test_same_scenario_same_numbers(designs):
    runs = [run_closed_loop(scenario=SHORT, design=designs["robust_lq"], plant_kind=p,
                            case=SHORT.box.case("vertex4")) for p in ("twin", "twin", "reduced", "reduced")]
    assert runs[0].equals(runs[1]) and runs[2].equals(runs[3])


def test_torque_never_exceeds_the_limit_when_saturating(designs):
    hard = dataclasses.replace(SHORT, reference=20.0)  # a step the limit must cut
    for plant_kind in ("twin", "reduced"):
        traj = run_closed_loop(scenario=hard, design=designs["robust_lq"], plant_kind=plant_kind,
                               case=hard.box.paper_case())
        limit = hard.plant.torque_limit
        assert np.max(np.abs(traj.tau)) <= limit * (1 + 1e-12)
        assert np.max(np.abs(traj.tau)) == pytest.approx(limit)  # it did saturate


def test_sampling_off_runs_the_controller_every_physics_step(designs):
    settings = LoopSettings.from_scenario(SHORT, dataclasses.replace(Effects(), sampling=False))
    assert settings.substeps == 1 and settings.sample_time == SHORT.physics_timestep
    assert settings.samples == round(SHORT.duration / SHORT.physics_timestep)


def test_quantization_off_means_exact_angles_and_velocities(designs):
    on = LoopSettings.from_scenario(SHORT, Effects())
    off = LoopSettings.from_scenario(SHORT, dataclasses.replace(Effects(), encoder_quantization=False))
    assert on.encoder_resolution == pytest.approx(2 * np.pi / 16000) and off.encoder_resolution is None
    assert on.controller(designs["robust_lq"]).velocity.value == "estimated"
    assert off.controller(designs["robust_lq"]).velocity.value == "exact"


def test_a_runaway_is_stopped_with_when_and_why(designs):
    # the gains with the sign flipped: positive feedback, the load runs away
    bad = dataclasses.replace(designs["robust_lq"], K=-np.asarray(designs["robust_lq"].K))
    scenario = dataclasses.replace(SHORT, duration=5.0)
    with pytest.raises(RunDiverged) as info:
        run_closed_loop(scenario=scenario, design=bad, plant_kind="reduced", case=scenario.box.paper_case(),
                        effects=dataclasses.replace(Effects(), torque_saturation=False))
    err = info.value
    assert 0 < err.time < 5.0
    assert "load angle" in err.cause and "robust_lq/reduced/vertex1" in str(err)


def test_unknown_plant_is_refused(designs):
    from twin.errors import ParameterError

    with pytest.raises(ParameterError, match="plant_kind = 'bogus': expected one of twin, reduced"):
        run_closed_loop(scenario=SHORT, design=designs["robust_lq"], plant_kind="bogus",
                        case=SHORT.box.paper_case())


def test_the_lugre_bristle_observer_settles_hinf_where_the_paper_filter_limit_cycles():
    """Why ``design.bristle_observer`` defaults to ``lugre`` (docs/controllers.md, "Friction compensation"):

    with the paper's eq. 22 lag the gains that cancel the linearized friction
    act as negative damping at the step's speeds and ``hinf`` hunts over
    radians on the nonlinear reduced model; with the LuGre observer it settles.
    """
    from controllers.spec import DesignSpec
    from twin.runs.metrics import trajectory_metrics

    results = {}
    for observer in ("lugre", "linear"):
        scenario = Scenario(design=DesignSpec(bristle_observer=observer))
        design = design_one(scenario, "hinf")
        traj = run_closed_loop(scenario=scenario, design=design, plant_kind="reduced", case=scenario.box.paper_case())
        results[observer] = trajectory_metrics(traj)
    assert results["lugre"].settled and results["lugre"].overshoot_pct < 2.0
    assert not results["linear"].settled and results["linear"].limit_cycle_pp_rad > 1.0


def test_bristle_curve_advance_is_the_exact_lugre_solution():
    """The observer's update equals the integrated bristle ODE of eq. 18 (tests/support/oracles.py) (frozen speed)."""
    from scipy.integrate import solve_ivp

    from twin.design.bristle import bristle_curves
    from support.oracles import bristle_rate

    plant = Scenario().plant
    for curve, f in zip(bristle_curves(plant), (plant.lugre_drive, plant.lugre_load)):
        for v, z0 in ((0.05, 0.0), (-2.0, 1e-3), (0.3, -1e-3), (0.0, 5e-4)):
            ref = solve_ivp(lambda t, z: [bristle_rate(f, z[0], v)], (0, 1e-3), [z0],
                            rtol=1e-12, atol=1e-15).y[0, -1]
            assert curve.advance(z0, v, 1e-3) == pytest.approx(ref, rel=1e-9, abs=1e-15)
