"""Build the MuJoCo twin: load the MJCF, write the parameters by element name, switch effects, compile.

Size: one concept, the MjSpec edit from parameters and effect switches to a compiled model. What
each effect writes depends on the mechanism the others chose (idler merged or a body, slack
hinge or dead zone), so the writes stay beside one another; this docstring is their map.

``assets/belt_drive.xml`` holds the mechanism with nominal numbers; this module is
where the numbers of :mod:`twin.scenario.parameters` enter the model (one source of
truth): every value is written into the :class:`mujoco.MjSpec` by element name
before compiling, and each physical effect of :class:`~twin.scenario.Effects`
selects how its mechanism is built.

How each effect is realized (assets/README.md has the table with units):

- ``drive_belt_compliance`` on: the ``drive_belt`` fixed tendon is a spring-damper
  (``K_drive_belt``, ``c_drive_belt``) between the drive and the idler hub. Off: the
  belt is rigid; if the idler still has a degree of freedom of its own (the slack
  hinge with the idler's inertia), the tendon equality ``drive_belt_rigid`` holds
  the belt's stretch at zero; otherwise the idler is merged into the drive (below).
- ``physical_backlash`` on: the ``slack`` hinge between the 24- and 36-tooth idler
  pulleys, limited to ``+-alpha g_il`` (alpha mapped to the idler), a unilateral
  contact with ``solreflimit``/``solimplimit`` from ``backlash_timeconst``,
  ``backlash_restitution`` (the damping ratio that gives it, :mod:`twin.plant.contact`)
  and ``backlash_impedance``; a step that cannot resolve the stop is refused
  (:mod:`twin.scenario.integration`), never softened (MuJoCo's ``refsafe`` clamp is off). Off: the transmission is
  engaged without slack (the 36-tooth pulley welded to the hub).
- ``idler_inertia`` on: the idler hub (24T + backlash mechanism) and the 36T pulley
  carry their own inertias; the drive disc body carries ``J_d* - J_p/g_di^2``.
  Off: the idler's inertia is lumped into the drive, whose body carries all of
  ``J_d*``. A massless idler has no equation of motion of its own, so with the
  slack on the backlash then acts as the reduced model's dead zone (eq. 11): the
  ``load_belt`` tendon with the dead band ``springlength = [-alpha, alpha]``,
  which is the exact massless limit of a backlash in series with the belt. A compliant
  drive belt with a massless idler is refused (two springs in series around a
  massless node cannot be stepped by MuJoCo). So is ``belt_damping`` with the dead zone: a
  belt damper in series with the backlash acts only while the backlash is closed, and MuJoCo's tendon
  damper acts on the stretch rate everywhere, inside the dead band too (where the belt must
  transmit nothing); the slack hinge carries the damping exactly.
- A rigid idler without slack (``drive_belt_compliance`` and ``physical_backlash``
  off) is merged into the drive whatever ``idler_inertia`` says: rigidly geared,
  its inertia ``J_p/g_di^2`` rides on the drive exactly, and the ``load_belt``
  couples the drive to the load directly. Its bodies are then jointless mocap
  bodies that :meth:`twin.plant.physics.TwinPhysics.pose_visuals` turns for drawing.
- ``belt_damping``: ``c_belt`` on the ``load_belt`` tendon (off: 0).
- ``lugre``: the passive ``dcmotor`` actuators ``friction_drive``/``friction_load``
  with MuJoCo's native LuGre (off: removed, with their sensors).
- ``torque_saturation``: the ``motor``'s ``forcerange = +-torque_limit`` (off: unlimited).
- ``encoder_quantization`` and ``sampling`` belong to the loop that reads the twin
  (:mod:`twin.plant.encoders`, the runner), not to the model.

References
----------
MuJoCo XML reference: ``tendon/fixed``, ``equality/tendon``, ``actuator/dcmotor``
(``lugre``, ``input="none"``), solver parameters ``solref``/``solimp``.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import mujoco

from twin.errors import ParameterError, require_positive
from twin.plant import contact
from twin.plant.assets import asset_path
from twin.plant.integrator import mujoco_integrator
from twin.scenario import Effects
from twin.scenario.integration import Integrator, check_step, drive_belt_mode, integrator as integrator_of
from twin.scenario.parameters import InertiaCase, LuGre, PlantParams

# Element names in assets/belt_drive.xml: the only place the code spells them.
DRIVE_JOINT, IDLER_JOINT, SLACK_JOINT, LOAD_JOINT = "drive", "idler", "slack", "load"
DRIVE_BODY, HUB_BODY, TOP_BODY, LOAD_BODY = "drive_disc", "idler_hub", "idler_top", "load_disc"
DRIVE_BELT, LOAD_BELT, RIGID_DRIVE_BELT = "drive_belt", "load_belt", "drive_belt_rigid"
MOTOR, FRICTION_DRIVE, FRICTION_LOAD = "motor", "friction_drive", "friction_load"
SENSOR_ENCODER_DRIVE, SENSOR_ENCODER_LOAD = "encoder_drive", "encoder_load"
SENSOR_SLACK = "slack_angle"
SENSOR_FRICTION_DRIVE, SENSOR_FRICTION_LOAD = "friction_drive_torque", "friction_load_torque"
BELT_CLASS = "belt_drive"

# The rigid drive belt's equality: as stiff as the integrator resolves (MuJoCo's
# solver parameters: timeconst >= 2 timesteps) with the largest impedance MuJoCo allows
# (mjMAXIMP); its stretch then stays near a_u (1 - d) timeconst^2: at most 1.2e-7 rad
# (idler side) under random torque within the limit, with impacts at the slack.
_RIGID_TIMESTEPS = 2.0
_RIGID_IMPEDANCE = 0.9999
_SOLIMP_WIDTH = 0.001  # rad; unused with a constant impedance d0 = d_width


# Every MjModel field a plant parameter or inertia case is written into. Twins built
# with the same effects differ only here, so a mujoco.batch.Batch of one of them with
# these fields expanded per simulation (then Batch.set_const()) steps the others exactly.
PARAMETER_FIELDS = (
    "body_mass", "body_inertia", "dof_damping", "jnt_range", "jnt_solref", "jnt_solimp",
    "tendon_stiffness", "tendon_damping", "tendon_lengthspring", "wrap_prm",
    "actuator_dynprm", "actuator_biasprm", "actuator_forcerange",
)


class IdlerModel(enum.StrEnum):
    """How the twin carries the idler pulley assembly."""

    COMPLIANT = "compliant"  # own hinge, drive belt a spring-damper
    RIGID = "rigid"  # own hinge, drive belt held rigid by an equality (slack needs it)
    MERGED = "merged"  # no hinge: rigidly geared to the drive, inertia lumped into it


class BacklashModel(enum.StrEnum):
    """How the twin carries the backlash."""

    SLACK_HINGE = "slack_hinge"  # limited hinge with impacts and free flight across the backlash
    DEAD_ZONE = "dead_zone"  # the reduced model's dead zone on the load belt (massless idler)
    ENGAGED = "engaged"  # no slack


@dataclass(frozen=True)
class TwinMechanism:
    """The idler and backlash mechanisms a set of effects selects."""

    idler: IdlerModel
    backlash_model: BacklashModel


@dataclass(frozen=True, eq=False)
class TwinSpec:
    """An edited, uncompiled twin: the spec and the mechanisms it carries."""

    spec: mujoco.MjSpec
    idler: IdlerModel
    backlash_model: BacklashModel


@dataclass(frozen=True, eq=False)
class TwinModel:
    """A compiled twin and what it was built from.

    ``model`` is a plain :class:`mujoco.MjModel`: step it with
    ``mujoco.mj_step(model, data, nstep)``. The parameter-dependent quantities
    live in model fields (``body_inertia``, ``tendon_stiffness``/``damping``/
    ``lengthspring``, ``jnt_range``, ``dof_damping``, ``actuator_dynprm``/
    ``biasprm``/``forcerange``), so a batch of models may vary them per model
    (call :func:`mujoco.mj_setConst` after changing inertias).
    """

    model: mujoco.MjModel
    plant: PlantParams
    case: InertiaCase
    effects: Effects
    physics_timestep: float
    idler: IdlerModel
    backlash_model: BacklashModel
    integrator: Integrator = Integrator.IMPLICITFAST

    @property
    def idler_backlash(self) -> float:
        """Backlash half-width of the slack hinge at the idler, ``backlash g_il`` (rad); 0 without it."""
        if self.backlash_model is not BacklashModel.SLACK_HINGE:
            return 0.0
        return self.plant.backlash * self.plant.transmission.g_il


def mechanism(effects: Effects) -> TwinMechanism:
    """The idler and backlash mechanisms that ``effects`` select (see the module docstring).

    Raises
    ------
    ParameterError
        For ``drive_belt_compliance`` on with ``idler_inertia`` off, and for
        ``belt_damping`` on with the dead-zone backlash.
    """
    if effects.drive_belt_compliance and not effects.idler_inertia:
        raise ParameterError(
            "effects.drive_belt_compliance", True,
            "false when effects.idler_inertia is false (a compliant drive belt needs the "
            "idler's inertia: a massless idler between two belts has no equation of motion)",
        )
    if effects.drive_belt_compliance:
        idler = IdlerModel.COMPLIANT
    elif effects.physical_backlash and effects.idler_inertia:
        idler = IdlerModel.RIGID
    else:
        idler = IdlerModel.MERGED
    if not effects.physical_backlash:
        backlash_model = BacklashModel.ENGAGED
    elif idler is IdlerModel.MERGED:
        backlash_model = BacklashModel.DEAD_ZONE
    else:
        backlash_model = BacklashModel.SLACK_HINGE
    if backlash_model is BacklashModel.DEAD_ZONE and effects.belt_damping:
        raise ParameterError(
            "effects.belt_damping", True,
            "false when the backlash is the dead zone (effects.idler_inertia false, physical_backlash "
            "true): inside the backlash the belt transmits nothing, and MuJoCo's tendon damper would act "
            "there too; turn idler_inertia on for the slack hinge, which carries the belt damping")
    return TwinMechanism(idler, backlash_model)


def drive_body_inertia(plant: PlantParams, case: InertiaCase, idler: IdlerModel) -> float:
    """Inertia of the drive disc body about its shaft (kg m^2).

    ``J_d* - J_p/g_di^2`` when the idler is a body of its own, so that both plants
    have the same total reflected inertia at every case; ``J_d*`` when merged.
    """
    if idler is IdlerModel.MERGED:
        return case.J_d_star
    return case.J_d_star - plant.J_idler_reflected


def drive_belt_frequency(plant: PlantParams, case: InertiaCase, idler: IdlerModel) -> float | None:
    """The drive-belt mode's frequency (rad/s) with the backlash open, ``None`` without a compliant drive belt."""
    if idler is not IdlerModel.COMPLIANT:
        return None
    return drive_belt_mode(K_drive_belt=plant.K_drive_belt, J_hub=plant.J_idler_bottom + plant.J_idler_backlash,
                           J_drive=drive_body_inertia(plant, case, idler), g_di=plant.transmission.g_di)


def _check(plant, case, effects, physics_timestep, integrator) -> TwinMechanism:
    """Every input check, before any MuJoCo call; returns the mechanisms."""
    for name, value, cls in (("plant", plant, PlantParams), ("case", case, InertiaCase),
                             ("effects", effects, Effects)):
        if not isinstance(value, cls):
            raise ParameterError(name, type(value).__name__, f"a {cls.__name__}")
    require_positive("physics_timestep", physics_timestep)
    integrator = integrator_of(integrator)
    require_positive("case.J_d_star", case.J_d_star)
    require_positive("case.J_l", case.J_l)
    chosen = mechanism(effects)
    idler, backlash_model = chosen.idler, chosen.backlash_model
    if not drive_body_inertia(plant, case, idler) > 0:
        raise ParameterError("case.J_d_star", case.J_d_star,
                             f"> J_p/g_di^2 = {plant.J_idler_reflected:.6g} (the idler reflected, eq. 6)")
    if effects.lugre:
        for name, f in (("plant.lugre_drive", plant.lugre_drive), ("plant.lugre_load", plant.lugre_load)):
            if f.stribeck_exponent != 2.0:
                raise ParameterError(f"{name}.stribeck_exponent", f.stribeck_exponent,
                                     "2 (MuJoCo's native LuGre has a Stribeck exponent of 2)")
    if effects.physical_backlash and not plant.backlash > 0:
        raise ParameterError("plant.backlash", plant.backlash, "> 0 when effects.physical_backlash is on")
    stop = plant.backlash_timeconst if backlash_model is BacklashModel.SLACK_HINGE else None
    zeta = contact.dampratio(plant.backlash_restitution) if stop is not None else 1.0  # refuses a bad one
    check_step(physics_timestep=physics_timestep, integrator=integrator, stop_timeconst=stop, stop_dampratio=zeta,
               mode_frequency=drive_belt_frequency(plant, case, idler))
    return chosen


def _set_inertia(body, J: float) -> None:
    """Inertia ``J`` about the body's z axis (a thin disc: ``[J/2, J/2, J]``).

    The mass keeps the radius of gyration of the drawn disc (``m = 2 J / r^2``
    in the MJCF); about a fixed vertical axis through the centre of mass it has
    no effect on the dynamics.
    """
    scale = J / body.inertia[2]
    body.mass = body.mass * scale
    body.inertia = [J / 2.0, J / 2.0, J]


def _make_static(body) -> None:
    """A body without inertia of its own (its inertia is carried elsewhere)."""
    body.mass = 0.0
    body.inertia = [0.0, 0.0, 0.0]


def _fixed_tendon(spec: mujoco.MjSpec, name: str, terms, *, stiffness: float, damping: float,
                  springlength: tuple[float, float]) -> None:
    """(Re)create the fixed tendon ``name`` with joint coefficients ``terms``.

    MuJoCo's spec does not let a wrap coefficient be edited, so the tendon is
    rebuilt with the same name and class: the coefficients (tooth ratios) are
    written from :class:`~twin.scenario.parameters.Transmission` here, never from the XML.
    """
    old = spec.tendon(name)
    rgba, width = list(old.rgba), old.width
    spec.delete(old)
    tendon = spec.add_tendon(name=name, default=spec.find_default(BELT_CLASS))
    tendon.rgba, tendon.width = rgba, width
    for joint, coef in terms:
        tendon.wrap_joint(joint, coef)
    tendon.stiffness = [stiffness, 0.0, 0.0]
    tendon.damping = [damping, 0.0, 0.0]
    tendon.springlength = list(springlength)


def _set_lugre(actuator, f: LuGre) -> None:
    """Write ``f`` into a ``dcmotor``: ``dynprm[5:7] = sigma0, sigma1``; ``biasprm[3:6] = F_c, F_s, v_s``."""
    dynprm, biasprm = list(actuator.dynprm), list(actuator.biasprm)
    dynprm[5], dynprm[6] = f.sigma0, f.sigma1
    biasprm[3], biasprm[4], biasprm[5] = f.coulomb, f.static, f.stribeck_velocity
    actuator.dynprm, actuator.biasprm = dynprm, biasprm


def twin_spec(*, plant: PlantParams, case: InertiaCase, effects: Effects, physics_timestep: float,
              integrator: Integrator | str = Integrator.IMPLICITFAST, scene: bool = True) -> TwinSpec:
    """The edited, uncompiled spec of the twin (see :func:`build_twin`).

    Returns
    -------
    TwinSpec
        The :class:`mujoco.MjSpec` with every parameter written and every effect
        switched (add to it, e.g. a test rig, then ``spec.compile()``), and the
        idler and backlash mechanisms it carries.
    """
    chosen = _check(plant, case, effects, physics_timestep, integrator)
    idler, backlash_model = chosen.idler, chosen.backlash_model
    tr = plant.transmission
    spec = mujoco.MjSpec.from_file(str(asset_path("scene.xml" if scene else "belt_drive.xml")))
    spec.compiler.degree = False
    spec.option.timestep = physics_timestep
    spec.option.integrator = mujoco_integrator(integrator_of(integrator))
    # the stop's time constant is the scenario's (checked against the step above): MuJoCo must not
    # clamp it to 2 steps behind our back (refsafe); with implicitfast the check is that very rule
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_REFSAFE

    # Inertias and viscous friction.
    _set_inertia(spec.body(DRIVE_BODY), drive_body_inertia(plant, case, idler))
    _set_inertia(spec.body(LOAD_BODY), case.J_l)
    spec.joint(DRIVE_JOINT).damping = [plant.c_d, 0.0, 0.0]
    spec.joint(LOAD_JOINT).damping = [plant.c_l, 0.0, 0.0]
    hub, top = spec.body(HUB_BODY), spec.body(TOP_BODY)
    if idler is IdlerModel.MERGED:
        _make_static(hub)
        _make_static(top)
    else:
        _set_inertia(hub, plant.J_idler_bottom + plant.J_idler_backlash)
        _set_inertia(top, plant.J_idler_top)

    # Belts: the tendons first (they name the joints that are about to go).
    c_belt = plant.c_belt if effects.belt_damping else 0.0
    if idler is IdlerModel.MERGED:
        spec.delete(spec.tendon(DRIVE_BELT))
        dead_band = plant.backlash if backlash_model is BacklashModel.DEAD_ZONE else 0.0
        _fixed_tendon(spec, LOAD_BELT, ((DRIVE_JOINT, 1.0 / tr.g_dl), (LOAD_JOINT, -1.0)),
                      stiffness=plant.K_L, damping=c_belt, springlength=(-dead_band, dead_band))
    else:
        compliant = idler is IdlerModel.COMPLIANT
        _fixed_tendon(spec, DRIVE_BELT, ((DRIVE_JOINT, 1.0 / tr.g_di), (IDLER_JOINT, -1.0)),
                      stiffness=plant.K_drive_belt if compliant else 0.0,
                      damping=plant.c_drive_belt if compliant else 0.0, springlength=(0.0, 0.0))
        terms = [(IDLER_JOINT, 1.0 / tr.g_il), (LOAD_JOINT, -1.0)]
        if backlash_model is BacklashModel.SLACK_HINGE:
            terms.insert(1, (SLACK_JOINT, 1.0 / tr.g_il))
        _fixed_tendon(spec, LOAD_BELT, terms, stiffness=plant.K_L, damping=c_belt,
                      springlength=(0.0, 0.0))

    # The rigid drive belt's equality.
    if idler is IdlerModel.RIGID:
        eq = spec.equality(RIGID_DRIVE_BELT)
        eq.active = True
        eq.solref = [_RIGID_TIMESTEPS * physics_timestep, 1.0]
        eq.solimp = [_RIGID_IMPEDANCE, _RIGID_IMPEDANCE, _SOLIMP_WIDTH, 0.5, 2.0]
    else:
        spec.delete(spec.equality(RIGID_DRIVE_BELT))

    # The slack hinge, or none.
    if backlash_model is BacklashModel.SLACK_HINGE:
        slack = spec.joint(SLACK_JOINT)
        idler_backlash = plant.backlash * tr.g_il
        slack.range = [-idler_backlash, idler_backlash]
        slack.solref_limit = [plant.backlash_timeconst, contact.dampratio(plant.backlash_restitution)]
        d = plant.backlash_impedance
        slack.solimp_limit = [d, d, _SOLIMP_WIDTH, 0.5, 2.0]
    else:
        spec.delete(spec.sensor(SENSOR_SLACK))
        spec.delete(spec.joint(SLACK_JOINT))
    if idler is IdlerModel.MERGED:
        spec.delete(spec.joint(IDLER_JOINT))
        hub.mocap = True  # jointless: posed from the drive angle for drawing only

    # Friction.
    if effects.lugre:
        _set_lugre(spec.actuator(FRICTION_DRIVE), plant.lugre_drive)
        _set_lugre(spec.actuator(FRICTION_LOAD), plant.lugre_load)
    else:
        for name in (SENSOR_FRICTION_DRIVE, SENSOR_FRICTION_LOAD):
            spec.delete(spec.sensor(name))
        for name in (FRICTION_DRIVE, FRICTION_LOAD):
            spec.delete(spec.actuator(name))

    # The motor.
    motor = spec.actuator(MOTOR)
    motor.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE if effects.torque_saturation \
        else mujoco.mjtLimited.mjLIMITED_FALSE
    motor.forcerange = [-plant.torque_limit, plant.torque_limit]
    return TwinSpec(spec, idler, backlash_model)


def build_twin(*, plant: PlantParams, case: InertiaCase, effects: Effects, physics_timestep: float,
               integrator: Integrator | str = Integrator.IMPLICITFAST, scene: bool = True) -> TwinModel:
    """Compile the twin with ``plant``'s values at inertia ``case`` and ``effects`` switched.

    Parameters
    ----------
    plant
        Plant parameters; every number the model uses comes from here.
    case
        Inertias ``J_d*`` (drive with the idler reflected) and ``J_l``.
    effects
        Which physical effects the twin carries (the loop effects
        ``encoder_quantization`` and ``sampling`` are the runner's).
    physics_timestep
        MuJoCo physics_timestep (s), normally ``Scenario.physics_timestep``.
    integrator
        MuJoCo's integrator, normally ``Scenario.physics_integrator``.
    scene
        ``True``: build from ``scene.xml`` (light, floor, cameras; same dynamics);
        ``False``: the mechanism only.

    Returns
    -------
    TwinModel

    Raises
    ------
    ParameterError
        Before compiling, for any input the model cannot carry, naming the parameter.
    """
    edited = twin_spec(plant=plant, case=case, effects=effects, physics_timestep=physics_timestep, integrator=integrator,
                       scene=scene)
    return TwinModel(model=edited.spec.compile(), plant=plant, case=case, effects=effects,
                     physics_timestep=float(physics_timestep), idler=edited.idler, backlash_model=edited.backlash_model,
                     integrator=integrator_of(integrator))


def build_scenario_twin(scenario, case_name: str | None = None, *, effects: Effects | None = None,
                        scene: bool = True) -> TwinModel:
    """:func:`build_twin` for ``scenario``'s plant, inertia case ``case_name`` and effects.

    ``case_name`` ``None`` is the paper's case; ``effects`` overrides ``scenario.effects`` when given.
    """
    case = scenario.box.paper_case() if case_name is None else scenario.box.case(case_name)
    return build_twin(plant=scenario.plant, case=case,
                      effects=scenario.effects if effects is None else effects,
                      physics_timestep=scenario.physics_timestep, integrator=scenario.physics_integrator, scene=scene)


def backlash_penetration_bound(*, plant: PlantParams, impact_speed: float, contact_torque: float) -> float:
    """Documented bound on how far the slack hinge passes its backlash stop, in load-side rad.

    MuJoCo's soft limit with constant impedance ``d`` obeys, in the slack
    coordinate ``r`` (penetration, idler side), the oscillator
    ``r'' + (2 / tc) r' + r / (tc zeta)^2 = (1 - d) a_u`` (solver parameters,
    ``solref = (tc, zeta)``), with ``a_u`` the acceleration the contact has to
    cancel. Its largest excursion is at most the sum of two parts:

    - the impact at relative speed ``v``: ``v tc / e`` when critically damped
      (``zeta = 1``), at most ``v tc`` for any other ``zeta``;
    - the resting penetration ``(1 - d) a_u (tc zeta)^2`` under the contact
      torque ``T_c``, with ``a_u <= T_c (1/J_top + 1/J_hub)`` (both idler
      pulleys free: the largest relative acceleration ``T_c`` can cause).

    Parameters
    ----------
    plant
        Contact parameters, idler inertias and ``g_il``.
    impact_speed
        Largest relative speed of the two idler pulleys at impact (rad/s, idler side).
    contact_torque
        Largest torque carried through the backlash (N m, idler side); the load belt's
        torque at the idler ``T / g_il`` is an upper bound while engaged.

    Returns
    -------
    float
        Penetration bound in load-side rad (the unit of ``backlash_angle``).
    """
    require_positive("impact_speed", impact_speed)
    require_positive("contact_torque", contact_torque)
    tc, d = plant.backlash_timeconst, plant.backlash_impedance
    zeta = contact.dampratio(plant.backlash_restitution)
    impact = impact_speed * tc / math.e if zeta == 1.0 else impact_speed * tc
    inverse_inertia = 1.0 / plant.J_idler_top + 1.0 / (plant.J_idler_bottom + plant.J_idler_backlash)
    resting = (1.0 - d) * contact_torque * inverse_inertia * (tc * zeta) ** 2
    return (impact + resting) / plant.transmission.g_il
