"""One closed-loop run: a scenario, a sampled controller, a plant, an inertia case.

The same :class:`~controllers.runtime.RuntimeController` and the same sample
instants drive both plants:

- ``twin``: the MuJoCo twin (:func:`twin.plant.builder.build_twin`), stepped in C
  with ``mj_step(..., nstep=control_substeps)`` between control updates;
- ``reduced``: the paper's reduced nonlinear ODE, integrated by
  :class:`twin.reduced.simulator.ReducedSimulator` (exact bristle update + RK4,
  fixed step ``physics_timestep``; see that module for the accuracy).

The loop effects of :class:`~twin.scenario.Effects` act on both plants alike:
``torque_saturation`` (the controller clips at ``torque_limit``, with
anti-windup), ``encoder_quantization`` (angles read in whole encoder counts
and velocities estimated from them; off: exact angles and velocities) and
``sampling`` (off: the controller runs at every physics step). The mechanism
effects act on the twin only.

Row ``k`` of the trajectory is the state at ``t_k = k T`` and the torque held
over ``[t_k, t_k + T)``. A run that diverges (non-finite state, a MuJoCo
warning, a runaway angle) stops with :class:`RunDiverged`, saying when and why.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from controllers.design import Design
from controllers.runtime import BristleCurve, RuntimeController, VelocitySource
from twin.design.bristle import bristle_curves
from twin.errors import ParameterError, RunDiverged  # noqa: F401 (RunDiverged: raised here, imported from here)
from twin.plant.builder import BacklashModel, build_twin
from twin.plant.encoders import quantize_angle
from twin.plant.physics import TwinPhysics
from twin.reduced.simulator import ReducedSimulator
from twin.runs.trajectory import TRAJECTORY_COLUMNS, Trajectory
from twin.scenario import Effects, Scenario
from twin.scenario.parameters import InertiaCase

# A load angle this far from the reference is a runaway, not a transient (rad).
RUNAWAY_ANGLE = 100.0
# MuJoCo's warning counters are read every this many samples (reading them costs
# ~0.3 ms) and after the last; a warning is reported with that window.
WARNING_CHECK_SAMPLES = 50


class PlantKind(enum.StrEnum):
    """Which plant a run drives."""

    TWIN = "twin"
    REDUCED = "reduced"


def plant_kind(name: str) -> PlantKind:
    """The :class:`PlantKind` called ``name``; :class:`ParameterError` otherwise."""
    try:
        return PlantKind(name)
    except ValueError:
        raise ParameterError("plant", name, "one of " + ", ".join(p.value for p in PlantKind)) from None


@dataclass(frozen=True)
class LoopSettings:
    """How the controller meets the plant, resolved from a scenario's loop effects."""

    sample_time: float  # s
    substeps: int  # physics steps per control sample
    samples: int  # control samples after t = 0
    torque_limit: float | None  # N m, None: unsaturated
    encoder_resolution: float | None  # rad per count, None: exact angles and velocities
    bristle_friction: tuple[BristleCurve, BristleCurve] | None  # LuGre observer; None: eq. 22 filter

    @classmethod
    def from_scenario(cls, scenario: Scenario, effects: Effects) -> "LoopSettings":
        dt = scenario.physics_timestep
        substeps = scenario.control_substeps if effects.sampling else 1
        T = dt * substeps
        return cls(
            sample_time=T, substeps=substeps, samples=int(round(scenario.duration / T)),
            torque_limit=scenario.plant.torque_limit if effects.torque_saturation else None,
            encoder_resolution=scenario.plant.encoder_resolution if effects.encoder_quantization else None,
            bristle_friction=(bristle_curves(scenario.plant)
                              if scenario.design.bristle_observer == "lugre" else None),
        )

    def controller(self, design: Design) -> RuntimeController:
        """A fresh runtime controller for ``design`` under these settings."""
        velocity = VelocitySource.EXACT if self.encoder_resolution is None else VelocitySource.ESTIMATED
        return design.runtime_controller(torque_limit=self.torque_limit, velocity=velocity,
                                         sample_time=self.sample_time,
                                         bristle_friction=self.bristle_friction)


class _TwinPlant:
    """The MuJoCo twin behind the loop's small plant interface.

    :meth:`hold` is :meth:`record` followed by ``nsteps`` steps at ``tau``,
    without the extra forward pass: the first substep's ``mj_step`` runs ``mj_forward`` at
    this very state under ``tau`` (MuJoCo's forward pass reads ``qacc_warmstart``,
    which only the integration writes), so the forces it leaves in ``mjData``
    are the ones :meth:`record` computes, bit for bit. Signals of the state
    itself (``qpos``) are read before that substep, signals of the forward
    pass (forces, tendon lengths) after it.
    """

    def __init__(self, scenario: Scenario, case: InertiaCase, effects: Effects):
        twin = build_twin(plant=scenario.plant, case=case, effects=effects, timestep=scenario.physics_timestep,
                          integrator=scenario.physics_integrator, scene=False)
        self.physics = TwinPhysics.from_twin(twin)
        self.model, self.data = self.physics.mj_model, self.physics.mj_data
        ids = self.physics.ids
        self._qd, self._ql, self._vd, self._vl = ids.qpos_drive, ids.qpos_load, ids.qvel_drive, ids.qvel_load
        self._ctrl = ids.ctrl_motor
        # views into mjData (fixed-size buffers: valid as long as the data lives)
        self._qpos, self._qvel, self._ctrl_buf = self.data.qpos, self.data.qvel, self.data.ctrl
        # the dead-zone twin's gap is the load belt's length: a forward-pass quantity
        self._gap_after_forward = twin.backlash is BacklashModel.DEAD_ZONE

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
        gap = None if self._gap_after_forward else p.backlash_angle()
        self._ctrl_buf[self._ctrl] = tau
        mujoco.mj_step(self.model, self.data)  # its forward pass is record()'s mj_forward
        if gap is None:
            gap = p.backlash_angle()
        out = (p.motor_torque(), gap, p.friction_drive(), p.friction_load())
        if nsteps > 1:
            mujoco.mj_step(self.model, self.data, nstep=nsteps - 1)
        return out

    def hold_watched(self, tau: float, nsteps: int) -> tuple[tuple[float, ...], int | None]:
        """:meth:`hold`, one physics step at a time: also the index of the first step that
        raised a MuJoCo warning (``None``: none did). Bit-identical to :meth:`hold`."""
        p = self.physics
        gap = None if self._gap_after_forward else p.backlash_angle()
        self._ctrl_buf[self._ctrl] = tau
        mujoco.mj_step(self.model, self.data)
        if gap is None:
            gap = p.backlash_angle()
        out = (p.motor_torque(), gap, p.friction_drive(), p.friction_load())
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


class _ReducedPlant:
    """The reduced model's ODE behind the same interface."""

    def __init__(self, scenario: Scenario, case: InertiaCase):
        self.sim = ReducedSimulator(scenario.plant, case, scenario.reduced,
                                    timestep=scenario.physics_timestep)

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


def run_closed_loop(*, scenario: Scenario, design: Design, plant: str | PlantKind,
                    case: InertiaCase, effects: Effects | None = None,
                    label: str | None = None) -> Trajectory:
    """Run ``design`` on ``plant`` at ``case`` for ``scenario.duration`` from rest.

    Parameters
    ----------
    scenario
        Reference, duration, periods and plant parameters.
    design
        The controller; a fresh runtime controller is made from it.
    plant
        ``"twin"`` or ``"reduced"``.
    case
        The inertias (``scenario.box.case(name)`` or any point).
    effects
        Physical and loop effects; ``scenario.effects`` by default.
    label
        Name used in a divergence report.

    Returns
    -------
    Trajectory
        ``samples + 1`` rows at the control instants.

    Raises
    ------
    RunDiverged
        On a non-finite state, a MuJoCo warning or a runaway load angle.
    """
    kind = plant_kind(plant) if not isinstance(plant, PlantKind) else plant
    effects = scenario.effects if effects is None else effects
    label = label or f"{design.name}/{kind.value}/{case.name}"
    try:
        return _run(scenario=scenario, design=design, kind=kind, case=case, effects=effects, label=label,
                    watched=False)
    except _WarningSeen:
        # MuJoCo's warnings are read every WARNING_CHECK_SAMPLES samples; the run is replayed
        # (deterministic) reading them after every physics step, to say when and where
        # the first one was raised
        return _run(scenario=scenario, design=design, kind=kind, case=case, effects=effects, label=label,
                    watched=True)


class _WarningSeen(Exception):
    """A MuJoCo warning was found at a check point (the watched replay locates it)."""


def _run(*, scenario: Scenario, design: Design, kind: PlantKind, case: InertiaCase, effects: Effects,
         label: str, watched: bool) -> Trajectory:
    loop = LoopSettings.from_scenario(scenario, effects)
    ctrl = loop.controller(design)
    body = _TwinPlant(scenario, case, effects) if kind is PlantKind.TWIN else _ReducedPlant(scenario, case)
    r, res, T, n = scenario.reference, loop.encoder_resolution, loop.sample_time, loop.samples
    substeps = loop.substeps
    dt = T / substeps
    rows = []
    for k in range(n + 1):
        theta_d, theta_l, omega_d, omega_l = body.state()
        if not (math.isfinite(theta_d) and math.isfinite(theta_l) and math.isfinite(omega_d)
                and math.isfinite(omega_l)):
            raise RunDiverged(label=label, time=k * T, cause="non-finite state")
        if abs(theta_l - r) > RUNAWAY_ANGLE:
            raise RunDiverged(label=label, time=k * T,
                              cause=f"load angle {theta_l:.4g} rad, more than {RUNAWAY_ANGLE} rad off")
        if not watched and (k % WARNING_CHECK_SAMPLES == 0 or k == n) and body.fault():
            raise _WarningSeen
        if res is None:
            tau = ctrl.step(theta_d, theta_l, r, omega_d, omega_l)
        else:
            tau = ctrl.step(quantize_angle(theta_d, res), quantize_angle(theta_l, res), r)
        if k == n:
            applied, gap, f_d, f_l = body.record(tau)
        elif watched and kind is PlantKind.TWIN:
            (applied, gap, f_d, f_l), step = body.hold_watched(tau, substeps)
            if step is not None:  # the state at this instant made MuJoCo warn (and reset)
                raise RunDiverged(label=label, time=k * T + step * dt,
                                  cause=f"{body.fault()}, first raised by the physics step at that time")
        else:
            applied, gap, f_d, f_l = body.hold(tau, substeps)
        rows.append((k * T, r, theta_d, theta_l, omega_d, omega_l, applied, gap, f_d, f_l))
    if watched and body.fault():  # raised by the last record()'s forward pass
        raise RunDiverged(label=label, time=n * T, cause=f"{body.fault()}, raised at the last sample")
    return Trajectory.from_array(np.array(rows, dtype=float).reshape(n + 1, len(TRAJECTORY_COLUMNS)))


def effects_label(effects: Effects) -> str:
    """Short text naming the effects that are on (``none`` when all are off)."""
    on = [name for name, value in vars(effects).items() if value]
    return ", ".join(on) if on else "none"


