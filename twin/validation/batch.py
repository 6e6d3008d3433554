"""Many closed-loop twin runs stepped together: ``mujoco.batch`` in C, the controllers in numpy.

:func:`run_twin_batch` is :func:`twin.runs.closed_loop.run_closed_loop` on the twin
for ``M`` simulations at once that share the effects and the loop settings
and differ in plant parameters, inertia case and controller: one
:class:`mujoco.batch.Batch` whose simulation ``i`` runs on its own compiled
twin (``Batch.set_models``), and one
:class:`~controllers.runtime_batch.BatchController` whose row ``i`` is the
runtime controller the scalar loop would make. Between two control samples
the batch steps every running simulation ``control_substeps`` times in C.

It reproduces the scalar loop: the same control instants and torques, the
same divergence checks (non-finite state, runaway load angle, MuJoCo warnings
read every :data:`~twin.runs.closed_loop.WARNING_CHECK_SAMPLES` samples) with the
same causes and times (and a MuJoCo error, which the scalar loop would raise,
as a failure); a simulation that fails stops stepping and the others go on.
``tests/validation/test_validation_batch.py`` checks the load angle and the torque
against :func:`~twin.runs.closed_loop.run_closed_loop` bit for bit.

Three physics-preserving choices make the models cheaper to step: the
compiled models carry no geoms (the MJCF's geoms are drawing only: explicit
inertias, ``contype = 0``), the collision stage is disabled, and so are the
sensors (the loop reads ``qpos`` and ``qvel``; 3 % of a step). None changes a
single bit of the state (same test).
"""

from __future__ import annotations

import math
from fractions import Fraction
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import mujoco.batch
import numpy as np

from controllers.design import Design
from controllers.runtime_batch import BatchController
from twin.errors import ParameterError, RunDiverged
from twin.plant.builder import twin_spec
from twin.plant.physics import twin_ids
from twin.runs.closed_loop import RUNAWAY_ANGLE, WARNING_CHECK_SAMPLES, LoopSettings, run_closed_loop
from twin.scenario import Effects, Scenario
from twin.scenario.integration import Integrator
from twin.scenario.parameters import InertiaCase, PlantParams

_EDGE_DIGITS = 9  # as twin.plant.encoders.quantize_angle


@dataclass(frozen=True, eq=False)
class SimSpec:
    """One simulation of a batch: plant parameters, inertia case, controller, and a label."""

    plant: PlantParams
    case: InertiaCase
    design: Design
    label: str


@dataclass(frozen=True)
class Failure:
    """Why and when a run stopped (the :class:`~twin.runs.closed_loop.RunDiverged` of the scalar loop)."""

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


def stripped_twin_model(*, plant: PlantParams, case: InertiaCase, effects: Effects, timestep: float,
                        integrator: Integrator | str = Integrator.IMPLICITFAST) -> mujoco.MjModel:
    """The twin of :func:`twin.plant.builder.build_twin` without geoms, with collisions and sensors disabled.

    The dynamics are the builder's to the bit: inertias are explicit
    (``inertiafromgeom = false``) and no geom collides (``contype = 0``).
    """
    spec = twin_spec(plant=plant, case=case, effects=effects, timestep=timestep, integrator=integrator,
                     scene=False).spec
    for geom in list(spec.geoms):
        spec.delete(geom)
    # no contacts (no geom collides) and no sensors (the batch reads qpos and qvel itself): the same bits
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_SENSOR
    return spec.compile()


# Python's round(q, 9) is correctly rounded, so floor(round(q, 9)) is floor(q) + 1 exactly when q lies
# less than 0.5e-9 (the real number) below the next whole count, and floor(q) otherwise. The gap
# t = (floor(q) + 1) - q is exact in floating point wherever it is small (Sterbenz), so the test is one
# comparison with the double nearest 0.5e-9, made strict or not by which side of the real number it is.
_HALF_EDGE = 0.5 * 10.0**-_EDGE_DIGITS
_HALF_EDGE_ABOVE = Fraction(_HALF_EDGE) > Fraction(1, 2 * 10**_EDGE_DIGITS)


def quantize_angles(angles: np.ndarray, resolution: float) -> np.ndarray:
    """:func:`twin.plant.encoders.quantize_angle` of every entry, vectorized and bit-exact.

    Equal to ``math.floor(round(a / resolution, 9)) * resolution`` for every
    ``a`` (the module comment above says why; ``tests/validation/test_validation_batch.py``
    checks it on angles at and around the count edges).
    """
    q = np.asarray(angles, dtype=float) / resolution
    n = np.floor(q)
    t = (n + 1.0) - q
    bump = (t < _HALF_EDGE) if _HALF_EDGE_ABOVE else (t <= _HALF_EDGE)
    return (n + bump) * resolution


def _warning_cause(warning: np.ndarray) -> str | None:
    """The scalar loop's fault text for one simulation's ``(nwarning, [lastinfo, number])`` counters."""
    for i, (lastinfo, number) in enumerate(warning):
        if number:
            return f"MuJoCo warning {mujoco.mjtWarning(i).name} (step {lastinfo})"
    return None


def _located_failure(scenario: Scenario, sim: "SimSpec", effects: Effects) -> Failure | None:
    """When and where the first MuJoCo warning of ``sim`` was raised: the scalar loop's report
    (:func:`twin.runs.closed_loop.run_closed_loop` replays the run step by step to find it)."""
    from dataclasses import replace

    try:
        run_closed_loop(scenario=replace(scenario, plant=sim.plant), design=sim.design, plant="twin",
                        case=sim.case, effects=effects, label=sim.label)
    except RunDiverged as err:
        return Failure(err.time, err.cause)
    return None


def run_twin_batch(*, scenario: Scenario, sims: Sequence[SimSpec], effects: Effects | None = None,
                   nthread: int = 1) -> list[BatchRun]:
    """Run every simulation of ``sims`` in closed loop on the twin, together.

    Parameters
    ----------
    scenario
        Reference, duration, periods (the plant parameters come from each sim).
    sims
        The simulations; they share ``effects`` (one model structure).
    effects
        Physical and loop effects; ``scenario.effects`` by default.
    nthread
        Threads of the :class:`mujoco.batch.Batch` (results do not depend on it).

    Returns
    -------
    list of BatchRun
        In the order of ``sims``.
    """
    sims = list(sims)
    if not sims:
        raise ParameterError("sims", sims, "at least one simulation")
    effects = scenario.effects if effects is None else effects
    loop = LoopSettings.from_scenario(scenario, effects)
    h = scenario.physics_timestep
    models = [stripped_twin_model(plant=s.plant, case=s.case, effects=effects, timestep=h,
                                  integrator=scenario.physics_integrator) for s in sims]
    ids = twin_ids(models[0])
    M = len(sims)
    batch = mujoco.batch.Batch(models[0], nsim=M, nthread=nthread)
    batch.set_models(models)
    qpos, qvel, ctrl = batch.bind("qpos"), batch.bind("qvel"), batch.bind("ctrl")
    ctrl_law = BatchController.from_controllers([loop.controller(s.design) for s in sims])
    r, res, T, n = scenario.reference, loop.encoder_resolution, loop.sample_time, loop.samples
    rec = np.empty((5, n + 1, M))
    failures: list[Failure | None] = [None] * M
    stopped = np.full(M, n + 1)  # first row not recorded
    active = np.ones(M, dtype=bool)
    running = None  # ids passed to Batch.step; None: every simulation
    reference = np.full(M, r)
    warning_numbers = batch.warning[:, :, 1]

    def fail(i: int, k: int, cause: str) -> None:
        nonlocal running
        failures[i] = Failure(k * T, cause)
        stopped[i] = k
        active[i] = False
        running = np.flatnonzero(active)

    with np.errstate(all="ignore"):  # a failed simulation's law runs on with garbage, unread
        for k in range(n + 1):
            theta_d, theta_l = qpos[:, ids.qpos_drive], qpos[:, ids.qpos_load]
            omega_d, omega_l = qvel[:, ids.qvel_drive], qvel[:, ids.qvel_load]
            # one cheap test for the common case, the scalar loop's exact checks when it trips
            suspect = active & ~(np.isfinite(theta_d + theta_l + omega_d + omega_l)
                                 & (np.abs(theta_l - r) <= RUNAWAY_ANGLE))
            for i in (np.flatnonzero(suspect) if suspect.any() else ()):
                if not all(math.isfinite(v) for v in (theta_d[i], theta_l[i], omega_d[i], omega_l[i])):
                    fail(i, k, "non-finite state")
                elif abs(theta_l[i] - r) > RUNAWAY_ANGLE:
                    fail(i, k, f"load angle {theta_l[i]:.4g} rad, more than {RUNAWAY_ANGLE} rad off")
            if k % WARNING_CHECK_SAMPLES == 0 or k == n:
                since = max(0, k - WARNING_CHECK_SAMPLES) * T
                warned = active & warning_numbers.any(axis=1)
                for i in (np.flatnonzero(warned) if warned.any() else ()):
                    fail(i, k, f"{_warning_cause(batch.warning[i])}, raised after t = {since:.4f} s")
                    failures[i] = _located_failure(scenario, sims[i], effects) or failures[i]
            if res is None:
                tau = ctrl_law.step(theta_d, theta_l, reference, omega_d, omega_l)
            else:
                tau = ctrl_law.step(quantize_angles(theta_d, res), quantize_angles(theta_l, res), reference)
            rec[0, k], rec[1, k], rec[2, k], rec[3, k], rec[4, k] = theta_d, theta_l, omega_d, omega_l, tau
            if k < n and (running is None or running.size):
                ctrl[:, ids.ctrl_motor] = tau
                try:
                    batch.step(ids=running, nstep=loop.substeps)
                except mujoco.batch.SimulationError as err:  # the others ran to completion
                    for i in err.ids:
                        fail(int(i), k + 1, f"MuJoCo error: {batch.error(int(i))}")
    for i in np.flatnonzero(stopped <= n):
        rec[:, stopped[i]:, i] = np.nan
    t = np.arange(n + 1) * T
    return [BatchRun(label=s.label, t=t, theta_d=rec[0, :, i], theta_l=rec[1, :, i], omega_d=rec[2, :, i],
                     omega_l=rec[3, :, i], tau=rec[4, :, i], failure=failures[i])
            for i, s in enumerate(sims)]
