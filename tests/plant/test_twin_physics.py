"""The twin's physics object: domain words agree with MuJoCo's fields and the equations of motion."""

from __future__ import annotations

import dataclasses
import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from twin.errors import ParameterError  # noqa: E402
from twin.plant import builder  # noqa: E402
from twin.plant.builder import BacklashModel, IdlerModel, build_twin  # noqa: E402
from twin.plant.encoders import Encoder, encoder_counts, quantize  # noqa: E402
from twin.plant.physics import TwinPhysics  # noqa: E402
from twin.scenario import Effects  # noqa: E402
from twin.scenario.parameters import InertiaBox, PlantParams  # noqa: E402

PLANT = PlantParams()
CASE = InertiaBox().case("vertex2")
H = 1e-4
MECHANISMS = {
    "full": Effects(),
    "none": Effects.none(),
    "rigid-slack": dataclasses.replace(Effects.none(), idler_inertia=True, physical_backlash=True,
                                       lugre=True, belt_damping=True),
    # no belt damper with the dead zone: inside the backlash the belt transmits nothing (the builder refuses it)
    "dead-zone": dataclasses.replace(Effects.none(), physical_backlash=True, lugre=True),
}


def stepped(effects: Effects, torque=0.3, steps=1500) -> TwinPhysics:
    physics = TwinPhysics.from_twin(build_twin(plant=PLANT, case=CASE, effects=effects, physics_timestep=H))
    physics.set_motor_torque(torque)
    physics.step(steps)
    physics.forward()
    return physics


@pytest.mark.parametrize("name", MECHANISMS)
def test_domain_words_read_the_named_fields(name):
    p = stepped(MECHANISMS[name])
    d = p.named.data
    assert p.drive_angle() == d.qpos[builder.DRIVE_JOINT][0]
    assert p.load_angle() == d.qpos[builder.LOAD_JOINT][0]
    assert p.drive_velocity() == d.qvel[builder.DRIVE_JOINT][0]
    assert p.load_velocity() == d.qvel[builder.LOAD_JOINT][0]
    assert p.motor_torque() == d.actuator_force[builder.MOTOR] == 0.3
    assert p.encoder_angles() == (d.sensordata[builder.SENSOR_ENCODER_DRIVE][0],
                                  d.sensordata[builder.SENSOR_ENCODER_LOAD][0])
    state = p.design_state()
    assert state.shape == (6,) and state[0] == p.drive_angle() and state[3] == p.load_velocity()
    if p.twin.effects.lugre:
        assert p.friction_drive() == -d.actuator_force[builder.FRICTION_DRIVE]
        assert state[4] == p.data.act[p.ids.act_drive] and state[5] == p.data.act[p.ids.act_load]
    else:
        assert p.friction_drive() == p.friction_load() == 0.0 and state[4] == state[5] == 0.0
    if p.twin.idler is IdlerModel.MERGED:
        assert p.idler_angle() == p.drive_angle() / PLANT.transmission.g_di
    else:
        assert p.idler_angle() == d.qpos[builder.IDLER_JOINT][0]
    s = p.signals()
    assert (s.t, s.theta_d, s.theta_l, s.omega_d, s.omega_l) == (
        p.data.time, d.qpos[builder.DRIVE_JOINT][0], d.qpos[builder.LOAD_JOINT][0],
        d.qvel[builder.DRIVE_JOINT][0], d.qvel[builder.LOAD_JOINT][0])
    assert (s.tau, s.belt_torque, s.backlash_angle, s.friction_d, s.friction_l) == \
        (p.motor_torque(), p.belt_torque(), p.backlash_angle(), p.friction_drive(), p.friction_load())


@pytest.mark.parametrize("name", MECHANISMS)
def test_belt_and_friction_torques_balance_the_load_disc(name):
    """J_l w_l' = T - c_l w_l - F_l with MuJoCo's own acceleration: the signs and values of the words."""
    p = stepped(MECHANISMS[name])
    lhs = CASE.J_l * p.data.qacc[p.ids.qvel_load]
    rhs = p.belt_torque() - PLANT.c_l * p.load_velocity() - p.friction_load()
    assert abs(p.belt_torque()) > 0.1
    assert lhs == pytest.approx(rhs, rel=1e-6, abs=1e-9)


def test_the_merged_drive_obeys_the_reduced_equation():
    """Merged idler: J_d* w_d' = tau - c_d w_d - F_d - T / g_dl (docs/model.md, drive equation)."""
    p = stepped(MECHANISMS["dead-zone"])
    assert p.twin.idler is IdlerModel.MERGED
    lhs = CASE.J_d_star * p.data.qacc[p.ids.qvel_drive]
    rhs = (p.motor_torque() - PLANT.c_d * p.drive_velocity() - p.friction_drive()
           - p.belt_torque() / PLANT.transmission.g_dl)
    assert lhs == pytest.approx(rhs, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("name", ["full", "rigid-slack", "dead-zone"])
def test_backlash_angle_is_plus_alpha_when_the_drive_pushes_forward(name):
    p = stepped(MECHANISMS[name])
    alpha = PLANT.backlash
    assert p.backlash_angle() == pytest.approx(alpha, abs=0.02 * alpha)
    if p.twin.backlash_model is BacklashModel.SLACK_HINGE:
        assert p.backlash_angle() == -p.data.qpos[p.ids.qpos_slack] / PLANT.transmission.g_il
    back = stepped(MECHANISMS[name], torque=-0.3)
    assert back.backlash_angle() == pytest.approx(-alpha, abs=0.02 * alpha)
    assert stepped(MECHANISMS["none"]).backlash_angle() == 0.0


def test_a_merged_idler_is_drawn_turning_with_the_drive():
    p = stepped(Effects.none())
    p.pose_visuals()
    p.forward()
    quat = p.named.data.xquat[builder.HUB_BODY]
    angle = 2 * math.atan2(quat[3], quat[0])
    assert angle == pytest.approx(math.remainder(p.drive_angle() / PLANT.transmission.g_di, 2 * math.pi))
    assert abs(angle) > 0.1


def test_copy_keeps_the_domain_words():
    p = stepped(Effects())
    c = p.copy()
    assert c.load_angle() == p.load_angle() and c.backlash_angle() == p.backlash_angle()
    assert c.ids == p.ids


def test_encoders_read_whole_counts_below_the_angle():
    q = PLANT.encoder_resolution
    assert q == pytest.approx(2 * math.pi / 16000)
    angles = np.array([-1.0, -q / 3, 0.0, q / 3, 2.5 * q, 1.0])
    read = quantize(angles, q)
    counts = encoder_counts(angles, q)
    np.testing.assert_allclose(read, counts * q)
    assert np.all(read <= angles) and np.all(angles - read < q)
    np.testing.assert_array_equal(counts[1:5], [-1, 0, 0, 2])
    enc = Encoder(PLANT.encoder_counts)
    assert enc.resolution == q and enc.read(1.0) == quantize(1.0, q) and enc.counts(2 * math.pi) == 16000
    with pytest.raises(ParameterError):
        Encoder(0)
    with pytest.raises(ParameterError):
        quantize(1.0, 0.0)


def _expected_ids(model) -> dict[str, int]:
    """The addresses of TwinIds by a second route: MuJoCo's name lookup field by field, -1 where absent."""
    import mujoco

    def joint(name, field):
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        return -1 if jid < 0 else int(getattr(model, field)[jid])

    def actuator(name):
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)

    def act(name):
        aid = actuator(name)
        return -1 if aid < 0 else int(model.actuator_actadr[aid])

    def sensor(name):
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)
        return -1 if sid < 0 else int(model.sensor_adr[sid])

    hub = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, builder.HUB_BODY)
    return dict(
        qpos_drive=joint(builder.DRIVE_JOINT, "jnt_qposadr"), qvel_drive=joint(builder.DRIVE_JOINT, "jnt_dofadr"),
        qpos_load=joint(builder.LOAD_JOINT, "jnt_qposadr"), qvel_load=joint(builder.LOAD_JOINT, "jnt_dofadr"),
        qpos_idler=joint(builder.IDLER_JOINT, "jnt_qposadr"), qvel_idler=joint(builder.IDLER_JOINT, "jnt_dofadr"),
        qpos_slack=joint(builder.SLACK_JOINT, "jnt_qposadr"), qvel_slack=joint(builder.SLACK_JOINT, "jnt_dofadr"),
        ctrl_motor=actuator(builder.MOTOR), force_motor=actuator(builder.MOTOR),
        force_friction_drive=actuator(builder.FRICTION_DRIVE), force_friction_load=actuator(builder.FRICTION_LOAD),
        act_drive=act(builder.FRICTION_DRIVE), act_load=act(builder.FRICTION_LOAD),
        load_belt=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, builder.LOAD_BELT),
        sensor_encoder_drive=sensor(builder.SENSOR_ENCODER_DRIVE),
        sensor_encoder_load=sensor(builder.SENSOR_ENCODER_LOAD),
        hub_mocap=-1 if hub < 0 else int(model.body_mocapid[hub]),
    )


@pytest.mark.parametrize("name", MECHANISMS)
def test_the_ids_are_the_models_addresses_and_minus_one_where_absent(name):
    """Every address of TwinIds is a plain int equal to MuJoCo's own lookup; an absent element is -1."""
    twin = build_twin(plant=PLANT, case=CASE, effects=MECHANISMS[name], physics_timestep=H)
    ids = dataclasses.asdict(TwinPhysics.from_twin(twin).ids)
    assert all(type(v) is int for v in ids.values())
    assert ids == _expected_ids(twin.model)
    effects = MECHANISMS[name]
    absent = {k for k, v in ids.items() if v == -1}
    expected_absent = set()
    if not effects.lugre:
        expected_absent |= {"force_friction_drive", "force_friction_load", "act_drive", "act_load"}
    if twin.idler is IdlerModel.MERGED:
        expected_absent |= {"qpos_idler", "qvel_idler"}
    else:
        expected_absent |= {"hub_mocap"}
    if twin.backlash_model is not BacklashModel.SLACK_HINGE:
        expected_absent |= {"qpos_slack", "qvel_slack"}
    assert absent == expected_absent


def test_the_motor_is_the_models_only_control():
    """The LuGre actuators take no input (``input="none"``): the motor torque is the one control."""
    p = TwinPhysics.from_twin(build_twin(plant=PLANT, case=CASE, effects=Effects(), physics_timestep=H))
    assert (p.mj_model.nu, p.mj_model.na) == (1, 2)
    p.set_motor_torque(0.25)
    assert p.named.data.ctrl[builder.MOTOR] == 0.25 and p.ids.ctrl_motor == 0


def test_a_copy_owns_its_model_unless_asked_to_share():
    """dm_control's copy semantics: a per-run parameter set on a copy does not reach the original."""
    p = TwinPhysics.from_twin(build_twin(plant=PLANT, case=CASE, effects=Effects(), physics_timestep=H))
    k = float(p.model.tendon_stiffness[p.ids.load_belt])
    c = p.copy()
    c.model.tendon_stiffness[c.ids.load_belt] = 2 * k
    assert p.model.tendon_stiffness[p.ids.load_belt] == k
    shared = p.copy(share_model=True)
    shared.model.tendon_stiffness[shared.ids.load_belt] = 3 * k
    assert p.model.tendon_stiffness[p.ids.load_belt] == 3 * k
