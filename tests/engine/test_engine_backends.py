"""The engine's backends agree: batched stepping reproduces the scalar loop (the controller, the twin,
the reduced prediction), and the closed-loop API runs either by name, bit for bit the same."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from controllers.runtime import BristleCurve, RuntimeController
from controllers.runtime_batch import BatchController
from twin.engine.scalar import run_closed_loop
from twin.errors import RunDiverged
from twin.design.designs import design_all
from twin.scenario import Effects, Scenario
from twin.engine.backends import backend_names, register_backend, run_batch
from twin.engine.batch import SimSpec, run_twin_batch
from twin.errors import ParameterError
from twin.validation.consistency import consistent_reduced_scenario
from twin.engine.reduced_batch import predict_batch

# its module-scoped fixtures are built once: the whole file runs on one xdist worker (pyproject.toml)
pytestmark = pytest.mark.xdist_group("engine_backends")

SHORT = Scenario(duration=0.3)


@pytest.fixture(scope="module")
def designs():
    return design_all(SHORT)


CURVES = (BristleCurve(sigma0=10.0, coulomb=0.01, static=0.015, stribeck_velocity=0.02, stribeck_exponent=2.0),
          BristleCurve(sigma0=50.0, coulomb=0.05, static=0.07, stribeck_velocity=0.02, stribeck_exponent=2.0))


def _laws(velocity: str) -> list[RuntimeController]:
    """Friction and rigid laws, saturated or not, with a filter or not, with the LuGre observer or not."""
    rigid = ("theta_d", "theta_l", "omega_d", "omega_l", "int_e")
    friction = ("theta_d", "theta_l", "omega_d", "omega_l", "z_d", "z_l", "int_e")
    return [
        RuntimeController(K=[0.3, -2.0, -0.05, 0.02, 1.5], state_names=rigid, sample_time=1e-3,
                          torque_limit=0.2, velocity=velocity),
        RuntimeController(K=[0.1, -1.3, -0.09, 0.09, 9.8, -3.6, 0.7], state_names=friction, sample_time=1e-3,
                          bristle_poles=(101.2, 165.5), torque_limit=0.25, velocity=velocity,
                          velocity_filter_time_constant=2e-3),
        RuntimeController(K=[0.1, -1.3, -0.09, 0.09, 9.8, -3.6, 0.7], state_names=friction, sample_time=5e-4,
                          bristle_poles=(101.2, 165.5), torque_limit=None, velocity=velocity,
                          bristle_friction=CURVES),
        RuntimeController(K=[0.3, -2.0, -0.05, 0.02, 1.5], state_names=rigid, sample_time=1e-3,
                          torque_limit=0.2, velocity=velocity, anti_windup=False),
    ]


@pytest.mark.parametrize("velocity", ["estimated", "exact"])
def test_batch_controller_is_the_scalar_controller_bit_for_bit(velocity):
    """Random measurement sequences that saturate and reverse: every torque equal to the last bit."""
    rng = np.random.default_rng(3)
    scalar, batch = _laws(velocity), BatchController.from_controllers(_laws(velocity))
    saturated = 0
    for k in range(400):
        theta_d = rng.normal(0.0, 2.0, len(scalar)) + 0.01 * k
        theta_l = rng.normal(0.0, 0.5, len(scalar))
        omega = rng.normal(0.0, 3.0, (2, len(scalar)))
        r = 1.5 if k < 200 else -4.0  # a reversal deep into saturation exercises the anti-windup
        expected = [c.step(theta_d[i], theta_l[i], r, omega[0, i], omega[1, i]) for i, c in enumerate(scalar)]
        got = batch.step(theta_d, theta_l, r, omega[0], omega[1])
        assert got.tolist() == expected, k
        saturated += sum(c.saturated for c in scalar)
        assert batch.saturated.tolist() == [c.saturated for c in scalar]
    assert saturated > 50  # the saturation branch ran


def test_vectorized_observer_agrees_with_the_scalar_one_to_rounding():
    laws = [c for c in _laws("estimated") if c.bristle_friction is not None]
    scalar = laws[0]
    batch = BatchController.from_controllers([laws[0]], exact_observer=False)
    rng = np.random.default_rng(4)
    for _ in range(500):
        theta_d, theta_l = rng.normal(0, 1), rng.normal(0, 0.3)
        a = scalar.step(theta_d, theta_l, 1.0)
        b = batch.step(np.array([theta_d]), np.array([theta_l]), 1.0)[0]
        assert abs(a - b) <= 1e-12 * max(1.0, abs(a))


def _sims(designs, scenario, scales=(1.0, 1.07)):
    return [SimSpec(plant=dataclasses.replace(scenario.plant, K_L=scenario.plant.K_L * s), case=case, design=d,
                    label=f"{name}/{case.name}/{s}")
            for name, d in designs.items() for case in scenario.box.cases()[:2] for s in scales]


# three model structures under one loop (the ideal one; one of them saturates): a budget task's batch
MIXED = (Effects.none(), dataclasses.replace(Effects.none(), physical_backlash=True, idler_inertia=True),
         dataclasses.replace(Effects.none(), lugre=True, torque_saturation=True))


@pytest.mark.parametrize("effects", [Effects(), Effects.none(), MIXED], ids=["all effects", "no effect", "mixed"])
def test_twin_batch_is_run_closed_loop_bit_for_bit(designs, effects):
    """Load angle, drive angle and torque of every simulation equal the scalar loop's exactly, also
    when the simulations of one call have different model structures (one batch each, one loop)."""
    sims = _sims(designs, SHORT)
    per_sim = [effects] * len(sims) if isinstance(effects, Effects) else [effects[i % 3] for i in range(len(sims))]
    runs = run_twin_batch(scenario=SHORT, sims=sims, effects=effects if isinstance(effects, Effects) else per_sim)
    for sim, run, e in zip(sims, runs, per_sim):
        traj = run_closed_loop(scenario=dataclasses.replace(SHORT, plant=sim.plant), design=sim.design,
                               plant_kind="twin", case=sim.case, effects=e)
        assert run.ok
        np.testing.assert_array_equal(run.theta_l, traj.theta_l)
        np.testing.assert_array_equal(run.theta_d, traj.theta_d)
        np.testing.assert_array_equal(run.tau, traj.tau)
        np.testing.assert_array_equal(run.t, traj.t)
    assert min(np.max(np.abs(r.theta_l)) for r in runs) > 0.05  # the step moved every load


def test_a_diverging_simulation_fails_like_the_scalar_loop_and_the_others_go_on(designs):
    stiff = dataclasses.replace(SHORT.plant, K_L=SHORT.plant.K_L * 1e6)  # h sqrt(K_L/J) >> 2
    d = designs["robust_lq"]
    case = SHORT.box.paper_case()
    sims = [SimSpec(plant=SHORT.plant, case=case, design=d, label="ok"),
            SimSpec(plant=stiff, case=case, design=d, label="stiff")]
    ok, bad = run_twin_batch(scenario=SHORT, sims=sims)
    with pytest.raises(RunDiverged) as info:
        run_closed_loop(scenario=dataclasses.replace(SHORT, plant=stiff), design=d, plant_kind="twin", case=case)
    assert bad.failure is not None and ok.failure is None
    assert (bad.failure.time, bad.failure.cause) == (info.value.time, info.value.cause)
    assert "MuJoCo warning" in bad.failure.cause
    np.testing.assert_array_equal(ok.theta_l, run_closed_loop(scenario=SHORT, design=d, plant_kind="twin",
                                                              case=case).theta_l)


def test_linear_prediction_is_the_reduced_model_run(designs):
    """The exact (affine-map) prediction equals the reduced ODE's RK4 run to 1e-10 rad."""
    scenario = dataclasses.replace(SHORT, duration=0.5)
    sims = _sims(designs, scenario)
    for stride in (1, scenario.control_substeps):
        runs = predict_batch(scenario=scenario, sims=sims, record_every=stride)  # ideal loop: T = h
        for sim, run in zip(sims, runs):
            sc = consistent_reduced_scenario(dataclasses.replace(scenario, plant=sim.plant))
            traj = run_closed_loop(scenario=sc, design=sim.design, plant_kind="reduced", case=sim.case,
                                   effects=Effects.none())
            assert run.ok
            np.testing.assert_allclose(run.theta_l, traj.theta_l[::stride], rtol=0, atol=1e-10)
            np.testing.assert_allclose(run.tau, traj.tau[::stride], rtol=0, atol=1e-9)
    assert min(np.max(np.abs(r.theta_l)) for r in runs) > 0.05


@pytest.mark.parametrize("loop", ["sampling", "sampling+torque_saturation",
                                  "sampling+torque_saturation+encoder_quantization"])
def test_prediction_under_the_twins_loop_is_the_reduced_model_run(designs, loop):
    """Sampled, saturated (a 4 rad step) and quantized loops: 1e-10 rad from the reduced ODE's run."""
    effects = dataclasses.replace(Effects.none(), **{name: True for name in loop.split("+")})
    scenario = dataclasses.replace(SHORT, duration=0.5, reference=4.0)
    sims = _sims(designs, scenario, scales=(1.0,))
    runs = predict_batch(scenario=scenario, sims=sims, effects=effects)
    saturated = False
    for sim, run in zip(sims, runs):
        traj = run_closed_loop(scenario=consistent_reduced_scenario(scenario), design=sim.design, plant_kind="reduced",
                               case=sim.case, effects=effects)
        np.testing.assert_allclose(run.theta_l, traj.theta_l, rtol=0, atol=1e-10)
        saturated |= bool(np.max(np.abs(traj.tau)) == scenario.plant.torque_limit)
    assert saturated == effects.torque_saturation


def test_twin_batch_at_the_monte_carlo_step_is_run_closed_loop_bit_for_bit(designs):
    """The Monte Carlo's own step and integrator (validation.monte_carlo): batched equals one by one."""
    mc = SHORT.monte_carlo_scenario()
    assert mc.physics_timestep == SHORT.validation.monte_carlo.physics_timestep
    sims = _sims(designs, mc)[:4]
    for sim, run in zip(sims, run_twin_batch(scenario=mc, sims=sims)):
        traj = run_closed_loop(scenario=dataclasses.replace(mc, plant=sim.plant), design=sim.design,
                               plant_kind="twin", case=sim.case)
        np.testing.assert_array_equal(run.theta_l, traj.theta_l)
        np.testing.assert_array_equal(run.tau, traj.tau)


@pytest.mark.parametrize("effects", [None, Effects()], ids=["ideal loop", "the twin's loop"])
def test_vectorized_predictions_equal_one_by_one_predictions(designs, effects):
    """Every sample and controller in one array equals each predicted alone, to 1e-12 rad."""
    scenario = dataclasses.replace(SHORT, duration=0.5)
    sims = _sims(designs, scenario)
    together = predict_batch(scenario=scenario, sims=sims, effects=effects)
    for sim, run in zip(sims, together):
        alone = predict_batch(scenario=scenario, sims=[sim], effects=effects)[0]
        np.testing.assert_allclose(run.theta_l, alone.theta_l, rtol=0, atol=1e-12)
        np.testing.assert_allclose(run.tau, alone.tau, rtol=0, atol=1e-12)
    assert len(together) >= 6


# every registered CPU backend is checked against the scalar one (the warp backend, where it is installed,
# computes in single precision: its parity is the Monte Carlo's accuracy rule, tests/engine/test_warp_backend.py)
BATCHED = [name for name in backend_names() if name not in ("scalar", "warp")]


@pytest.mark.parametrize("backend", BATCHED)
def test_each_backend_agrees_with_the_scalar_one_bit_for_bit(designs, backend):
    """Through the closed-loop API, three model structures in one call: every column of every run equal."""
    sims = _sims(designs, SHORT)
    per_sim = [MIXED[i % 3] for i in range(len(sims))]
    assert "mujoco-batch" in BATCHED
    batched = run_batch(scenario=SHORT, sims=sims, effects=per_sim, backend=backend)
    scalar = run_batch(scenario=SHORT, sims=sims, effects=per_sim, backend="scalar")
    for a, b in zip(batched, scalar):
        assert a.ok and b.ok and a.label == b.label
        for column in ("t", "theta_d", "theta_l", "omega_d", "omega_l", "tau"):
            np.testing.assert_array_equal(getattr(a, column), getattr(b, column), err_msg=f"{a.label} {column}")
    assert min(np.max(np.abs(r.theta_l)) for r in batched) > 0.05  # the step moved every load


@pytest.mark.parametrize("backend", BATCHED)
def test_a_run_that_diverges_fails_alike_on_each_backend(designs, backend):
    stiff = dataclasses.replace(SHORT.plant, K_L=SHORT.plant.K_L * 1e6)
    sims = [SimSpec(plant=stiff, case=SHORT.box.paper_case(), design=designs["robust_lq"], label="stiff")]
    (batched,), (scalar,) = (run_batch(scenario=SHORT, sims=sims, backend=b) for b in (backend, "scalar"))
    assert batched.failure is not None and batched.failure == scalar.failure
    assert np.isnan(scalar.theta_l).all() and scalar.t.tolist() == batched.t.tolist()


def test_an_unknown_backend_is_refused_by_name():
    with pytest.raises(ParameterError, match="backend.*'tpu'.*one of mujoco-batch, scalar"):
        run_batch(scenario=SHORT, sims=[], backend="tpu")
    with pytest.raises(ParameterError, match="backend"):
        register_backend("scalar", lambda **kw: [])  # a name is registered once


def test_a_registered_backend_runs_under_its_name(designs, monkeypatch):
    """A further backend is one registration: the API hands it the call and returns its runs."""
    import twin.engine.backends as backends

    monkeypatch.setattr(backends, "_BACKENDS", dict(backends._BACKENDS))
    calls = []

    def toy(*, scenario, sims, effects, nthread):
        calls.append((len(sims), effects, nthread))
        return run_batch(scenario=scenario, sims=sims, effects=effects, backend="scalar")

    register_backend("toy", toy)
    sims = _sims(designs, SHORT, scales=(1.0,))[:1]
    (run,) = run_batch(scenario=SHORT, sims=sims, effects=Effects.none(), backend="toy", nthread=3)
    assert calls == [(1, Effects.none(), 3)]
    np.testing.assert_array_equal(run.theta_l, run_batch(scenario=SHORT, sims=sims, effects=Effects.none())[0].theta_l)
