"""A dm_control environment on the twin: track a load-angle reference with the motor torque.

The engine's fourth entry to the twin: the agent is the controller, and the torque limit and
the encoder it meets are the engine's loop settings (:class:`twin.engine.loop.LoopSettings`),
the readings the encoders' one quantization (:func:`twin.plant.encoders.quantize`).

``control.Environment`` + :class:`TrackingTask` over :class:`~twin.plant.physics.TwinPhysics`,
in the dm_control suite's shape (a task holds initialization, observation and
reward; the environment wires them). The action is the motor torque (N m)
within ``+-torque_limit``; the observations are what the controller can read:
the two encoder angles (quantized to the encoder resolution with
``encoder_quantization`` on) and the reference. The reward is 1 inside the 2 %
settling band around the reference and falls off as a Gaussian of the error,
to 0.1 at one reference step away.

The control period must be a whole multiple of the physics timestep: any other
value is refused (:class:`~twin.errors.ParameterError`), never rounded.
"""

from __future__ import annotations

import collections

import numpy as np
from dm_control.rl import control
from dm_control.utils import rewards
from dm_env import specs

from twin.engine.loop import LoopSettings
from twin.errors import ParameterError, require_finite, require_positive
from twin.plant.builder import BacklashModel, build_scenario_twin
from twin.plant.encoders import quantize
from twin.plant.physics import TwinPhysics
from twin.scenario import Effects, Scenario

SETTLING_BAND = 0.02  # fraction of the reference step (the metrics' 2 % band, twin.runs.metrics)
_VALUE_AT_MARGIN = 0.1  # reward one reference step away from the reference


class TrackingTask(control.Task):
    """Load-angle reference tracking.

    Parameters
    ----------
    reference
        Load-angle step to track (rad).
    torque_limit
        Motor torque bound of the action spec (N m); ``None``: unbounded (no saturation).
    encoder_resolution
        Encoder count (rad) the observations are quantized to; ``None``: exact angles.
    random
        ``numpy.random.RandomState`` or seed; it draws where in the backlash
        each episode starts (the slack hinge uniformly within its backlash, the load
        turned with it so that the belt is relaxed: the episode starts at rest).
    """

    def __init__(self, *, reference: float, torque_limit: float | None,
                 encoder_resolution: float | None, random=None):
        require_finite("reference", reference)
        if reference == 0:
            raise ParameterError("reference", reference, "a non-zero step in rad")
        if torque_limit is not None:
            require_positive("torque_limit", torque_limit)
        if encoder_resolution is not None:
            require_positive("encoder_resolution", encoder_resolution)
        self.reference = float(reference)
        self.torque_limit = torque_limit
        self.encoder_resolution = encoder_resolution
        self.random = random if isinstance(random, np.random.RandomState) \
            else np.random.RandomState(random)

    def initialize_episode(self, physics: TwinPhysics) -> None:
        """At rest; the slack hinge (if any) at a random place inside its backlash, the load with it.

        The load belt's stretch is ``(theta_i + slack) / g_il - theta_l``: turning
        the 36-tooth pulley by ``slack`` and the load by ``slack / g_il`` keeps the
        belt relaxed, so no belt torque acts at the start (a slack moved alone
        would start the belt stretched by up to ``K_L backlash``, a torque impulse
        beyond the load's breakaway friction).
        """
        if physics.twin.backlash_model is BacklashModel.SLACK_HINGE:
            idler_backlash = physics.twin.idler_backlash
            slack = self.random.uniform(-idler_backlash, idler_backlash)
            physics.data.qpos[physics.ids.qpos_slack] = slack
            physics.data.qpos[physics.ids.qpos_load] = slack / physics.twin.plant.transmission.g_il
        physics.pose_visuals()

    def before_step(self, action, physics: TwinPhysics) -> None:
        """Command the action as the motor torque (N m)."""
        physics.set_motor_torque(float(np.asarray(action).reshape(-1)[0]))

    def after_step(self, physics: TwinPhysics) -> None:
        """Keep a merged idler's drawing in step with the drive."""
        physics.pose_visuals()

    def action_spec(self, physics: TwinPhysics):
        """One motor torque (N m), bounded by the torque limit when it is enforced."""
        if self.torque_limit is None:
            return specs.Array(shape=(1,), dtype=np.float64, name="motor_torque")
        return specs.BoundedArray(shape=(1,), dtype=np.float64, minimum=np.full(1, -self.torque_limit),
                                  maximum=np.full(1, self.torque_limit), name="motor_torque")

    def get_observation(self, physics: TwinPhysics) -> collections.OrderedDict:
        """``encoders``: ``[theta_d, theta_l]`` as read (rad); ``reference``: ``[r]`` (rad)."""
        angles = np.array(physics.encoder_angles())
        if self.encoder_resolution is not None:
            angles = quantize(angles, self.encoder_resolution)
        return collections.OrderedDict(encoders=angles, reference=np.array([self.reference]))

    def get_reward(self, physics: TwinPhysics) -> float:
        """1 within the 2 % band of the reference; Gaussian fall-off outside."""
        band = SETTLING_BAND * abs(self.reference)
        return float(rewards.tolerance(physics.load_angle() - self.reference, bounds=(-band, band),
                                       margin=abs(self.reference), sigmoid="gaussian",
                                       value_at_margin=_VALUE_AT_MARGIN))


def control_substeps(control_period: float, physics_timestep: float) -> int:
    """Physics steps per control period; refuses a period that is not a whole multiple."""
    require_positive("control_period", control_period)
    require_positive("physics_timestep", physics_timestep)
    try:
        return control.compute_n_steps(control_period, physics_timestep)
    except ValueError:
        raise ParameterError("control_period", control_period,
                             f"a whole multiple of physics_timestep = {physics_timestep}") from None


def make_environment(*, scenario: Scenario, case: str | None = None, effects: Effects | None = None,
                     control_period: float | None = None, seed=None,
                     scene: bool = True) -> control.Environment:
    """The tracking environment on the twin of ``scenario`` at inertia case ``case``.

    Parameters
    ----------
    scenario
        Plant, box, reference, duration (the episode's time limit), physics_timestep.
    case
        ``vertex1`` .. ``vertex4``; ``None``: the paper's case (``vertex1``).
    effects
        Overrides ``scenario.effects``. ``sampling`` off makes the control period
        one physics step; ``encoder_quantization`` quantizes the observations;
        ``torque_saturation`` bounds the action spec and the motor.
    control_period
        Overrides ``scenario.control_period``; must be a whole multiple of
        ``scenario.physics_timestep``.
    seed
        Seed (or ``RandomState``) of the task: the same seed gives the same episode.
    scene
        Build from ``scene.xml`` (renderable) rather than the mechanism alone.

    Raises
    ------
    ParameterError
        For a control period that is not a whole multiple of the physics timestep,
        and for any parameter the twin refuses.
    """
    effects = scenario.effects if effects is None else effects
    sample_time = scenario.control_period if control_period is None else control_period
    control_substeps(sample_time, scenario.physics_timestep)
    if not effects.sampling:
        sample_time = scenario.physics_timestep
    twin = build_scenario_twin(scenario, case, effects=effects, scene=scene)
    physics = TwinPhysics.from_twin(twin)
    loop = LoopSettings.from_scenario(scenario, effects)  # the engine's loop: the same limit and encoder
    task = TrackingTask(reference=scenario.reference, torque_limit=loop.torque_limit,
                        encoder_resolution=loop.encoder_resolution, random=seed)
    return control.Environment(physics, task, time_limit=scenario.duration, control_timestep=sample_time)
