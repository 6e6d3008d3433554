"""Measured backlash of the twin: lost motion 2 alpha, and the slack within its backlash plus the penetration."""

from __future__ import annotations

import dataclasses
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from support.sweeps import run_triangle_sweep  # noqa: E402

from twin.errors import ParameterError  # noqa: E402
from twin.plant.builder import BacklashModel, build_twin, backlash_penetration_bound  # noqa: E402
from twin.plant.physics import TwinPhysics  # noqa: E402
from twin.scenario import Effects  # noqa: E402
from twin.scenario.parameters import InertiaBox, PlantParams  # noqa: E402

PLANT = PlantParams()
BOX = InertiaBox()
H = 1e-4
ALPHA = PLANT.backlash
G_DL = PLANT.transmission.g_dl


@dataclasses.dataclass(frozen=True)
class Sweep:
    lost_motion: float  # hysteresis width of theta_l over theta_d/g_dl at theta_d = 0, rad
    overshoot: float  # largest |backlash_angle| - alpha seen, rad (load side)
    slack_speed: float  # largest |slack velocity|, rad/s (idler side)
    contact_torque: float  # largest |belt torque| / g_il, N m


def sweep(effects: Effects, *, case=BOX.paper_case(), speed=0.1, amplitude=0.2) -> Sweep:
    """Drive 0 -> +A -> -A -> +A (rad at the drive) at ``speed`` under a 1 kHz PD on the motor.

    Friction off (LuGre on the load would add 2 F_c / K_L = 0.012 rad of belt
    stretch to the width, as it does on a real machine); at 0.1 rad/s the viscous
    belt stretch 2 c_l omega_l / K_L adds 0.7 % of 2 alpha.
    """
    twin = build_twin(plant=PLANT, case=case, effects=effects, physics_timestep=H, scene=False)
    physics = TwinPhysics.from_twin(twin)
    d, ids = physics.mj_data, physics.ids
    peaks = {"overshoot": 0.0, "slack_speed": 0.0, "contact": 0.0}

    def record():
        peaks["overshoot"] = max(peaks["overshoot"], abs(physics.backlash_angle()) - ALPHA)
        peaks["contact"] = max(peaks["contact"], abs(physics.belt_torque()) / PLANT.transmission.g_il)
        if ids.qvel_slack >= 0:
            peaks["slack_speed"] = max(peaks["slack_speed"], abs(d.qvel[ids.qvel_slack]))

    width = run_triangle_sweep(physics, speed=speed, amplitude=amplitude, ratio=G_DL, physics_step=H,
                               on_step=record)
    return Sweep(width, peaks["overshoot"], peaks["slack_speed"], peaks["contact"])


SLACK = Effects(lugre=False)  # the full twin: idler inertia, compliant drive belt, slack hinge
RIGID_SLACK = dataclasses.replace(Effects.none(), idler_inertia=True, physical_backlash=True)
DEAD_ZONE = dataclasses.replace(Effects.none(), physical_backlash=True)


@pytest.mark.parametrize("effects, case", [
    (SLACK, BOX.paper_case()), (SLACK, BOX.vertices()[3]), (RIGID_SLACK, BOX.paper_case()),
    (DEAD_ZONE, BOX.paper_case()),
], ids=["slack-nominal", "slack-vertex4", "rigid-drive-belt", "dead-zone"])
def test_slow_sweep_shows_a_lost_motion_of_two_alpha(effects, case):
    s = sweep(effects, case=case)
    assert s.lost_motion == pytest.approx(2 * ALPHA, rel=0.05)


@pytest.mark.parametrize("effects", [SLACK, RIGID_SLACK], ids=["compliant", "rigid"])
def test_the_slack_stays_in_its_gap_within_the_documented_penetration(effects):
    s = sweep(effects)
    bound = backlash_penetration_bound(plant=PLANT, impact_speed=s.slack_speed, contact_torque=s.contact_torque)
    assert s.overshoot <= bound
    assert bound < 0.01 * ALPHA  # slow sweep: the contact is hard on the gap's scale


def test_impacts_under_random_torque_stay_within_the_documented_penetration():
    """Full twin, a new random torque within the limit every ms for 1 s: many impacts."""
    twin = build_twin(plant=PLANT, case=BOX.paper_case(), effects=Effects(), physics_timestep=H, scene=False)
    assert twin.backlash_model is BacklashModel.SLACK_HINGE
    physics = TwinPhysics.from_twin(twin)
    m, d, ids = physics.mj_model, physics.mj_data, physics.ids
    gap = twin.idler_backlash
    overshoot = speed = contact = 0.0
    engaged_changes, side = 0, 0
    for u in np.random.default_rng(11).uniform(-PLANT.torque_limit, PLANT.torque_limit, size=1000):
        d.ctrl[ids.ctrl_motor] = u
        for _ in range(10):
            mujoco.mj_step(m, d)
            q = d.qpos[ids.qpos_slack]
            overshoot = max(overshoot, abs(q) - gap)
            speed = max(speed, abs(d.qvel[ids.qvel_slack]))
            contact = max(contact, abs(physics.belt_torque()) / PLANT.transmission.g_il)
            now = int(np.sign(q)) if abs(q) > 0.99 * gap else 0
            if now and now != side:
                engaged_changes, side = engaged_changes + 1, now
    assert physics.warnings() == 0
    assert engaged_changes >= 4  # the gap was crossed back and forth: real impacts
    bound = backlash_penetration_bound(plant=PLANT, impact_speed=speed, contact_torque=contact)
    assert overshoot / PLANT.transmission.g_il <= bound


def _slack_hinge_alone(restitution: float, h: float, integrator: str = "implicitfast"):
    """``(twin, model, data, ids)`` of the twin with its belts, viscous friction and LuGre removed."""
    plant = dataclasses.replace(PLANT, backlash_restitution=restitution)
    twin = build_twin(plant=plant, case=BOX.paper_case(), effects=Effects(lugre=False), physics_timestep=h,
                      integrator=integrator, scene=False)
    m = twin.model
    m.tendon_stiffness[:] = 0.0
    m.tendon_damping[:] = 0.0
    m.dof_damping[:] = 0.0
    return twin, m, mujoco.MjData(m), TwinPhysics.from_twin(twin).ids


def _free_impact(restitution: float, h: float, integrator: str = "implicitfast", v0: float = 1.0,
                 phase: float = 0.5) -> float:
    """The restitution measured on the twin's slack hinge: belts, viscous friction and LuGre removed.

    The 36-tooth pulley starts ``phase`` of a step's travel before its stop at
    ``v0`` relative to the hub; nothing else acts, so after the contact the
    relative speed is constant: ``e = -v_after / v0``.
    """
    twin, m, d, ids = _slack_hinge_alone(restitution, h, integrator)
    d.qpos[ids.qpos_slack] = twin.idler_backlash - phase * v0 * h
    d.qvel[ids.qvel_slack] = v0
    mujoco.mj_step(m, d, nstep=round(0.01 / h))  # the contact lasts about 2 tc = 1 ms
    return -float(d.qvel[ids.qvel_slack]) / v0


def _free_stop(restitution: float, h: float, *, v0: float, torque: float, seconds: float):
    """The slack hinge alone (belts, viscous friction and LuGre removed, as in :func:`_free_impact`): the
    36-tooth pulley at its stop (``v0 > 0``: half a step before it, closing at ``v0`` rad/s), ``torque`` N m
    between the two idler pulleys. Returns the penetration beyond the stop at every step (idler side, rad)
    and the largest relative speed of the pulleys (rad/s)."""
    twin, m, d, ids = _slack_hinge_alone(restitution, h)
    idler_backlash = twin.idler_backlash
    d.qpos[ids.qpos_slack] = idler_backlash - 0.5 * v0 * h
    d.qvel[ids.qvel_slack] = v0
    d.qfrc_applied[ids.qvel_slack] = torque  # a joint's force: equal and opposite on its two bodies
    penetration, speed = np.empty(round(seconds / h)), 0.0
    for k in range(penetration.size):
        mujoco.mj_step(m, d)
        penetration[k] = d.qpos[ids.qpos_slack] - idler_backlash
        speed = max(speed, abs(float(d.qvel[ids.qvel_slack])))
    return penetration, speed


def test_the_penetration_bound_is_the_measured_penetration_of_a_free_impact_and_of_a_pressed_stop():
    """The bound's two parts, each alone on the default (critically damped) stop: a free impact at 1 rad/s
    reaches the impact part ``v tc / e`` (measured 0.983 of it at 1e-5 s), a torque of 0.01 N m pressing the
    stop settles at the resting part ``(1 - d) T_c (1/J_top + 1/J_hub) tc^2`` (measured 1 - 3e-9 of it); and
    with the measured closing speed and torque the whole bound holds over the pressed stop's transient.
    A bound 3 times too large, or one that drops the idler-to-load ratio, fails."""
    g_il = PLANT.transmission.g_il
    h = 1e-5
    impact, _ = _free_stop(PLANT.backlash_restitution, h, v0=1.0, torque=0.0, seconds=0.003)
    bound = backlash_penetration_bound(plant=PLANT, impact_speed=1.0, contact_torque=1e-12)
    measured = impact.max() / g_il  # load side, the bound's unit
    assert 0.95 * bound <= measured <= bound
    assert bound == pytest.approx(PLANT.backlash_timeconst / np.e / g_il, rel=1e-6)  # the resting part is nil
    pressed, speed = _free_stop(PLANT.backlash_restitution, h, v0=0.0, torque=0.01, seconds=0.02)
    resting = backlash_penetration_bound(plant=PLANT, impact_speed=1e-12, contact_torque=0.01)
    assert pressed[-1] / g_il == pytest.approx(resting, rel=1e-4)  # settled: 40 time constants
    assert pressed.max() / g_il <= backlash_penetration_bound(plant=PLANT, impact_speed=speed, contact_torque=0.01)


@pytest.mark.parametrize("e", [0.5, 0.05])
def test_the_penetration_bound_of_a_stop_that_is_not_critically_damped_holds_within_its_stated_slack(e):
    """Away from critical damping the impact part is ``v tc`` (no closed form used): it holds, and the free
    impact reaches a stated share of it (0.18 at e = 0.5, 0.43 at e = 0.05, measured at 1e-5 s)."""
    plant = dataclasses.replace(PLANT, backlash_restitution=e)
    impact, _ = _free_stop(e, 1e-5, v0=1.0, torque=0.0, seconds=0.003)
    bound = backlash_penetration_bound(plant=plant, impact_speed=1.0, contact_torque=1e-12)
    measured = impact.max() / PLANT.transmission.g_il
    assert {0.5: 0.17, 0.05: 0.41}[e] * bound <= measured <= bound


@pytest.mark.parametrize("e", [PLANT.backlash_restitution, 0.5, 0.05])
def test_the_stop_has_the_restitution_of_its_parameter(e):
    """At h = tc/500 the measured restitution is the parameter's (twin.plant.contact's closed form) to 0.002."""
    assert _free_impact(e, 1e-6) == pytest.approx(e, abs=2e-3)


def test_the_default_stop_is_nearly_plastic_and_its_restitution_depends_on_where_the_impact_falls():
    """At 1e-4 s (h = tc/5) the measured restitution of the 0.135 stop depends on the impact's phase in its
    step: 0.091 to 0.145 over ten phases (mean 0.117), against 0.131 to 0.140 at 1e-5 s (assets/README.md)."""
    e = PLANT.backlash_restitution
    assert e == pytest.approx(np.exp(-2.0), rel=1e-12)
    fine = [_free_impact(e, 1e-5, phase=p) for p in np.linspace(0.05, 0.95, 4)]
    coarse = [_free_impact(e, H, phase=p) for p in np.linspace(0.05, 0.95, 10)]
    assert max(abs(x - e) for x in fine) < 0.04 * e
    assert 0.6 * e < min(coarse) and max(coarse) < 1.2 * e
    assert np.mean(coarse) == pytest.approx(e, rel=0.15)
    assert np.ptp(coarse) > 5 * np.ptp(fine)  # first order in the step: the spread shrinks with h


@pytest.mark.parametrize("effects", [Effects(), DEAD_ZONE], ids=["slack-hinge", "dead-zone"])
def test_no_torque_is_transmitted_inside_the_gap(effects):
    """Random torque, every step: inside the backlash the stop (slack hinge) and the belt (dead zone) carry nothing."""
    twin = build_twin(plant=PLANT, case=BOX.paper_case(), effects=effects, physics_timestep=H, scene=False)
    physics = TwinPhysics.from_twin(twin)
    m, d, ids = physics.mj_model, physics.mj_data, physics.ids
    inside = 0
    for u in np.random.default_rng(5).uniform(-PLANT.torque_limit, PLANT.torque_limit, size=300):
        d.ctrl[ids.ctrl_motor] = u
        for _ in range(10):
            mujoco.mj_step(m, d)
            mujoco.mj_forward(m, d)  # forces of the state just reached
            if twin.backlash_model is BacklashModel.SLACK_HINGE:
                if abs(d.qpos[ids.qpos_slack]) < twin.idler_backlash:
                    inside += 1
                    limit = d.efc_type == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT
                    assert not np.any(d.efc_force[:d.nefc][limit[:d.nefc]])
            elif abs(d.ten_length[ids.load_belt]) < ALPHA:
                inside += 1
                assert physics.belt_torque() == 0.0
    assert inside > 300  # the gap was crossed


def test_the_dead_zone_refuses_a_belt_damper():
    """Inside the gap the belt transmits nothing; MuJoCo's tendon damper would act there (up to 0.06 N m)."""
    with pytest.raises(ParameterError, match="effects.belt_damping"):
        build_twin(plant=PLANT, case=BOX.paper_case(), effects=dataclasses.replace(DEAD_ZONE, belt_damping=True),
                   physics_timestep=H, scene=False)


def test_the_resting_part_of_the_bound_is_the_pressed_stop_off_critical_damping():
    """``(1 - d) a_u (tc zeta)^2`` at e = 0.3 (``zeta`` = 0.497): the pressed stop settles at it (measured 1 - 5e-9
    of it at 1e-5 s), as at ``zeta`` = 1 (the test above). A bound written with ``tc / zeta`` would be
    ``zeta^-4`` = 16 times larger, which the critically damped test cannot see. (At e = 0.5 and above this
    stop at 1e-5 s chatters on instead of settling, its penetration swinging up to 5 times the resting part;
    the whole bound, with the measured relative speed, still holds there.)"""
    from twin.plant import contact

    e = 0.3
    plant = dataclasses.replace(PLANT, backlash_restitution=e)
    assert contact.dampratio(e) == pytest.approx(0.4972, rel=1e-3)
    pressed, _ = _free_stop(e, 1e-5, v0=0.0, torque=0.01, seconds=0.03)
    resting = backlash_penetration_bound(plant=plant, impact_speed=1e-12, contact_torque=0.01)
    assert pressed[-1] / PLANT.transmission.g_il == pytest.approx(resting, rel=1e-6)


@pytest.mark.parametrize("kw, name", [(dict(impact_speed=0.0, contact_torque=1.0), "impact_speed"),
                                      (dict(impact_speed=1.0, contact_torque=-1.0), "contact_torque")])
def test_the_bound_refuses_a_speed_or_torque_that_is_not_positive_by_name(kw, name):
    with pytest.raises(ParameterError) as err:
        backlash_penetration_bound(plant=PLANT, **kw)
    assert err.value.name == name and str(err.value).startswith(f"{name} = ")
