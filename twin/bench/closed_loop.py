"""Closed-loop bench: the twin's run against raw ``mj_step`` replaying its torques, and the
reduced model's run of the same length (:mod:`twin.bench`, 2).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco

from twin.bench.timing import timed
from twin.plant.builder import build_twin
from twin.plant.physics import TwinPhysics
from twin.engine.loop import LoopSettings
from twin.engine.scalar import run_closed_loop
from twin.scenario import Scenario


@dataclass(frozen=True)
class ClosedLoopBench:
    """The twin's closed loop against raw stepping, and the reduced model (s, best of ``repeats``)."""

    controller: str
    case: str
    seconds: float  # simulated
    physics_steps: int
    control_samples: int
    repeats: int
    twin_s: float  # run_closed_loop on the twin, building the model included
    build_s: float  # build_twin + TwinPhysics alone (part of twin_s)
    raw_step_s: float  # mj_step replaying the run's torques: the same states, no controller
    raw_rest_s: float  # one mj_step(nstep=physics_steps) call from rest at zero torque
    reduced_s: float  # run_closed_loop on the reduced model
    twin_over_raw: float  # twin_s / raw_step_s: the controller and bookkeeping overhead
    twin_over_raw_rest: float  # twin_s / raw_rest_s
    reduced_over_twin: float  # reduced_s / twin_s
    raw_step_us: float  # raw_step_s per physics step, microseconds
    replay_exact: bool  # the replay reached the run's final state bit for bit


def replay_torques(model: mujoco.MjModel, ids, torques: Sequence[float], substeps: int) -> mujoco.MjData:
    data = mujoco.MjData(model)
    ctrl, motor, step = data.ctrl, ids.ctrl_motor, mujoco.mj_step
    for tau in torques:
        ctrl[motor] = tau
        step(model, data, nstep=substeps)
    return data


def bench_closed_loop(scenario: Scenario, design, *, repeats: int, case: str | None = None) -> ClosedLoopBench:
    """Time :func:`~twin.engine.scalar.run_closed_loop` of ``design`` at ``case`` (:mod:`twin.bench`, 2)."""
    c = scenario.box.paper_case() if case is None else scenario.box.case(case)
    effects = scenario.effects
    loop = LoopSettings.from_scenario(scenario, effects)
    steps = loop.samples * loop.substeps

    def twin_run():
        return run_closed_loop(scenario=scenario, design=design, plant_kind="twin", case=c)

    def build():
        twin = build_twin(plant=scenario.plant, case=c, effects=effects, physics_timestep=scenario.physics_timestep,
                          integrator=scenario.physics_integrator, scene=False)
        return twin, TwinPhysics.from_twin(twin)

    twin, physics = build()
    model, ids = twin.model, physics.ids
    trajectory = twin_run()  # warm-up, and the torques to replay
    torques = trajectory.tau[:-1].tolist()

    def rest():
        mujoco.mj_step(model, mujoco.MjData(model), nstep=steps)

    best = {"twin": math.inf, "build": math.inf, "raw": math.inf, "rest": math.inf, "reduced": math.inf}
    data = None
    for _ in range(repeats):
        for key, fn in (("twin", twin_run), ("raw", lambda: replay_torques(model, ids, torques, loop.substeps)),
                        ("rest", rest), ("build", build),
                        ("reduced", lambda: run_closed_loop(scenario=scenario, design=design,
                                                            plant_kind="reduced", case=c))):
            seconds, result = timed(fn)
            best[key] = min(best[key], seconds)
            if key == "raw":
                data = result
    exact = bool(data.qpos[ids.qpos_load] == trajectory.theta_l[-1]
                 and data.qpos[ids.qpos_drive] == trajectory.theta_d[-1]
                 and data.qvel[ids.qvel_load] == trajectory.omega_l[-1])
    return ClosedLoopBench(
        controller=design.name, case=c.name, seconds=loop.samples * loop.sample_time, physics_steps=steps,
        control_samples=loop.samples, repeats=repeats, twin_s=best["twin"], build_s=best["build"],
        raw_step_s=best["raw"], raw_rest_s=best["rest"], reduced_s=best["reduced"],
        twin_over_raw=best["twin"] / best["raw"], twin_over_raw_rest=best["twin"] / best["rest"],
        reduced_over_twin=best["reduced"] / best["twin"], raw_step_us=best["raw"] / steps * 1e6,
        replay_exact=exact)
