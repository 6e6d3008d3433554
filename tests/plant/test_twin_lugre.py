"""MuJoCo's native LuGre on the twin: at constant speed the friction is the steady-state Stribeck curve."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from twin.plant import builder
from twin.plant.builder import twin_spec
from support.oracles import steady_state_friction
from twin.plant.physics import twin_ids
from twin.scenario import Effects
from twin.scenario.parameters import InertiaBox, PlantParams

# its module-scoped fixtures are built once: the whole file runs on one xdist worker (pyproject.toml)
pytestmark = pytest.mark.xdist_group("twin_lugre")

PLANT = PlantParams()
H = 1e-4
G_DL = PLANT.transmission.g_dl
# load speeds (rad/s); the drive turns at g_dl times these. Together they cover the
# Stribeck region of both discs (v / v_s from 0.2 to 25 at the load, 0.8 to 100 at the drive).
SPEEDS = (0.004, 0.008, 0.015, 0.03, 0.1, 0.5, -0.006, -0.05)


@pytest.fixture(scope="module")
def rig():
    """The full twin with a stiff velocity servo on each disc (a test rig, not part of the twin).

    MuJoCo ``velocity`` actuators (``kv`` = 100 N m s/rad, integrated implicitly)
    hold the discs at speeds consistent with the transmission, so the belt keeps a
    constant stretch and each disc slides at constant speed: stable even where the
    Stribeck curve falls faster than the viscous friction rises.
    """
    spec = twin_spec(plant=PLANT, case=InertiaBox().paper_case(), effects=Effects(),
                     physics_timestep=H, scene=False).spec
    for joint in (builder.DRIVE_JOINT, builder.LOAD_JOINT):
        servo = spec.add_actuator(name=f"rig_{joint}", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        servo.set_to_velocity(kv=100.0)
    return spec.compile()


@pytest.mark.parametrize("speed", SPEEDS)
def test_constant_speed_gives_the_steady_state_friction_curve(rig, speed):
    m = rig
    ids = twin_ids(m)
    d = mujoco.MjData(m)
    d.ctrl[m.actuator_ctrladr[m.actuator("rig_drive").id]] = G_DL * speed
    d.ctrl[m.actuator_ctrladr[m.actuator("rig_load").id]] = speed
    mujoco.mj_step(m, d, round(3.0 / H))  # 3 s: the slowest bristle settles to < 0.1 %
    assert sum(w.number for w in d.warning) == 0
    for force, qvel, f in ((ids.force_friction_drive, ids.qvel_drive, PLANT.lugre_drive),
                           (ids.force_friction_load, ids.qvel_load, PLANT.lugre_load)):
        v = d.qvel[qvel]
        assert np.sign(v) == np.sign(speed)
        friction = -d.actuator_force[force]
        assert friction == pytest.approx(float(steady_state_friction(f, v)), rel=0.02)


def test_the_bristles_are_stable_at_the_scenario_timestep():
    """At 70 rad/s the bristle pole sigma0 |v| / g is 7 / h; MuJoCo integrates it exactly."""
    m = twin_spec(plant=PLANT, case=InertiaBox().paper_case(), effects=Effects(),
                  physics_timestep=H, scene=False).spec.compile()
    ids = twin_ids(m)
    d = mujoco.MjData(m)
    d.ctrl[ids.ctrl_motor] = PLANT.torque_limit
    mujoco.mj_step(m, d, round(3.0 / H))
    v = d.qvel[ids.qvel_drive]
    f = PLANT.lugre_drive
    assert f.sigma0 * abs(v) / f.coulomb * H > 5  # far beyond an explicit step's stability limit
    friction = []
    for _ in range(100):
        mujoco.mj_step(m, d)
        friction.append(-d.actuator_force[ids.force_friction_drive])
    assert np.ptp(friction) < 1e-9 and np.mean(friction) == pytest.approx(f.coulomb, rel=1e-6)
