"""The twin's MJCF and builder: names, element order, nominal values, parameters, effects, refusals."""

from __future__ import annotations

import dataclasses
import itertools
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from twin.errors import ParameterError
from twin.plant import builder
from twin.plant.assets import asset_path
from twin.plant.builder import BacklashModel, IdlerModel, build_twin, mechanism
from twin.plant.contact import restitution
from twin.plant.physics import twin_ids
from twin.scenario import Effects
from twin.scenario.parameters import InertiaBox, InertiaCase, LuGre, PlantParams

PLANT = PlantParams()
BOX = InertiaBox()
H = 1e-4
PHYSICAL = ("idler_inertia", "drive_belt_compliance", "belt_damping", "physical_backlash", "lugre",
            "torque_saturation")

# every kind of named MJCF element with the model's count of it
_NAMED = (
    (mujoco.mjtObj.mjOBJ_BODY, "nbody"), (mujoco.mjtObj.mjOBJ_JOINT, "njnt"),
    (mujoco.mjtObj.mjOBJ_GEOM, "ngeom"), (mujoco.mjtObj.mjOBJ_SITE, "nsite"),
    (mujoco.mjtObj.mjOBJ_CAMERA, "ncam"), (mujoco.mjtObj.mjOBJ_LIGHT, "nlight"),
    (mujoco.mjtObj.mjOBJ_MATERIAL, "nmat"), (mujoco.mjtObj.mjOBJ_TEXTURE, "ntex"),
    (mujoco.mjtObj.mjOBJ_MESH, "nmesh"), (mujoco.mjtObj.mjOBJ_TENDON, "ntendon"),
    (mujoco.mjtObj.mjOBJ_ACTUATOR, "nactuator"), (mujoco.mjtObj.mjOBJ_SENSOR, "nsensor"),
    (mujoco.mjtObj.mjOBJ_EQUALITY, "neq"), (mujoco.mjtObj.mjOBJ_KEY, "nkey"),
)


def valid_effects():
    """Every combination of the six physical switches the builder accepts."""
    out = []
    for bits in itertools.product((False, True), repeat=len(PHYSICAL)):
        e = dataclasses.replace(Effects.none(), **dict(zip(PHYSICAL, bits)))
        refused = ((e.drive_belt_compliance and not e.idler_inertia)  # a massless idler between two belts
                   or (e.physical_backlash and not e.idler_inertia and e.belt_damping))  # a damper in the dead zone
        if not refused:
            out.append(e)
    return out


def tendon(model: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, name)


def unnamed(model: mujoco.MjModel) -> list[str]:
    missing = []
    for obj, count in _NAMED:
        n = getattr(model, count)
        first = 1 if obj == mujoco.mjtObj.mjOBJ_BODY else 0  # body 0 is the world
        for i in range(first, n):
            if not mujoco.mj_id2name(model, obj, i):
                missing.append(f"{obj.name}[{i}]")
    return missing


@pytest.mark.parametrize("effects", [Effects(), Effects.none()], ids=["all", "none"])
def test_every_element_is_named(effects):
    twin = build_twin(plant=PLANT, case=BOX.paper_case(), effects=effects, physics_timestep=H)
    assert unnamed(twin.model) == []
    for path in ("scene.xml", "belt_drive.xml"):
        assert unnamed(mujoco.MjModel.from_xml_path(str(asset_path(path)))) == []


def test_mechanism_file_follows_the_menagerie_element_order():
    root = ET.parse(asset_path("belt_drive.xml")).getroot()
    order = ["compiler", "option", "default", "asset", "worldbody", "tendon", "equality",
             "actuator", "sensor", "keyframe"]
    assert [child.tag for child in root] == order
    scene = ET.parse(asset_path("scene.xml")).getroot()
    assert scene[0].tag == "include" and scene[0].get("file") == "belt_drive.xml"
    assert len(scene.findall("./worldbody/camera")) >= 2
    assert scene.findall("./worldbody/light") and scene.findall("./worldbody/geom[@type='plane']")


def test_the_xml_alone_carries_the_nominal_values():
    """The files load on their own, with the numbers the builder writes for the nominal case."""
    xml = mujoco.MjModel.from_xml_path(str(asset_path("belt_drive.xml")))
    built = build_twin(plant=PLANT, case=BOX.paper_case(), effects=Effects(), physics_timestep=H,
                       scene=False).model
    for field in ("body_inertia", "body_mass", "tendon_stiffness", "tendon_damping",
                  "tendon_lengthspring", "jnt_range", "jnt_solref", "jnt_solimp", "dof_damping",
                  "actuator_dynprm", "actuator_gainprm", "actuator_biasprm", "actuator_forcerange",
                  "actuator_forcelimited", "wrap_prm"):
        np.testing.assert_allclose(getattr(xml, field), getattr(built, field), rtol=1e-4,
                                   atol=1e-12, err_msg=field)
    assert xml.opt.timestep == built.opt.timestep == H
    assert (xml.nq, xml.na, xml.nu) == (built.nq, built.na, built.nu) == (4, 2, 1)


def stored_energy(m: mujoco.MjModel, d: mujoco.MjData) -> float:
    """Kinetic ``v' M v / 2`` plus the belts' spring energy ``K (L - clip(L, dead band))^2 / 2`` (J).

    Written from the model's mass matrix and tendon fields, not from MuJoCo's
    energy routines. The LuGre bristles' ``sigma0 z^2 / 2`` and the contact's
    penetration energy are left out: both are >= 0, so leaving them out only
    makes the passivity bound below stricter for the rest.
    """
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    energy = 0.5 * float(d.qvel @ M @ d.qvel)
    for i in range(m.ntendon):
        lo, hi = m.tendon_lengthspring[i]
        L = d.ten_length[i]
        energy += 0.5 * m.tendon_stiffness[i] * (L - min(max(L, lo), hi)) ** 2
    return energy


@pytest.mark.parametrize("effects", valid_effects(),
                         ids=lambda e: "".join("1" if getattr(e, n) else "0" for n in PHYSICAL))
def test_the_scene_under_random_torque_is_passive(effects):
    """A second of random torque (new every ms): the energy stored never exceeds the motor's work.

    Every element other than the motor (viscous and belt damping, LuGre, the
    backlash contact) dissipates, so at all times ``E(t) <= W(t)`` with
    ``W = sum tau_k (theta_d(t_k+1) - theta_d(t_k))``, exact for a torque held over
    each millisecond. Tolerance 1e-6 of the largest work (measured: ``E - W`` at
    most -2.6e-5 of it over the 48 combinations, i.e. always below). The load also must move:
    ``|theta_l|`` passes 0.05 rad. With the saturation on, the applied torque stays
    within the limit.
    """
    twin = build_twin(plant=PLANT, case=BOX.case("vertex4"), effects=effects, physics_timestep=H)
    m = twin.model
    d = mujoco.MjData(m)
    ctrl = np.random.default_rng(20240).uniform(-0.6, 0.6, size=1000)  # a new torque every 1 ms
    ids = twin_ids(m)
    work, worst, work_max, load_max, torque_max = 0.0, -np.inf, 0.0, 0.0, 0.0
    for u in ctrl:
        d.ctrl[ids.ctrl_motor] = u
        before = d.qpos[ids.qpos_drive]
        mujoco.mj_step(m, d, 10)
        mujoco.mj_forward(m, d)  # tendon lengths and the applied torque at the new state
        tau = d.actuator_force[ids.force_motor]
        work += tau * (d.qpos[ids.qpos_drive] - before)
        worst = max(worst, stored_energy(m, d) - work)
        work_max = max(work_max, work)
        load_max = max(load_max, abs(d.qpos[ids.qpos_load]))
        torque_max = max(torque_max, abs(tau))
    assert d.time == pytest.approx(1.0)
    assert [w.number for w in d.warning] == [0] * len(d.warning)
    assert work_max > 0.0 and worst <= 1e-6 * work_max, (worst, work_max)
    assert load_max > 0.05
    if effects.torque_saturation:
        assert torque_max <= PLANT.torque_limit
    else:
        assert torque_max > PLANT.torque_limit  # the random torque reaches 0.6 N m


def test_effects_select_the_mechanisms():
    n = Effects.none()
    def pair(**on):
        chosen = mechanism(dataclasses.replace(n, **on))
        return chosen.idler, chosen.backlash_model

    assert pair() == (IdlerModel.MERGED, BacklashModel.ENGAGED)
    assert pair(**{f: True for f in PHYSICAL}) == (IdlerModel.COMPLIANT, BacklashModel.SLACK_HINGE)
    assert pair(physical_backlash=True) == (IdlerModel.MERGED, BacklashModel.DEAD_ZONE)
    assert pair(physical_backlash=True, idler_inertia=True) == (IdlerModel.RIGID, BacklashModel.SLACK_HINGE)
    assert pair(idler_inertia=True) == (IdlerModel.MERGED, BacklashModel.ENGAGED)
    assert pair(idler_inertia=True, drive_belt_compliance=True) == \
        (IdlerModel.COMPLIANT, BacklashModel.ENGAGED)
    with pytest.raises(ParameterError) as err:
        mechanism(dataclasses.replace(n, drive_belt_compliance=True))
    assert err.value.name == "effects.drive_belt_compliance"


def test_each_mechanism_is_in_the_compiled_model():
    m_all = build_twin(plant=PLANT, case=BOX.paper_case(), effects=Effects(), physics_timestep=H).model
    m_none = build_twin(plant=PLANT, case=BOX.paper_case(), effects=Effects.none(), physics_timestep=H).model
    rigid = build_twin(plant=PLANT, case=BOX.paper_case(), physics_timestep=H, effects=dataclasses.replace(
        Effects.none(), idler_inertia=True, physical_backlash=True)).model
    dead = build_twin(plant=PLANT, case=BOX.paper_case(), physics_timestep=H, effects=dataclasses.replace(
        Effects.none(), physical_backlash=True)).model
    # all on: 4 hinges, 2 bristles, the slack limited to +-alpha g_il, no equality
    assert (m_all.nq, m_all.na, m_all.neq) == (4, 2, 0)
    slack = m_all.joint(builder.SLACK_JOINT)
    np.testing.assert_allclose(slack.range, [-0.042, 0.042])
    assert slack.limited[0] == 1
    assert m_all.tendon_stiffness[tendon(m_all, builder.DRIVE_BELT)] == PLANT.K_drive_belt
    # none: drive and load only, the load belt on theta_d/g_dl - theta_l, no friction actuator
    assert (m_none.nq, m_none.na, m_none.nu, m_none.ntendon) == (2, 0, 1, 1)
    np.testing.assert_allclose(m_none.wrap_prm[m_none.tendon_adr[0]:][:2], [0.25, -1.0])
    assert m_none.actuator_forcelimited[0] == 0
    np.testing.assert_allclose(m_none.body(builder.DRIVE_BODY).inertia[2], BOX.paper_case().J_d_star)
    # rigid idler with slack: the equality holds the drive belt, which has no stiffness
    assert (rigid.nq, rigid.neq, rigid.eq_active0[0]) == (4, 1, 1)
    assert rigid.tendon_stiffness[tendon(rigid, builder.DRIVE_BELT)] == 0
    # massless idler with backlash: the reduced model's dead band on the load belt
    np.testing.assert_allclose(dead.tendon_lengthspring[tendon(dead, builder.LOAD_BELT)],
                               [-PLANT.backlash, PLANT.backlash])
    assert dead.nq == 2


def test_parameter_changes_reach_the_compiled_model():
    plant = dataclasses.replace(
        PLANT, K_L=5.5, c_belt=0.03, K_drive_belt=150.0, c_d=0.007, c_l=0.02, backlash=0.01,
        backlash_timeconst=8e-4, backlash_restitution=0.2, backlash_impedance=0.95, torque_limit=0.3,
        lugre_drive=LuGre(sigma0=12.0, sigma1=0.02, coulomb=0.011, static=0.02, stribeck_velocity=0.03),
    )
    case = InertiaCase("probe", 7e-4, 8e-3)
    m = build_twin(plant=plant, case=case, effects=Effects(), physics_timestep=2e-4).model
    assert m.opt.timestep == 2e-4
    load, drive = tendon(m, builder.LOAD_BELT), tendon(m, builder.DRIVE_BELT)
    assert (m.tendon_stiffness[load], m.tendon_damping[load]) == (5.5, 0.03)
    assert m.tendon_stiffness[drive] == 150.0
    np.testing.assert_allclose(m.joint(builder.DRIVE_JOINT).damping, [0.007])
    np.testing.assert_allclose(m.joint(builder.LOAD_JOINT).damping, [0.02])
    np.testing.assert_allclose(m.joint(builder.SLACK_JOINT).range, [-0.02, 0.02])
    tc, zeta = m.joint(builder.SLACK_JOINT).solref
    assert tc == 8e-4 and restitution(zeta) == pytest.approx(0.2, rel=1e-9)  # measured in MuJoCo: test_twin_backlash
    np.testing.assert_allclose(m.joint(builder.SLACK_JOINT).solimp[:2], [0.95, 0.95])
    np.testing.assert_allclose(m.actuator(builder.MOTOR).forcerange, [-0.3, 0.3])
    np.testing.assert_allclose(m.body(builder.LOAD_BODY).inertia[2], 8e-3)
    np.testing.assert_allclose(m.body(builder.DRIVE_BODY).inertia[2], 7e-4 - PLANT.J_idler_reflected)
    f = m.actuator(builder.FRICTION_DRIVE)
    np.testing.assert_allclose(f.dynprm[5:7], [12.0, 0.02])
    np.testing.assert_allclose(f.biasprm[3:6], [0.011, 0.02, 0.03])
    np.testing.assert_allclose(m.actuator(builder.FRICTION_LOAD).biasprm[3:6], [0.05, 0.07, 0.02])
    # tooth counts reach the tendon coefficients
    teeth = dataclasses.replace(PLANT, transmission=dataclasses.replace(
        PLANT.transmission, teeth_load=108))  # g_il = 3
    mt = build_twin(plant=teeth, case=BOX.paper_case(), effects=Effects(), physics_timestep=H).model
    t = tendon(mt, builder.LOAD_BELT)
    adr, num = mt.tendon_adr[t], mt.tendon_num[t]
    np.testing.assert_allclose(mt.wrap_prm[adr:adr + num], [1 / 3, 1 / 3, -1.0])
    np.testing.assert_allclose(mt.joint(builder.SLACK_JOINT).range, [-0.063, 0.063])


def test_the_torque_limit_is_enforced_and_switchable():
    for saturation, expected in ((True, PLANT.torque_limit), (False, 5.0)):
        effects = dataclasses.replace(Effects.none(), torque_saturation=saturation)
        m = build_twin(plant=PLANT, case=BOX.paper_case(), effects=effects, physics_timestep=H).model
        d = mujoco.MjData(m)
        ids = twin_ids(m)
        for command in (5.0, -5.0):
            d.ctrl[ids.ctrl_motor] = command
            mujoco.mj_step(m, d)
            assert d.actuator_force[ids.force_motor] == pytest.approx(np.sign(command) * expected)


def test_the_same_seed_gives_the_same_trajectory():
    def run(seed):
        m = build_twin(plant=PLANT, case=BOX.paper_case(), effects=Effects(), physics_timestep=H).model
        d = mujoco.MjData(m)
        out = []
        for u in np.random.default_rng(seed).uniform(-0.5, 0.5, size=300):
            d.ctrl[0] = u
            mujoco.mj_step(m, d, 10)
            out.append(np.concatenate([d.qpos, d.qvel, d.act]))
        return np.array(out)

    a, b = run(7), run(7)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, run(8))


@pytest.mark.parametrize("kwargs, name", [
    (dict(physics_timestep=0.0), "physics_timestep"),
    (dict(physics_timestep=float("nan")), "physics_timestep"),
    (dict(case=InertiaCase("thin", 1e-5, 6.5e-3)), "case.J_d_star"),
    (dict(plant=dataclasses.replace(PLANT, lugre_load=LuGre(stribeck_exponent=1.0))),
     "plant.lugre_load.stribeck_exponent"),
    (dict(plant=dataclasses.replace(PLANT, backlash=0.0)), "plant.backlash"),
    (dict(plant=dataclasses.replace(PLANT, backlash_timeconst=1e-4)), "physics_timestep"),  # the step is refused
    (dict(effects=Effects(idler_inertia=False)), "effects.drive_belt_compliance"),
    (dict(plant="K_L=8.45"), "plant"),
    (dict(effects=None), "effects"),
])
def test_invalid_parameters_are_refused_before_compiling(monkeypatch, kwargs, name):
    def no_mujoco(*args, **kw):  # any MuJoCo call would come after the checks
        raise AssertionError("reached the MJCF before refusing")

    monkeypatch.setattr(builder, "asset_path", no_mujoco)
    args = dict(plant=PLANT, case=BOX.paper_case(), effects=Effects(), physics_timestep=H) | kwargs
    with pytest.raises(ParameterError) as err:
        build_twin(**args)
    assert err.value.name == name


@pytest.mark.parametrize("field, value", [("backlash_timeconst", 0.0), ("backlash_restitution", 0.0),
                                          ("backlash_restitution", 1.0), ("backlash_impedance", 1.0)])
def test_contact_parameters_are_validated(field, value):
    with pytest.raises(ParameterError) as err:
        dataclasses.replace(PLANT, **{field: value})
    assert err.value.name == field


def test_a_batch_with_the_parameter_fields_expanded_steps_each_twin_exactly():
    """Monte Carlo contract: same effects, other parameters -> only PARAMETER_FIELDS differ."""
    from mujoco.batch import Batch

    plants = (PLANT, dataclasses.replace(PLANT, K_L=7.0, backlash=0.015, c_l=0.06),
              dataclasses.replace(PLANT, lugre_load=dataclasses.replace(PLANT.lugre_load, coulomb=0.04),
                                  torque_limit=0.4, backlash_timeconst=6e-4))
    models = [build_twin(plant=p, case=c, effects=Effects(), physics_timestep=H, scene=False).model
              for p, c in zip(plants, BOX.vertices())]
    batch = Batch(models[0], nsim=len(models), nthread=1)
    for field in builder.PARAMETER_FIELDS:
        values = batch.expand(field)
        for i, m in enumerate(models):
            values[i] = getattr(m, field)
    batch.set_const()
    ctrl, qpos = batch.bind("ctrl"), batch.bind("qpos")
    datas = [mujoco.MjData(m) for m in models]
    for u in np.random.default_rng(1).uniform(-0.5, 0.5, size=200):
        ctrl[:, 0] = u
        batch.step(nstep=10)
        for m, d in zip(models, datas):
            d.ctrl[0] = u
            mujoco.mj_step(m, d, 10)
    for i, d in enumerate(datas):
        np.testing.assert_array_equal(qpos[i], d.qpos)
    assert len({float(q[3]) for q in qpos}) == len(models)  # the parameters made a difference


# --- found by mutation testing (docs/maintainers/mutation.md) ----------------------------------


def test_builder_refusals_say_what_was_expected():
    with pytest.raises(ParameterError) as info:
        mechanism(dataclasses.replace(Effects(), idler_inertia=False))
    assert info.value.name == "effects.drive_belt_compliance" and info.value.value is True
    with pytest.raises(ParameterError) as info:
        build_twin(plant="nominal", case=BOX.paper_case(), effects=Effects(), physics_timestep=H)
    assert str(info.value) == "plant = 'str': expected a PlantParams"
    tiny = InertiaCase("tiny", 1e-6, 6.5e-3)
    with pytest.raises(ParameterError) as info:
        build_twin(plant=PLANT, case=tiny, effects=Effects(), physics_timestep=H)
    assert info.value.name == "case.J_d_star" and info.value.value == 1e-6
    assert "the idler reflected" in info.value.expected


def test_the_twin_model_carries_what_it_was_built_from():
    case = BOX.vertices()[2]
    twin = build_twin(plant=PLANT, case=case, effects=Effects(), physics_timestep=H, scene=False)
    assert (twin.plant, twin.case, twin.effects, twin.physics_timestep) == (PLANT, case, Effects(), H)


@pytest.mark.parametrize("effects, name, expected", [
    (dataclasses.replace(Effects(), idler_inertia=False), "effects.drive_belt_compliance",
     "false when effects.idler_inertia is false (a compliant drive belt needs the idler's inertia: a massless "
     "idler between two belts has no equation of motion)"),
    (dataclasses.replace(Effects.none(), physical_backlash=True, belt_damping=True), "effects.belt_damping",
     "false when the backlash is the dead zone (effects.idler_inertia false, physical_backlash true): inside the "
     "backlash the belt transmits nothing, and MuJoCo's tendon damper would act there too; turn idler_inertia on "
     "for the slack hinge, which carries the belt damping"),
])
def test_a_mechanism_the_twin_cannot_build_is_refused_with_the_whole_reason(effects, name, expected):
    with pytest.raises(ParameterError) as info:
        mechanism(effects)
    assert (info.value.name, info.value.expected) == (name, expected) and info.value.value is True


def test_a_case_that_is_no_inertia_case_is_refused_by_its_name():
    with pytest.raises(ParameterError) as info:
        build_twin(plant=PLANT, case="vertex1", effects=Effects(), physics_timestep=H)
    assert str(info.value) == "case = 'str': expected a InertiaCase"


def test_the_integrator_asked_for_is_the_models_and_the_scene_is_the_default():
    twin = build_twin(plant=PLANT, case=BOX.paper_case(), effects=Effects(), physics_timestep=H, integrator="rk4")
    assert twin.model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    default = build_twin(plant=PLANT, case=BOX.paper_case(), effects=Effects(), physics_timestep=H)
    bare = build_twin(plant=PLANT, case=BOX.paper_case(), effects=Effects(), physics_timestep=H, scene=False)
    assert default.model.ncam > bare.model.ncam and default.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST


def test_a_scenarios_twin_is_its_plant_case_effects_step_and_integrator():
    """build_scenario_twin against build_twin given the scenario's fields one by one."""
    from twin.plant.builder import build_scenario_twin
    from twin.scenario import Scenario

    sc = dataclasses.replace(Scenario(), physics_timestep=2.5e-4, physics_integrator="rk4",
                             plant=dataclasses.replace(PLANT, K_L=9.0), effects=Effects.none())
    twin = build_scenario_twin(sc, "vertex3", scene=False)
    assert (twin.plant, twin.case, twin.effects, twin.physics_timestep) == (
        sc.plant, sc.box.case("vertex3"), sc.effects, 2.5e-4)
    assert twin.model.opt.timestep == 2.5e-4 and twin.model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    by_hand = build_twin(plant=sc.plant, case=sc.box.case("vertex3"), effects=sc.effects, physics_timestep=2.5e-4,
                         integrator="rk4", scene=False)
    assert np.array_equal(twin.model.body_inertia, by_hand.model.body_inertia) and twin.model.ncam == 0
    paper = build_scenario_twin(sc, effects=Effects())  # the paper's case, the effects given, the scene
    assert paper.case == sc.box.paper_case() and paper.effects == Effects() and paper.model.ncam > 0


def _refusal(**kw) -> ParameterError:
    args = dict(plant=PLANT, case=BOX.paper_case(), effects=Effects(), physics_timestep=H, scene=False) | kw
    with pytest.raises(ParameterError) as info:
        build_twin(**args)
    return info.value


def test_the_step_is_checked_against_the_stop_with_its_own_damping_ratio():
    """A slack hinge off critical damping (e = 0.3, zeta = 0.497) has its fastest pole at 1 / (tc zeta): a step
    between that bound and the critically damped one's is refused (with the ratio named), and accepted by a
    twin with no stop (the dead zone); a restitution outside the stop's range is refused when the twin is built."""
    from twin.plant import contact
    from twin.scenario.integration import STOP_H_LAMBDA

    e, tc = 0.3, PLANT.backlash_timeconst
    zeta = contact.dampratio(e)
    h = 0.5 * (STOP_H_LAMBDA * tc * zeta + STOP_H_LAMBDA * tc)  # between the two bounds
    plant = dataclasses.replace(PLANT, backlash_restitution=e)
    err = _refusal(plant=plant, effects=dataclasses.replace(Effects(), drive_belt_compliance=False), physics_timestep=h)
    assert err.name == "physics_timestep" and f"damping ratio {zeta:.3g}" in err.expected
    dead_zone = dataclasses.replace(Effects.none(), physical_backlash=True)
    assert build_twin(plant=plant, case=BOX.paper_case(), effects=dead_zone, physics_timestep=h, scene=False)
    bad = _refusal(plant=dataclasses.replace(PLANT, backlash_restitution=0.999))  # zeta below 1e-3
    assert bad.name == "plant.backlash_restitution" and bad.value == 0.999


def test_the_step_is_checked_against_the_drive_belt_mode_only_when_the_belt_is_compliant():
    from twin.plant.builder import drive_belt_frequency
    from twin.scenario.integration import MODE_OMEGA_H, Integrator

    case = BOX.paper_case()
    omega = drive_belt_frequency(PLANT, case, IdlerModel.COMPLIANT)
    assert omega > 0 and drive_belt_frequency(PLANT, case, IdlerModel.RIGID) is None
    assert drive_belt_frequency(PLANT, case, IdlerModel.MERGED) is None
    h = 1.01 * MODE_OMEGA_H[Integrator.IMPLICITFAST] / omega  # just above the mode's bound, no stop
    compliant = dataclasses.replace(Effects.none(), idler_inertia=True, drive_belt_compliance=True)
    err = _refusal(effects=compliant, physics_timestep=h)
    assert err.name == "physics_timestep" and f"the drive-belt mode at {omega:.4g} rad/s" in err.expected
    rigid = dataclasses.replace(compliant, drive_belt_compliance=False)
    assert build_twin(plant=PLANT, case=case, effects=rigid, physics_timestep=h, scene=False)


@pytest.mark.parametrize("disc", ["lugre_drive", "lugre_load"])
def test_a_stribeck_exponent_mujoco_cannot_model_is_refused_by_its_name(disc):
    plant = dataclasses.replace(PLANT, **{disc: dataclasses.replace(getattr(PLANT, disc), stribeck_exponent=1.5)})
    err = _refusal(plant=plant)
    assert (err.name, err.value, err.expected) == (
        f"plant.{disc}.stribeck_exponent", 1.5, "2 (MuJoCo's native LuGre has a Stribeck exponent of 2)")


def test_a_physical_backlash_of_zero_is_refused_and_the_record_holds_the_integrator():
    err = _refusal(plant=dataclasses.replace(PLANT, backlash=0.0))
    assert (err.name, err.value, err.expected) == ("plant.backlash", 0.0, "> 0 when effects.physical_backlash is on")
    from twin.scenario.integration import Integrator

    twin = build_twin(plant=PLANT, case=BOX.paper_case(), effects=Effects(), physics_timestep=H, integrator="rk4",
                      scene=False)
    assert twin.integrator is Integrator.RK4


def test_the_drive_body_must_keep_an_inertia_of_its_own_only_when_the_idler_is_separate():
    """``J_d* - J_p / g_di^2 > 0`` for a separate idler (equality refused: a massless drive body); a merged idler
    keeps all of ``J_d*``, so a drive lighter than the idler's reflected inertia still builds. A twin without the
    stop never reads the stop's restitution."""
    edge = InertiaCase("edge", PLANT.J_idler_reflected, 6.5e-3)
    err = _refusal(case=edge)
    assert err.name == "case.J_d_star" and err.value == PLANT.J_idler_reflected
    light = InertiaCase("light", 0.5 * PLANT.J_idler_reflected, 6.5e-3)
    assert build_twin(plant=PLANT, case=light, effects=Effects.none(), physics_timestep=H, scene=False)
    dead_zone = dataclasses.replace(Effects.none(), physical_backlash=True)
    assert build_twin(plant=dataclasses.replace(PLANT, backlash_restitution=0.999), case=BOX.paper_case(),
                      effects=dead_zone, physics_timestep=H, scene=False)
