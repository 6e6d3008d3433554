"""The twin's physics in domain words: angles, velocities, backlash, friction, belt and motor torque.

:class:`TwinPhysics` is a :class:`dm_control.mujoco.Physics` (so a dm_control
``Task`` and ``control.Environment`` run on it) that resolves every element it
reads by name once, at construction, and then reads ``mjData`` through plain
integer addresses. A loop that wants no Python per physics step takes the raw
handles and the addresses::

    physics = TwinPhysics.from_twin(twin)
    m, d, motor = physics.mj_model, physics.mj_data, physics.ids.ctrl_motor
    d.ctrl[motor] = tau
    mujoco.mj_step(m, d, nstep=substeps)
    theta_l = d.qpos[physics.ids.qpos_load]

Sign conventions are those of the reduced model (docs/model.md): friction torques
``F_d``, ``F_l`` oppose the motion (``J w' = ... - F``), the belt torque ``T`` at
the load drives it (``J_l w_l' = T - ...``), ``backlash_angle`` is the position
inside the backlash in load-side rad (``+backlash`` when the drive pushes the load forward).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import warnings

import mujoco
import numpy as np

with warnings.catch_warnings():
    # With MUJOCO_GL unset dm_control probes GLFW at import; on a headless machine
    # that fails harmlessly (the twin renders through twin.render.gl_backend) but pyGLFW
    # warns "The DISPLAY environment variable is missing" on stderr.
    warnings.filterwarnings("ignore", message=r".*DISPLAY environment variable is missing")
    from dm_control.mujoco import engine
    from dm_control.mujoco.wrapper import core

from twin.plant import builder as b
from twin.plant.builder import BacklashModel, IdlerModel, TwinModel


@dataclass(frozen=True)
class TwinIds:
    """Addresses into ``mjData`` of the elements the twin reads (``-1``: absent).

    ``qpos_*``/``qvel_*`` index ``qpos``/``qvel``; ``ctrl_motor`` indexes ``ctrl``;
    ``force_*`` index ``actuator_force`` (motor torque; minus the LuGre torques);
    ``act_*`` index ``act`` (the LuGre bristle deflections, rad);
    ``load_belt`` is the tendon id (``ten_length``, ``ten_velocity``);
    ``sensor_*`` index ``sensordata``; ``hub_mocap`` indexes ``mocap_quat``.
    """

    qpos_drive: int
    qpos_load: int
    qvel_drive: int
    qvel_load: int
    qpos_idler: int
    qvel_idler: int
    qpos_slack: int
    qvel_slack: int
    ctrl_motor: int
    force_motor: int
    force_friction_drive: int
    force_friction_load: int
    act_drive: int
    act_load: int
    load_belt: int
    sensor_encoder_drive: int
    sensor_encoder_load: int
    hub_mocap: int


@dataclass(frozen=True)
class TwinSignals:
    """One sample of the ground truth, in the trajectory CSV's vocabulary (SI, rad, N m)."""

    t: float
    theta_d: float
    theta_l: float
    omega_d: float
    omega_l: float
    tau: float
    backlash_angle: float
    friction_d: float
    friction_l: float
    belt_torque: float


def _joint_adr(model: mujoco.MjModel, name: str) -> tuple[int, int]:
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    if jid < 0:
        return -1, -1
    return int(model.jnt_qposadr[jid]), int(model.jnt_dofadr[jid])


def _id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str) -> int:
    return int(mujoco.mj_name2id(model, obj, name))


def twin_ids(model: mujoco.MjModel) -> TwinIds:
    """Resolve the twin's element names in ``model`` (see :class:`TwinIds`)."""
    A, S = mujoco.mjtObj.mjOBJ_ACTUATOR, mujoco.mjtObj.mjOBJ_SENSOR
    qd, vd = _joint_adr(model, b.DRIVE_JOINT)
    ql, vl = _joint_adr(model, b.LOAD_JOINT)
    qi, vi = _joint_adr(model, b.IDLER_JOINT)
    qs, vs = _joint_adr(model, b.SLACK_JOINT)
    fd, fl = _id(model, A, b.FRICTION_DRIVE), _id(model, A, b.FRICTION_LOAD)

    def bristle(actuator: int) -> int:
        # the LuGre bristle is the dcmotor's only activation here (no current, thermal, PID)
        return int(model.actuator_actadr[actuator]) if actuator >= 0 else -1

    def out(actuator: int) -> int:
        return int(model.actuator_outadr[actuator]) if actuator >= 0 else -1

    def sensor(name: str) -> int:
        sid = _id(model, S, name)
        return int(model.sensor_adr[sid]) if sid >= 0 else -1

    hub = _id(model, mujoco.mjtObj.mjOBJ_BODY, b.HUB_BODY)
    motor = _id(model, A, b.MOTOR)
    return TwinIds(
        qpos_drive=qd, qpos_load=ql, qvel_drive=vd, qvel_load=vl,
        qpos_idler=qi, qvel_idler=vi, qpos_slack=qs, qvel_slack=vs,
        ctrl_motor=int(model.actuator_ctrladr[motor]), force_motor=out(motor),
        force_friction_drive=out(fd), force_friction_load=out(fl),
        act_drive=bristle(fd), act_load=bristle(fl),
        load_belt=_id(model, mujoco.mjtObj.mjOBJ_TENDON, b.LOAD_BELT),
        sensor_encoder_drive=sensor(b.SENSOR_ENCODER_DRIVE),
        sensor_encoder_load=sensor(b.SENSOR_ENCODER_LOAD),
        hub_mocap=int(model.body_mocapid[hub]) if hub >= 0 else -1,
    )


class TwinPhysics(engine.Physics):
    """dm_control physics of the twin, answering in the field's words.

    Build with :meth:`from_twin`. It shares ``twin.model`` (a change to a model
    field, e.g. a per-run parameter, is seen by every physics on that model).
    """

    twin: TwinModel
    ids: TwinIds

    @classmethod
    def from_twin(cls, twin: TwinModel) -> "TwinPhysics":
        """A physics on ``twin.model`` with fresh data at rest."""
        physics = cls.from_model(core.MjModel(twin.model))
        physics._bind(twin)
        return physics

    def _bind(self, twin: TwinModel) -> None:
        self.twin = twin
        self.ids = twin_ids(twin.model)
        tr = twin.plant.transmission
        self._g_di, self._g_il = tr.g_di, tr.g_il
        self.pose_visuals()

    def copy(self, share_model: bool = False) -> "TwinPhysics":
        """A copy of this physics (dm_control semantics), with the same twin bound."""
        new = super().copy(share_model=share_model)
        new._bind(self.twin)
        return new

    # Raw handles for loops that step MuJoCo directly.
    @property
    def mj_model(self) -> mujoco.MjModel:
        """The :class:`mujoco.MjModel` (``self.model.ptr``)."""
        return self.model.ptr

    @property
    def mj_data(self) -> mujoco.MjData:
        """The :class:`mujoco.MjData` (``self.data.ptr``)."""
        return self.data.ptr

    # Angles and velocities.
    def drive_angle(self) -> float:
        """``theta_d``: drive disc angle (rad)."""
        return float(self.data.qpos[self.ids.qpos_drive])

    def load_angle(self) -> float:
        """``theta_l``: load disc angle (rad)."""
        return float(self.data.qpos[self.ids.qpos_load])

    def drive_velocity(self) -> float:
        """``omega_d`` (rad/s)."""
        return float(self.data.qvel[self.ids.qvel_drive])

    def load_velocity(self) -> float:
        """``omega_l`` (rad/s)."""
        return float(self.data.qvel[self.ids.qvel_load])

    def idler_angle(self) -> float:
        """Angle of the idler hub, the 24-tooth pulley (rad); ``theta_d / g_di`` when merged."""
        if self.ids.qpos_idler < 0:
            return self.drive_angle() / self._g_di
        return float(self.data.qpos[self.ids.qpos_idler])

    def encoder_angles(self) -> tuple[float, float]:
        """Exact ``(theta_d, theta_l)`` from the encoder sensors (quantize with :mod:`twin.plant.encoders`)."""
        s = self.data.sensordata
        return float(s[self.ids.sensor_encoder_drive]), float(s[self.ids.sensor_encoder_load])

    # Backlash, belt, friction, motor.
    def backlash_angle(self) -> float:
        """Position inside the backlash, load side (rad): ``-slack / g_il`` for the slack hinge.

        Includes the contact penetration (it may pass ``+-backlash`` by that much);
        for the dead-zone twin ``clip(stretch, -backlash, backlash)`` as in the reduced
        model; 0 without backlash.
        """
        backlash_model = self.twin.backlash_model
        if backlash_model is BacklashModel.SLACK_HINGE:
            return -float(self.data.qpos[self.ids.qpos_slack]) / self._g_il
        if backlash_model is BacklashModel.DEAD_ZONE:
            lo, hi = self.model.tendon_lengthspring[self.ids.load_belt]
            return float(min(max(self.data.ten_length[self.ids.load_belt], lo), hi))
        return 0.0

    def belt_torque(self) -> float:
        """``T``: torque of the idler-to-load belt on the load disc (N m).

        ``K_L (L - clip(L, dead band)) + c_12 L'`` with ``L`` the belt's load-side
        stretch, read from the model's tendon fields (so a per-model parameter is honoured).
        """
        i, m, d = self.ids.load_belt, self.model, self.data
        L, v = d.ten_length[i], d.ten_velocity[i]
        lo, hi = m.tendon_lengthspring[i]
        stretch = L - min(max(L, lo), hi)
        return float(m.tendon_stiffness[i] * stretch + m.tendon_damping[i] * v)

    def friction_drive(self) -> float:
        """``F_d``: LuGre torque at the drive disc (N m), opposing motion; 0 with LuGre off."""
        a = self.ids.force_friction_drive
        return -float(self.data.actuator_force[a]) if a >= 0 else 0.0

    def friction_load(self) -> float:
        """``F_l``: LuGre torque at the load disc (N m), opposing motion; 0 with LuGre off."""
        a = self.ids.force_friction_load
        return -float(self.data.actuator_force[a]) if a >= 0 else 0.0

    def bristles(self) -> tuple[float, float]:
        """LuGre bristle deflections ``(z_d, z_l)`` (rad); zeros with LuGre off."""
        act, ids = self.data.act, self.ids
        z_d = float(act[ids.act_drive]) if ids.act_drive >= 0 else 0.0
        z_l = float(act[ids.act_load]) if ids.act_load >= 0 else 0.0
        return z_d, z_l

    def motor_torque(self) -> float:
        """Torque the motor applies after its force range (N m), as of the last forward pass."""
        return float(self.data.actuator_force[self.ids.force_motor])

    def set_motor_torque(self, tau: float) -> None:
        """Command motor torque ``tau`` (N m); the model's force range saturates it."""
        self.data.ctrl[self.ids.ctrl_motor] = tau

    # Whole-state views.
    def design_state(self) -> np.ndarray:
        """``[theta_d, theta_l, omega_d, omega_l, z_d, z_l]``: ``twin.reduced.model.STATE_NAMES`` order."""
        z_d, z_l = self.bristles()
        return np.array([self.drive_angle(), self.load_angle(), self.drive_velocity(),
                         self.load_velocity(), z_d, z_l])

    def signals(self) -> TwinSignals:
        """The ground-truth sample at the current state (trajectory CSV columns)."""
        return TwinSignals(
            t=float(self.data.time), theta_d=self.drive_angle(), theta_l=self.load_angle(),
            omega_d=self.drive_velocity(), omega_l=self.load_velocity(),
            tau=self.motor_torque(), backlash_angle=self.backlash_angle(),
            friction_d=self.friction_drive(), friction_l=self.friction_load(),
            belt_torque=self.belt_torque(),
        )

    def pose_visuals(self) -> None:
        """Turn a merged (jointless) idler to ``theta_d / g_di`` for drawing; no effect on dynamics."""
        if self.twin.idler is not IdlerModel.MERGED or self.ids.hub_mocap < 0:
            return
        half = 0.5 * self.drive_angle() / self._g_di
        self.data.mocap_quat[self.ids.hub_mocap] = (math.cos(half), 0.0, 0.0, math.sin(half))

    def warnings(self) -> int:
        """Total count of MuJoCo warnings raised on this data."""
        return int(sum(w.number for w in self.mj_data.warning))

