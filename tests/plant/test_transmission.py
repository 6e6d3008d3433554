"""The twin at a transmission where the three ratios differ: g_di = 3, g_il = 1.5, g_dl = 4.5.

With the default teeth both stage ratios are 2, so a builder that swapped the
drive-belt and load-belt coefficients, or a physics object that read the
idler-to-load ratio as the drive-to-idler one, would pass every other test.
Here the ratios are written from the tooth counts in this file (not read from
:class:`~twin.scenario.parameters.Transmission`), and each check is exact kinematics, the
twin's linear model entry by entry, or the measured lost motion of the backlash.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
from support.sweeps import run_triangle_sweep

from twin.plant.builder import BacklashModel, IdlerModel, build_twin
from twin.plant.physics import TwinPhysics
from twin.reduced.model import design_model
from twin.scenario import Effects
from twin.scenario.parameters import InertiaBox, PlantParams, Transmission

TEETH = dict(teeth_drive_pinion=12, teeth_idler_bottom=36, teeth_idler_top=24, teeth_load=36)
G_DI, G_IL = 36 / 12, 36 / 24  # drive per idler angle, idler per load angle
G_DL = G_DI * G_IL  # 4.5
PLANT = PlantParams(transmission=Transmission(**TEETH))
CASE = InertiaBox().paper_case()
H = 1e-4
ALPHA = PLANT.backlash

FULL = Effects(lugre=False)  # compliant drive belt, idler inertia, slack hinge
RIGID_SLACK = dataclasses.replace(Effects.none(), idler_inertia=True, physical_backlash=True)
DEAD_ZONE = dataclasses.replace(Effects.none(), physical_backlash=True)
COMPLIANT_ENGAGED = dataclasses.replace(Effects.none(), idler_inertia=True, drive_belt_compliance=True,
                                        belt_damping=True)


def test_the_three_ratios_differ():
    assert len({G_DI, G_IL, G_DL}) == 3
    tr = PLANT.transmission
    assert (tr.g_di, tr.g_il, tr.g_dl) == (G_DI, G_IL, G_DL)


def _twin(effects):
    return build_twin(plant=PLANT, case=CASE, effects=effects, physics_timestep=H, scene=False)


def _tendon_length(m, d, name):
    return float(d.ten_length[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, name)])


@pytest.mark.parametrize("effects", [FULL, RIGID_SLACK, COMPLIANT_ENGAGED],
                         ids=["slack-compliant", "slack-rigid", "engaged-compliant"])
def test_belt_stretches_are_the_tooth_ratio_kinematics(effects):
    """Drive belt ``theta_d/g_di - theta_i``; load belt ``(theta_i + s)/g_il - theta_l`` (1e-12 rad)."""
    twin = _twin(effects)
    physics = TwinPhysics.from_twin(twin)
    m, d, ids = physics.mj_model, physics.mj_data, physics.ids
    theta_d, theta_i, slack, theta_l = 0.7, -0.3, 0.011, 0.25
    d.qpos[ids.qpos_drive], d.qpos[ids.qpos_idler], d.qpos[ids.qpos_load] = theta_d, theta_i, theta_l
    if ids.qpos_slack >= 0:
        d.qpos[ids.qpos_slack] = slack
    else:
        slack = 0.0
    mujoco.mj_forward(m, d)
    assert _tendon_length(m, d, "drive_belt") == pytest.approx(theta_d / G_DI - theta_i, abs=1e-12)
    assert _tendon_length(m, d, "load_belt") == pytest.approx((theta_i + slack) / G_IL - theta_l, abs=1e-12)
    assert physics.idler_angle() == theta_i


def test_merged_idler_turns_at_the_drive_over_g_di_and_the_load_belt_spans_g_dl():
    twin = _twin(DEAD_ZONE)
    assert twin.idler is IdlerModel.MERGED and twin.backlash_model is BacklashModel.DEAD_ZONE
    physics = TwinPhysics.from_twin(twin)
    m, d, ids = physics.mj_model, physics.mj_data, physics.ids
    d.qpos[ids.qpos_drive], d.qpos[ids.qpos_load] = 0.9, 0.1
    mujoco.mj_forward(m, d)
    assert physics.idler_angle() == pytest.approx(0.9 / G_DI, rel=1e-14)
    assert _tendon_length(m, d, "load_belt") == pytest.approx(0.9 / G_DL - 0.1, abs=1e-12)
    physics.pose_visuals()
    half = 0.5 * 0.9 / G_DI
    np.testing.assert_allclose(d.mocap_quat[ids.hub_mocap], [np.cos(half), 0, 0, np.sin(half)], atol=1e-14)


@pytest.mark.parametrize("effects", [FULL, RIGID_SLACK], ids=["compliant", "rigid"])
def test_slack_hinge_gap_is_alpha_at_the_load(effects):
    """The hinge's range is ``alpha g_il`` at the idler; at its stops the gap position reads ``-+alpha``."""
    twin = _twin(effects)
    physics = TwinPhysics.from_twin(twin)
    m, d, ids = physics.mj_model, physics.mj_data, physics.ids
    slack_joint = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "slack")
    np.testing.assert_allclose(m.jnt_range[slack_joint], [-ALPHA * G_IL, ALPHA * G_IL], rtol=1e-14)
    assert twin.idler_backlash == pytest.approx(ALPHA * G_IL, rel=1e-14)
    for stop in (-1.0, 1.0):
        d.qpos[ids.qpos_slack] = stop * ALPHA * G_IL
        mujoco.mj_forward(m, d)
        assert physics.backlash_angle() == pytest.approx(-stop * ALPHA, rel=1e-12)
        # with the drive, idler and load at zero the load belt is stretched by the whole half gap
        assert _tendon_length(m, d, "load_belt") == pytest.approx(stop * ALPHA, rel=1e-12)


def _linear_twin(model):
    """``M q'' + D q' + K q = B u`` of the twin about rest, from MuJoCo's own fields.

    Mass matrix from ``mj_fullM``; stiffness and damping column by column from
    the passive forces at a unit displacement / velocity (the springs are linear
    at an engaged transmission); dof order of the model.
    """
    d = mujoco.MjData(model)
    nv = model.nv
    mujoco.mj_forward(model, d)
    M = np.zeros((nv, nv))
    mujoco.mj_fullM(model, d, M)
    K, D = np.zeros((nv, nv)), np.zeros((nv, nv))
    for j in range(nv):
        for matrix, field in ((K, "qpos"), (D, "qvel")):
            mujoco.mj_resetData(model, d)
            getattr(d, field)[model.jnt_qposadr[j] if field == "qpos" else j] = 1e-3
            mujoco.mj_forward(model, d)
            matrix[:, j] = -d.qfrc_passive / 1e-3
    return M, D, K


def test_compliant_twin_linear_model_entry_by_entry():
    """Stiffness, damping and mass of [drive, idler, load] from the tooth ratios (rel 1e-9)."""
    twin = _twin(COMPLIANT_ENGAGED)
    assert twin.idler is IdlerModel.COMPLIANT and twin.backlash_model is BacklashModel.ENGAGED
    physics = TwinPhysics.from_twin(twin)
    ids, m = physics.ids, physics.mj_model
    assert m.nv == 3
    order = [ids.qvel_drive, ids.qvel_idler, ids.qvel_load]
    M, D, K = (x[np.ix_(order, order)] for x in _linear_twin(m))
    # belt stretches as rows over [theta_d, theta_i, theta_l]
    drive_belt = np.array([1 / G_DI, -1.0, 0.0])
    load_belt = np.array([0.0, 1 / G_IL, -1.0])
    p = PLANT
    K_ref = p.K_drive_belt * np.outer(drive_belt, drive_belt) + p.K_L * np.outer(load_belt, load_belt)
    D_ref = (p.c_drive_belt * np.outer(drive_belt, drive_belt) + p.c_belt * np.outer(load_belt, load_belt)
             + np.diag([p.c_d, 0.0, p.c_l]))
    J_idler = p.J_idler_bottom + p.J_idler_backlash + p.J_idler_top
    M_ref = np.diag([CASE.J_d_star - J_idler / G_DI**2, J_idler, CASE.J_l])
    for got, ref in ((K, K_ref), (D, D_ref), (M, M_ref)):
        np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())


def test_consistent_twin_is_the_design_model_at_g_dl_entry_by_entry():
    """Effects off: the twin's ``M^-1 K``, ``M^-1 D`` are the design model's A rows, with g = 4.5."""
    twin = _twin(Effects.none())
    physics = TwinPhysics.from_twin(twin)
    ids, m = physics.ids, physics.mj_model
    order = [ids.qvel_drive, ids.qvel_load]
    M, D, K = (x[np.ix_(order, order)] for x in _linear_twin(m))
    Jd, Jl, k, g = CASE.J_d_star, CASE.J_l, PLANT.K_L, G_DL
    stiffness_rows = np.array([[-k / (g * g * Jd), k / (g * Jd)], [k / (g * Jl), -k / Jl]])
    damping_rows = np.diag([-PLANT.c_d / Jd, -PLANT.c_l / Jl])
    np.testing.assert_allclose(-np.linalg.solve(M, K), stiffness_rows, rtol=1e-9)
    np.testing.assert_allclose(-np.linalg.solve(M, D), damping_rows, rtol=1e-9, atol=1e-9)
    A = design_model(PLANT, Jd, Jl, friction_states=False).A
    np.testing.assert_allclose(A[2:, :2], stiffness_rows, rtol=1e-12)
    np.testing.assert_allclose(A[2:, 2:], damping_rows, rtol=1e-12, atol=0)


def test_slow_sweep_lost_motion_is_two_alpha_at_the_load():
    """Drive 0 -> +0.2 -> -0.2 -> +0.2 rad at 0.1 rad/s: theta_l against theta_d / 4.5 opens 2 alpha (5 %)."""
    twin = _twin(FULL)
    physics = TwinPhysics.from_twin(twin)
    width = run_triangle_sweep(physics, speed=0.1, amplitude=0.2, ratio=G_DL, physics_step=H)
    assert width == pytest.approx(2 * ALPHA, rel=0.05)
