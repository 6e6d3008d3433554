"""The dm_control environment on the twin: steps, encoder observations, reward, control period."""

from __future__ import annotations

import dataclasses
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from dm_env import specs  # noqa: E402

from twin.errors import ParameterError  # noqa: E402
from twin.engine.environment import SETTLING_BAND, control_substeps, make_environment  # noqa: E402
from twin.scenario import Effects, Scenario  # noqa: E402

SCENARIO = Scenario(duration=0.2)


def episode(env, torques):
    ts = env.reset()
    obs = [ts.observation]
    for u in torques:
        ts = env.step(np.array([u]))
        obs.append(ts.observation)
        if ts.last():
            break
    return ts, obs


def test_an_episode_steps_with_finite_encoder_observations():
    env = make_environment(scenario=SCENARIO, seed=0)
    spec = env.action_spec()
    assert isinstance(spec, specs.BoundedArray)
    assert (spec.minimum[0], spec.maximum[0]) == (-0.5, 0.5)
    ts, obs = episode(env, np.full(1000, 0.3))
    assert ts.last() and len(obs) == 201  # 0.2 s at 1 ms
    q = SCENARIO.plant.encoder_resolution
    physics = env.physics
    for o in obs:
        assert o["encoders"].shape == (2,) and np.all(np.isfinite(o["encoders"]))
        np.testing.assert_allclose(o["encoders"] / q, np.round(o["encoders"] / q), atol=1e-6)
        assert o["reference"][0] == SCENARIO.reference
    true = np.array([physics.drive_angle(), physics.load_angle()])
    assert np.all(true - obs[-1]["encoders"] >= 0) and np.all(true - obs[-1]["encoders"] < q)
    assert physics.drive_angle() > 0.5 and physics.warnings() == 0
    assert 0.0 <= ts.reward < 1.0


def test_reward_is_one_inside_the_settling_band():
    env = make_environment(scenario=SCENARIO, seed=0)
    env.reset()
    physics, task = env.physics, env.task
    physics.data.qpos[physics.ids.qpos_load] = SCENARIO.reference * (1 + 0.5 * SETTLING_BAND)
    assert task.get_reward(physics) == 1.0
    physics.data.qpos[physics.ids.qpos_load] = 0.0
    assert task.get_reward(physics) == pytest.approx(0.1, abs=0.01)


def test_the_same_seed_gives_the_same_episode():
    torques = np.random.default_rng(5).uniform(-0.5, 0.5, size=200)
    runs = []
    for seed in (3, 3, 4):
        env = make_environment(scenario=SCENARIO, seed=seed)
        _, obs = episode(env, torques)
        runs.append(np.array([o["encoders"] for o in obs]))
        runs[-1] = (runs[-1], env.physics.design_state())
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
    assert not np.array_equal(runs[0][1], runs[2][1])  # another start inside the backlash


def test_a_control_period_off_the_timestep_grid_is_refused():
    for period in (1.5e-4, 5e-5, 1.00005e-3):
        with pytest.raises(ParameterError) as err:
            make_environment(scenario=SCENARIO, control_period=period)
        assert err.value.name == "control_period"
    assert control_substeps(2e-3, 1e-4) == 20
    env = make_environment(scenario=SCENARIO, control_period=2e-3)
    assert env.control_timestep() == pytest.approx(2e-3)


def test_loop_effects_shape_the_environment():
    effects = dataclasses.replace(Effects(), torque_saturation=False, encoder_quantization=False,
                                  sampling=False)
    env = make_environment(scenario=SCENARIO, effects=effects, seed=0)
    assert not isinstance(env.action_spec(), specs.BoundedArray)
    assert env.control_timestep() == pytest.approx(SCENARIO.physics_timestep)
    ts = env.reset()
    for _ in range(50):
        ts = env.step(np.array([2.0]))  # beyond the limit: not saturated
    assert env.physics.motor_torque() == 2.0
    exact = np.array([env.physics.drive_angle(), env.physics.load_angle()])
    np.testing.assert_array_equal(ts.observation["encoders"], exact)


@pytest.mark.parametrize("seed", range(8))
def test_a_reset_is_at_rest_with_the_load_turned_with_the_slack(seed):
    """Wherever the slack starts in its gap, the belt is relaxed: no belt torque, no motion."""
    env = make_environment(scenario=SCENARIO, seed=seed, scene=False)
    env.reset()
    p = env.physics
    assert abs(p.belt_torque()) < 1e-9
    assert abs(p.load_angle() + p.backlash_angle()) < 1e-15  # the load moved with the slack (load side)
    assert np.all(p.data.qvel == 0.0)
    assert abs(p.backlash_angle()) <= SCENARIO.plant.backlash
