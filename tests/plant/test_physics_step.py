"""The physics step per purpose: each chosen step meets its criterion, unresolvable steps are refused.

The full study is ``belt-twin convergence`` (docs/physics-step.md); here
one controller at one case, against the same kind of reference: the
Richardson extrapolation ``2 y(h/2) - y(h)`` of RK4 runs at 2.5e-5 s (its
halving changes the load angle by 1.9e-7 rad on this run, measured by the
study), exact angles, every physical effect on, 2.5 s (the largest error is
at the backlash crossing, t = 2.23 s).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from twin.convergence import MC_ERROR_FRACTION, TODAY
from twin.errors import ParameterError
from twin.plant.builder import build_twin
from twin.design.designs import design_one
from twin.scenario import Effects, Scenario
from twin.scenario.integration import Integrator, drive_belt_mode
from twin.scenario.parameters import PlantParams
from twin.engine.batch import SimSpec, run_twin_batch
from twin.validation.montecarlo import ChunkTask, run_chunk

# its module-scoped fixtures are built once: the whole file runs on one xdist worker (pyproject.toml)
pytestmark = pytest.mark.xdist_group("physics_step")

SCENARIO = Scenario(duration=2.5)
COUNT = SCENARIO.plant.encoder_resolution  # 3.93e-4 rad


@pytest.fixture(scope="module")
def exact_runs():
    """robust_lq at vertex4, exact angles: the extrapolated reference and every step under test."""
    design = design_one(SCENARIO, "robust_lq")
    sims = [SimSpec(plant=SCENARIO.plant, case=SCENARIO.box.case("vertex4"), design=design, label="x")]
    effects = dataclasses.replace(SCENARIO.effects, encoder_quantization=False)

    def run(integrator, h):
        sc = dataclasses.replace(SCENARIO, physics_timestep=h, physics_integrator=integrator)
        return run_twin_batch(scenario=sc, sims=sims, effects=effects)[0].theta_l

    reference = 2.0 * run(Integrator.RK4, 1.25e-5) - run(Integrator.RK4, 2.5e-5)
    mc = SCENARIO.validation.monte_carlo
    steps = {"today": TODAY, "reference_runs": (SCENARIO.physics_integrator, SCENARIO.physics_timestep),
             "monte_carlo": (mc.physics_integrator, mc.physics_timestep)}
    return reference, {k: run(*v) for k, v in steps.items()}


def test_the_reference_runs_step_is_no_worse_than_today_and_within_a_count(exact_runs):
    reference, runs = exact_runs
    err = {k: np.abs(v - reference) for k, v in runs.items()}
    assert err["reference_runs"].max() <= err["today"].max() * (1 + 1e-9)
    assert np.sqrt(np.mean(err["reference_runs"] ** 2)) <= np.sqrt(np.mean(err["today"] ** 2)) * (1 + 1e-9)
    assert err["reference_runs"].max() < COUNT  # measured 3.6e-4 rad at t = 2.23 s (0.92 count)


def test_the_monte_carlo_step_stays_within_one_percent_of_the_mismatch_threshold(exact_runs):
    reference, runs = exact_runs
    limit = MC_ERROR_FRACTION * SCENARIO.validation.thresholds.mismatch_max_rad  # 1e-3 rad
    assert np.abs(runs["monte_carlo"] - reference).max() < limit


def test_the_monte_carlo_step_flips_no_verdict_of_samples_run_at_the_fine_step():
    """Two Monte Carlo samples (every controller, 5 s) at the Monte Carlo's step and at the reference step."""
    sc = Scenario()
    designs = {n: design_one(sc, n) for n in ("hinf", "hinf_backlash", "robust_lq")}
    mc = sc.validation.monte_carlo
    fine_mc = dataclasses.replace(mc, physics_timestep=sc.physics_timestep, physics_integrator=sc.physics_integrator)
    fine_sc = dataclasses.replace(sc, validation=dataclasses.replace(sc.validation, monte_carlo=fine_mc))
    coarse = run_chunk(ChunkTask(scenario=sc, designs=designs, indices=(0, 1)))
    fine = run_chunk(ChunkTask(scenario=fine_sc, designs=designs, indices=(0, 1)))
    threshold = sc.validation.thresholds.mismatch_max_rad
    for key in fine:
        for name in designs:
            a, b = fine[key]["controllers"][name], coarse[key]["controllers"][name]
            assert a["twin"]["status"] == b["twin"]["status"]
            assert (a["mismatch"]["max_rad"] <= threshold) == (b["mismatch"]["max_rad"] <= threshold)
            # the mismatch itself moves by far less than the threshold (a quantized loop: not pointwise)
            assert abs(a["mismatch"]["max_rad"] - b["mismatch"]["max_rad"]) < 0.05 * threshold


def _build(plant=PlantParams(), **kw):
    return build_twin(plant=plant, case=SCENARIO.box.paper_case(), effects=Effects(), scene=False, **kw)


@pytest.mark.parametrize("integrator, step, bound", [("implicitfast", 5e-4, 2.5e-4), ("rk4", 5e-4, 2.5e-4)])
def test_a_step_that_cannot_resolve_the_stop_is_refused(integrator, step, bound):
    """The critically damped 0.5 ms stop: h <= tc/2 with either integrator (RK4 at h = tc: restitution 0.24)."""
    with pytest.raises(ParameterError) as info:
        _build(physics_timestep=step, integrator=integrator)
    assert info.value.name == "physics_timestep" and info.value.value == step
    assert f"<= {bound:g} s with {integrator}" in str(info.value)
    assert "backlash stop's time constant plant.backlash_timeconst = 0.0005 s" in str(info.value)
    assert "h |lambda| <= 0.5" in str(info.value)
    _build(physics_timestep=bound, integrator=integrator)  # the bound itself is accepted


def test_a_bouncier_stop_needs_a_finer_step():
    """Restitution 0.5 (damping ratio 0.255): the stop's pole 1/(tc zeta) = 7.8e3 1/s, so h <= 6.4e-5 s."""
    plant = dataclasses.replace(PlantParams(), backlash_restitution=0.5)
    with pytest.raises(ParameterError, match=r"<= 6.38\d*e-05 s with implicitfast"):
        _build(plant, physics_timestep=1e-4)
    _build(plant, physics_timestep=5e-5)


def test_a_step_that_cannot_resolve_the_drive_belt_mode_is_refused():
    """A slow stop (5 ms) leaves the drive belt as the limit: omega h <= 1 with implicitfast."""
    plant = dataclasses.replace(PlantParams(), backlash_timeconst=5e-3)
    case = SCENARIO.box.paper_case()
    omega = drive_belt_mode(K_drive_belt=plant.K_drive_belt, J_hub=plant.J_idler_bottom + plant.J_idler_backlash,
                            J_drive=case.J_d_star - plant.J_idler_reflected, g_di=2.0)
    assert omega == pytest.approx(np.sqrt(200.0 * (1 / 3.9e-5 + 1 / (4 * 3.8075e-4))), rel=1e-12)  # 2293 rad/s
    with pytest.raises(ParameterError, match=r"drive-belt mode at 2293 rad/s needs omega h <= 1"):
        _build(plant, physics_timestep=5e-4, integrator="implicitfast")
    with pytest.raises(ParameterError, match=r"drive-belt mode"):
        _build(plant, physics_timestep=1e-3, integrator="rk4")  # omega h = 2.3 > 1.41
    _build(plant, physics_timestep=4e-4, integrator="implicitfast")  # omega h = 0.92


def test_the_scenario_refuses_a_monte_carlo_step_off_the_control_grid_and_an_unknown_integrator():
    mc = dataclasses.replace(SCENARIO.validation.monte_carlo, physics_timestep=3e-4)
    with pytest.raises(ParameterError, match="validation.monte_carlo.physics_timestep"):
        dataclasses.replace(SCENARIO, validation=dataclasses.replace(SCENARIO.validation, monte_carlo=mc))
    with pytest.raises(ParameterError, match="physics_integrator = 'euler'"):
        dataclasses.replace(SCENARIO, physics_integrator="euler")


@pytest.mark.parametrize("case_name", ["vertex1", "vertex4"])
def test_the_drive_belt_frequency_that_sizes_the_step_is_the_twin_s_own_mode(case_name):
    """The frequency the step check is sized by (``drive_belt_frequency``) against the twin itself: the
    drive belt alone (the load belt, every damper and friction removed, the 36-tooth pulley free inside the
    backlash), the drive disc displaced by 1 mrad and released, its idler's speed oscillates at the stated
    frequency to 1e-4 (measured 3e-5 over six periods at 1e-6 s)."""
    import math

    import mujoco

    from twin.plant.builder import IdlerModel, drive_belt_frequency
    from twin.plant.physics import TwinPhysics

    plant, case, h = PlantParams(), SCENARIO.box.case(case_name), 1e-6
    twin = build_twin(plant=plant, case=case, effects=Effects(lugre=False, belt_damping=False), physics_timestep=h,
                      scene=False)
    m = twin.model
    ids = TwinPhysics.from_twin(twin).ids
    m.tendon_stiffness[ids.load_belt] = 0.0
    m.tendon_damping[:] = 0.0
    m.dof_damping[:] = 0.0
    d = mujoco.MjData(m)
    d.qpos[ids.qpos_drive] = 1e-3
    omega = drive_belt_frequency(plant, case, IdlerModel.COMPLIANT)
    speed = np.empty(round(6 * 2 * math.pi / omega / h))
    for k in range(speed.size):
        mujoco.mj_step(m, d)
        speed[k] = d.qvel[ids.qvel_idler]
    crossings = np.nonzero(np.diff(np.sign(speed - speed.mean())) != 0)[0]
    period = 2 * h * (crossings[-1] - crossings[0]) / (crossings.size - 1)
    assert crossings.size >= 11
    assert 2 * math.pi / period == pytest.approx(omega, rel=1e-4)
