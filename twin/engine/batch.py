"""Many closed-loop twin runs stepped together: ``mujoco.batch`` in C, the controllers in numpy.

:func:`run_twin_batch` is :func:`twin.engine.scalar.run_closed_loop` on the twin
for ``M`` simulations at once that share the loop settings and differ in
plant parameters, inertia case, controller and mechanism effects: one
:class:`mujoco.batch.Batch` per model structure (set of effects), whose
simulation ``i`` runs on its own compiled twin (``Batch.set_models``), all
stepped in the same loop, and one
:class:`~controllers.runtime_batch.BatchController` whose row ``i`` is the
runtime controller the scalar loop would make. Between two control samples
the batch steps every running simulation ``control_substeps`` times in C.

It reproduces the scalar loop: the same control instants and torques, the
same divergence checks (non-finite state, runaway load angle, MuJoCo warnings
read every :data:`~twin.engine.loop.WARNING_CHECK_SAMPLES` samples) with the
same causes and times (and a MuJoCo error, which the scalar loop would raise,
as a failure); a simulation that fails stops stepping and the others go on.
``tests/engine/test_engine_backends.py`` checks the load angle and the torque
against :func:`~twin.engine.scalar.run_closed_loop` bit for bit.

Three physics-preserving choices make the models cheaper to step: the
compiled models carry no geoms (the MJCF's geoms are drawing only: explicit
inertias, ``contype = 0``), the collision stage is disabled, and so are the
sensors (the loop reads ``qpos`` and ``qvel``; 3 % of a step). None changes a
single bit of the state (same test).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import mujoco.batch
import numpy as np

from controllers.design import Design
from controllers.runtime_batch import BatchController
from twin.errors import ParameterError, RunDiverged
from twin.plant.builder import twin_spec
from twin.plant.encoders import quantize_angles
from twin.plant.physics import twin_ids
from twin.engine.loop import RUNAWAY_ANGLE, WARNING_CHECK_SAMPLES, LoopSettings
from twin.engine.scalar import run_closed_loop
from twin.scenario import Effects, Scenario
from twin.scenario.integration import Integrator
from twin.scenario.parameters import InertiaCase, PlantParams

@dataclass(frozen=True, eq=False)
class SimSpec:
    """One simulation of a batch: plant parameters, inertia case, controller, and a label."""

    plant: PlantParams
    case: InertiaCase
    design: Design
    label: str


@dataclass(frozen=True)
class Failure:
    """Why and when a run stopped (the :class:`~twin.errors.RunDiverged` of the scalar loop)."""

    time: float  # s
    cause: str

    def to_dict(self) -> dict:
        return {"time": self.time, "cause": self.cause}


@dataclass(frozen=True, eq=False)
class BatchRun:
    """One simulation's record at the control instants (``samples + 1`` rows).

    Rows from a failure on are ``nan``; ``failure`` is ``None`` for a run that
    reached the end.
    """

    label: str
    t: np.ndarray
    theta_d: np.ndarray
    theta_l: np.ndarray
    omega_d: np.ndarray
    omega_l: np.ndarray
    tau: np.ndarray
    failure: Failure | None

    @property
    def ok(self) -> bool:
        return self.failure is None


def law_torque(ctrl_law: BatchController, res, reference, theta_d, theta_l, omega_d, omega_l) -> np.ndarray:
    """Every sim's torque from the runtime law: exact angles and velocities when ``res`` is ``None``, else the
    encoder counts at resolution ``res`` (the law then estimates the velocities itself)."""
    if res is None:
        return ctrl_law.step(theta_d, theta_l, reference, omega_d, omega_l)
    return ctrl_law.step(quantize_angles(theta_d, res), quantize_angles(theta_l, res), reference)


def stripped_twin_model(*, plant: PlantParams, case: InertiaCase, effects: Effects, physics_timestep: float,
                        integrator: Integrator | str = Integrator.IMPLICITFAST) -> mujoco.MjModel:
    """The twin of :func:`twin.plant.builder.build_twin` without geoms, with collisions and sensors disabled.

    The dynamics are the builder's to the bit: inertias are explicit
    (``inertiafromgeom = false``) and no geom collides (``contype = 0``).
    """
    spec = twin_spec(plant=plant, case=case, effects=effects, physics_timestep=physics_timestep, integrator=integrator,
                     scene=False).spec
    for geom in list(spec.geoms):
        spec.delete(geom)
    # no contacts (no geom collides) and no sensors (the batch reads qpos and qvel itself): the same bits
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_SENSOR
    return spec.compile()


def _warning_cause(warning: np.ndarray) -> str | None:
    """The scalar loop's fault text for one simulation's ``(nwarning, [lastinfo, number])`` counters."""
    for i, (lastinfo, number) in enumerate(warning):
        if number:
            return f"MuJoCo warning {mujoco.mjtWarning(i).name} (step {lastinfo})"
    return None


def _located_failure(scenario: Scenario, sim: "SimSpec", effects: Effects) -> Failure | None:
    """When and where the first MuJoCo warning of ``sim`` was raised: the scalar loop's report
    (:func:`twin.engine.scalar.run_closed_loop` replays the run step by step to find it)."""
    from dataclasses import replace

    try:
        run_closed_loop(scenario=replace(scenario, plant=sim.plant), design=sim.design, plant_kind="twin",
                        case=sim.case, effects=effects, label=sim.label)
    except RunDiverged as err:
        return Failure(err.time, err.cause)
    return None


def _loop_key(loop: LoopSettings) -> tuple:
    """What simulations stepped in one loop must share: every loop setting but the torque limit
    (each law clips at its own)."""
    return (loop.sample_time, loop.substeps, loop.samples, loop.encoder_resolution, loop.bristle_friction)


def shared_loop(scenario: Scenario, per_sim: Sequence[Effects]) -> tuple[dict[Effects, LoopSettings], LoopSettings]:
    """The loop settings of each set of effects in ``per_sim``, and the one loop they all share.

    Raises
    ------
    ParameterError
        Effects that do not share the loop (sampling, encoder quantization).
    """
    loops = {e: LoopSettings.from_scenario(scenario, e) for e in dict.fromkeys(per_sim)}
    if len({_loop_key(loop) for loop in loops.values()}) != 1:
        raise ParameterError("effects", sorted({str(_loop_key(loop)) for loop in loops.values()}),
                             "effects that share the loop (sampling, encoder quantization) in one batch")
    return loops, next(iter(loops.values()))


@dataclass(eq=False)
class _Group:
    """The simulations of one model structure (one set of effects): one :class:`mujoco.batch.Batch`."""

    index: np.ndarray  # their positions in the call's order
    sel: slice | np.ndarray  # the same, as a slice where they are contiguous (a cheaper gather)
    effects: Effects
    batch: mujoco.batch.Batch
    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    ids: object  # TwinIds
    running: np.ndarray | None = None  # local ids passed to Batch.step; None: every simulation


def effects_per_sim(scenario: Scenario, sims: Sequence[SimSpec],
                    effects: Effects | Sequence[Effects] | None) -> list[Effects]:
    """The effects of each sim: ``effects`` for every one (``scenario.effects`` by default) or one per sim.

    Raises
    ------
    ParameterError
        No sims, or a sequence of effects that is not one :class:`Effects` per sim.
    """
    if not sims:
        raise ParameterError("sims", list(sims), "at least one simulation")
    if effects is None or isinstance(effects, Effects):
        return [scenario.effects if effects is None else effects] * len(sims)
    per_sim = list(effects)
    if len(per_sim) != len(sims) or not all(isinstance(e, Effects) for e in per_sim):
        raise ParameterError("effects", f"{len(per_sim)} items", f"one Effects or {len(sims)} Effects, one per sim")
    return per_sim


def run_twin_batch(*, scenario: Scenario, sims: Sequence[SimSpec],
                   effects: Effects | Sequence[Effects] | None = None, nthread: int = 1) -> list[BatchRun]:
    """Run every simulation of ``sims`` in closed loop on the twin, together.

    Parameters
    ----------
    scenario
        Reference, duration, periods (the plant parameters come from each sim).
    sims
        The simulations.
    effects
        Physical and loop effects: one for every sim (``scenario.effects`` by
        default), or one per sim. Sims with different mechanism effects are
        different model structures, each stepped by its own
        :class:`mujoco.batch.Batch` in the same loop; they must share the loop
        (sampling, quantization: every loop setting but the torque limit).
    nthread
        Threads of each :class:`mujoco.batch.Batch` (results do not depend on it).

    Returns
    -------
    list of BatchRun
        In the order of ``sims``.
    """
    sims = list(sims)
    per_sim = effects_per_sim(scenario, sims, effects)
    loops, loop = shared_loop(scenario, per_sim)
    h = scenario.physics_timestep
    M = len(sims)
    groups: list[_Group] = []
    for e in loops:
        index = np.array([i for i, f in enumerate(per_sim) if f == e])
        models = [stripped_twin_model(plant=sims[i].plant, case=sims[i].case, effects=e, physics_timestep=h,
                                      integrator=scenario.physics_integrator) for i in index]
        batch = mujoco.batch.Batch(models[0], nsim=len(models), nthread=nthread)
        batch.set_models(models)
        contiguous = index[-1] - index[0] + 1 == index.size
        groups.append(_Group(index=index, sel=slice(index[0], index[-1] + 1) if contiguous else index,
                             effects=e, batch=batch, qpos=batch.bind("qpos"), qvel=batch.bind("qvel"),
                             ctrl=batch.bind("ctrl"), ids=twin_ids(models[0])))
    single = len(groups) == 1
    ctrl_law = BatchController.from_controllers([loops[e].controller(s.design) for s, e in zip(sims, per_sim)])
    r, res, sample_time, n = scenario.reference, loop.encoder_resolution, loop.sample_time, loop.samples
    rec = np.empty((5, n + 1, M))
    failures: list[Failure | None] = [None] * M
    stopped = np.full(M, n + 1)  # first row not recorded
    active = np.ones(M, dtype=bool)
    reference = np.full(M, r)
    where = {int(i): (g, local) for g in groups for local, i in enumerate(g.index)}  # call position -> group
    gathered = np.empty((4, M))  # theta_d, theta_l, omega_d, omega_l of every group (several groups)

    def fail(i: int, k: int, cause: str) -> None:
        failures[i] = Failure(k * sample_time, cause)
        stopped[i] = k
        active[i] = False
        g, _ = where[i]
        g.running = np.flatnonzero(active[g.index])

    with np.errstate(all="ignore"):  # a failed simulation's law runs on with garbage, unread
        for k in range(n + 1):
            if single:
                g = groups[0]
                theta_d, theta_l = g.qpos[:, g.ids.qpos_drive], g.qpos[:, g.ids.qpos_load]
                omega_d, omega_l = g.qvel[:, g.ids.qvel_drive], g.qvel[:, g.ids.qvel_load]
            else:
                for g in groups:
                    gathered[0, g.sel], gathered[1, g.sel] = g.qpos[:, g.ids.qpos_drive], g.qpos[:, g.ids.qpos_load]
                    gathered[2, g.sel], gathered[3, g.sel] = g.qvel[:, g.ids.qvel_drive], g.qvel[:, g.ids.qvel_load]
                theta_d, theta_l, omega_d, omega_l = gathered
            # one cheap test for the common case, the scalar loop's exact checks when it trips
            suspect = active & ~(np.isfinite(theta_d + theta_l + omega_d + omega_l)
                                 & (np.abs(theta_l - r) <= RUNAWAY_ANGLE))
            for i in (np.flatnonzero(suspect) if suspect.any() else ()):
                if not all(math.isfinite(v) for v in (theta_d[i], theta_l[i], omega_d[i], omega_l[i])):
                    fail(i, k, "non-finite state")
                elif abs(theta_l[i] - r) > RUNAWAY_ANGLE:
                    fail(i, k, f"load angle {theta_l[i]:.4g} rad, more than {RUNAWAY_ANGLE} rad off")
            if k % WARNING_CHECK_SAMPLES == 0 or k == n:
                since = max(0, k - WARNING_CHECK_SAMPLES) * sample_time
                for g in groups:
                    warned = active[g.index] & g.batch.warning[:, :, 1].any(axis=1)
                    for local in (np.flatnonzero(warned) if warned.any() else ()):
                        i = int(g.index[local])
                        fail(i, k, f"{_warning_cause(g.batch.warning[local])}, raised after t = {since:.4f} s")
                        failures[i] = _located_failure(scenario, sims[i], g.effects) or failures[i]
            tau = law_torque(ctrl_law, res, reference, theta_d, theta_l, omega_d, omega_l)
            rec[0, k], rec[1, k], rec[2, k], rec[3, k], rec[4, k] = theta_d, theta_l, omega_d, omega_l, tau
            if k < n:
                for g in groups:
                    if g.running is not None and not g.running.size:
                        continue
                    g.ctrl[:, g.ids.ctrl_motor] = tau if single else tau[g.sel]
                    try:
                        g.batch.step(ids=g.running, nstep=loop.substeps)
                    except mujoco.batch.SimulationError as err:  # the others ran to completion
                        for local in err.ids:
                            fail(int(g.index[int(local)]), k + 1, f"MuJoCo error: {g.batch.error(int(local))}")
    for i in np.flatnonzero(stopped <= n):
        rec[:, stopped[i]:, i] = np.nan
    t = np.arange(n + 1) * sample_time
    return [BatchRun(label=s.label, t=t, theta_d=rec[0, :, i], theta_l=rec[1, :, i], omega_d=rec[2, :, i],
                     omega_l=rec[3, :, i], tau=rec[4, :, i], failure=failures[i])
            for i, s in enumerate(sims)]
