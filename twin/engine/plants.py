"""One plant interface in one vocabulary, implemented by the MuJoCo twin and by the reduced model.

A sampled loop sees a plant through four calls (:class:`Plant`): its state
``(theta_d, theta_l, omega_d, omega_l)`` at a control instant; :meth:`~Plant.record`,
what the trajectory records at that instant under a torque ``tau`` (the torque
applied, the backlash angle, the two friction torques); :meth:`~Plant.hold`, that
record followed by ``nsteps`` physics steps at ``tau`` (a zero-order hold); and
:meth:`~Plant.fault`, a MuJoCo warning in words (``None``: none). :class:`TwinPlant`
steps the twin of :func:`twin.plant.builder.build_twin` in C; :class:`ReducedPlant`
integrates the paper's reduced ODE (:class:`twin.reduced.simulator.ReducedSimulator`).
:func:`open_plant` makes either for a scenario, a :class:`~twin.engine.loop.PlantKind`
and an inertia case.
"""

from __future__ import annotations

from typing import Protocol

import mujoco
import numpy as np

from twin.engine.loop import PlantKind
from twin.plant.builder import BacklashModel, build_twin
from twin.plant.physics import TwinPhysics
from twin.reduced.simulator import ReducedSimulator
from twin.scenario import Effects, Scenario
from twin.scenario.parameters import InertiaCase


class Plant(Protocol):
    """What a sampled loop reads from and does to a plant (the names are the trajectory's)."""

    def state(self) -> tuple[float, float, float, float]:
        """``(theta_d, theta_l, omega_d, omega_l)`` now (rad, rad/s)."""

    def record(self, tau: float) -> tuple[float, ...]:
        """``(tau, backlash_angle, friction_d, friction_l)`` at the current state under ``tau``."""

    def hold(self, tau: float, nsteps: int) -> tuple[float, ...]:
        """:meth:`record` of the current state, then ``nsteps >= 1`` physics steps at ``tau``."""

    def fault(self) -> str | None:
        """The first MuJoCo warning raised so far, in words; ``None``: none."""


def open_plant(kind: PlantKind, scenario: Scenario, case: InertiaCase, effects: Effects) -> Plant:
    """The plant of ``kind`` for ``scenario`` at ``case``, at rest (``effects``: the twin's mechanism)."""
    return TwinPlant(scenario, case, effects) if kind is PlantKind.TWIN else ReducedPlant(scenario, case)


class TwinPlant:
    """The MuJoCo twin behind the engine's plant interface (:class:`Plant`).

    :meth:`hold` is :meth:`record` followed by ``nsteps`` steps at ``tau``,
    without the extra forward pass: the first substep's ``mj_step`` runs ``mj_forward`` at
    this very state under ``tau`` (MuJoCo's forward pass reads ``qacc_warmstart``,
    which only the integration writes), so the forces it leaves in ``mjData``
    are the ones :meth:`record` computes, bit for bit. Signals of the state
    itself (``qpos``) are read before that substep, signals of the forward
    pass (forces, tendon lengths) after it.
    """

    def __init__(self, scenario: Scenario, case: InertiaCase, effects: Effects):
        twin = build_twin(plant=scenario.plant, case=case, effects=effects, physics_timestep=scenario.physics_timestep,
                          integrator=scenario.physics_integrator, scene=False)
        self.physics = TwinPhysics.from_twin(twin)
        self.model, self.data = self.physics.mj_model, self.physics.mj_data
        ids = self.physics.ids
        self._qd, self._ql, self._vd, self._vl = ids.qpos_drive, ids.qpos_load, ids.qvel_drive, ids.qvel_load
        self._ctrl = ids.ctrl_motor
        # views into mjData (fixed-size buffers: valid as long as the data lives)
        self._qpos, self._qvel, self._ctrl_buf = self.data.qpos, self.data.qvel, self.data.ctrl
        # the dead-zone twin's backlash angle is the load belt's length: a forward-pass quantity
        self._backlash_angle_after_forward = twin.backlash_model is BacklashModel.DEAD_ZONE

    def state(self) -> tuple[float, float, float, float]:
        q, v = self._qpos, self._qvel
        return float(q[self._qd]), float(q[self._ql]), float(v[self._vd]), float(v[self._vl])

    def record(self, tau: float) -> tuple[float, ...]:
        """``(tau, backlash_angle, friction_d, friction_l)`` at the current state under ``tau``."""
        self._ctrl_buf[self._ctrl] = tau
        mujoco.mj_forward(self.model, self.data)  # forces of *this* state, not the last substep's
        p = self.physics
        return p.motor_torque(), p.backlash_angle(), p.friction_drive(), p.friction_load()

    def hold(self, tau: float, nsteps: int) -> tuple[float, ...]:
        """:meth:`record` of the current state, then ``nsteps >= 1`` steps at ``tau``."""
        p = self.physics
        backlash_angle = None if self._backlash_angle_after_forward else p.backlash_angle()
        self._ctrl_buf[self._ctrl] = tau
        mujoco.mj_step(self.model, self.data)  # its forward pass is record()'s mj_forward
        if backlash_angle is None:
            backlash_angle = p.backlash_angle()
        out = (p.motor_torque(), backlash_angle, p.friction_drive(), p.friction_load())
        if nsteps > 1:
            mujoco.mj_step(self.model, self.data, nstep=nsteps - 1)
        return out

    def hold_watched(self, tau: float, nsteps: int) -> tuple[tuple[float, ...], int | None]:
        """:meth:`hold`, one physics step at a time: also the index of the first step that
        raised a MuJoCo warning (``None``: none did). Bit-identical to :meth:`hold`."""
        p = self.physics
        backlash_angle = None if self._backlash_angle_after_forward else p.backlash_angle()
        self._ctrl_buf[self._ctrl] = tau
        mujoco.mj_step(self.model, self.data)
        if backlash_angle is None:
            backlash_angle = p.backlash_angle()
        out = (p.motor_torque(), backlash_angle, p.friction_drive(), p.friction_load())
        for i in range(nsteps):
            if i > 0:
                mujoco.mj_step(self.model, self.data)
            if self.data.warning.number.any():
                return out, i
        return out, None

    def fault(self) -> str | None:
        hits = np.flatnonzero(self.data.warning.number)
        return describe_warning(self.model, self.data, int(hits[0])) if hits.size else None


def describe_warning(model: mujoco.MjModel, data: mujoco.MjData, index: int) -> str:
    """MuJoCo warning ``index`` in words, with the element it names (joint, actuator) by name.

    ``warning.lastinfo`` is a DOF index for ``mjWARN_BADQACC``/``BADQVEL``, a
    ``qpos`` address for ``BADQPOS`` and an actuator index for ``BADCTRL``.
    """
    kind = mujoco.mjtWarning(index)
    info = int(data.warning.lastinfo[index])
    W = mujoco.mjtWarning
    element = None
    if kind in (W.mjWARN_BADQACC, W.mjWARN_BADQVEL) and 0 <= info < model.nv:
        element = ("joint", int(model.dof_jntid[info]), mujoco.mjtObj.mjOBJ_JOINT)
    elif kind is W.mjWARN_BADQPOS and 0 <= info < model.nq:
        joint = int(np.flatnonzero(model.jnt_qposadr <= info)[-1])
        element = ("joint", joint, mujoco.mjtObj.mjOBJ_JOINT)
    elif kind is W.mjWARN_BADCTRL and 0 <= info < model.nu:
        element = ("actuator", info, mujoco.mjtObj.mjOBJ_ACTUATOR)
    text = f"MuJoCo warning {kind.name}"
    if element is not None:
        word, i, obj = element
        name = mujoco.mj_id2name(model, obj, i) or f"#{i}"
        text += f" at the {word} {name!r}"
    return text


class ReducedPlant:
    """The reduced model's ODE behind the same interface (:class:`Plant`)."""

    def __init__(self, scenario: Scenario, case: InertiaCase):
        self.sim = ReducedSimulator(scenario.plant, case, scenario.reduced,
                                    physics_timestep=scenario.physics_timestep)

    def state(self) -> tuple[float, float, float, float]:
        x = self.sim.state
        return x[0], x[1], x[2], x[3]

    def record(self, tau: float) -> tuple[float, ...]:
        s = self.sim
        f_d, f_l = s.model.friction(s.state)  # what s.friction_d, s.friction_l return, in one call
        return tau, s.backlash_angle, f_d, f_l

    def hold(self, tau: float, nsteps: int) -> tuple[float, ...]:
        out = self.record(tau)
        self.sim.advance(tau, nsteps)
        return out

    def fault(self) -> str | None:
        return None
