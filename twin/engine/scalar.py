"""The scalar backend: one closed-loop run of a scenario, a sampled controller, a plant, an inertia case.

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

Row ``k`` of the trajectory is the state at ``t_k = k T`` (``T`` the control
period, the loop's ``sample_time``) and the torque held over ``[t_k, t_k + T)``. A run that diverges (non-finite state, a MuJoCo
warning, a runaway angle) stops with :class:`~twin.errors.RunDiverged`, saying when and why.
The plants are the engine's (:mod:`twin.engine.plants`), the loop settings
:class:`~twin.engine.loop.LoopSettings`; :mod:`twin.engine.batch` steps many such runs
together, bit for bit the same.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.design import Design
from twin.engine.loop import RUNAWAY_ANGLE, WARNING_CHECK_SAMPLES, LoopSettings, PlantKind, as_plant_kind
from twin.engine.plants import open_plant
from twin.errors import RunDiverged
from twin.plant.encoders import quantize_angle
from twin.runs.trajectory import TRAJECTORY_COLUMNS, Trajectory
from twin.scenario import Effects, Scenario
from twin.scenario.parameters import InertiaCase


def run_closed_loop(*, scenario: Scenario, design: Design, plant_kind: str | PlantKind,
                    case: InertiaCase, effects: Effects | None = None,
                    label: str | None = None) -> Trajectory:
    """Run ``design`` on ``plant_kind`` at ``case`` for ``scenario.duration`` from rest.

    Parameters
    ----------
    scenario
        Reference, duration, periods and plant parameters.
    design
        The controller; a fresh runtime controller is made from it.
    plant_kind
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
    kind = as_plant_kind(plant_kind) if not isinstance(plant_kind, PlantKind) else plant_kind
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
    body = open_plant(kind, scenario, case, effects)
    r, res, T, n = scenario.reference, loop.encoder_resolution, loop.sample_time, loop.samples
    substeps = loop.substeps
    physics_timestep = T / substeps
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
            applied, backlash_angle, f_d, f_l = body.record(tau)
        elif watched and kind is PlantKind.TWIN:
            (applied, backlash_angle, f_d, f_l), step = body.hold_watched(tau, substeps)
            if step is not None:  # the state at this instant made MuJoCo warn (and reset)
                raise RunDiverged(label=label, time=k * T + step * physics_timestep,
                                  cause=f"{body.fault()}, first raised by the physics step at that time")
        else:
            applied, backlash_angle, f_d, f_l = body.hold(tau, substeps)
        rows.append((k * T, r, theta_d, theta_l, omega_d, omega_l, applied, backlash_angle, f_d, f_l))
    if watched and body.fault():  # raised by the last record()'s forward pass
        raise RunDiverged(label=label, time=n * T, cause=f"{body.fault()}, raised at the last sample")
    return Trajectory.from_array(np.array(rows, dtype=float).reshape(n + 1, len(TRAJECTORY_COLUMNS)))
