"""How fast the Monte Carlo sweep runs: one at a time, batched, on every core.

:func:`measure_throughput` times the same ``samples`` perturbed plants (each
run by every controller for ``duration`` seconds of simulated time, at the
Monte Carlo's physics step and integrator, ``[validation.monte_carlo]``) three ways:

``one_by_one``
    :func:`twin.engine.scalar.run_closed_loop` on the twin, one run after the
    other (Python loop, one ``mj_step(nstep=substeps)`` call per control
    sample) - the twin runs alone, no prediction.
``batched``
    :func:`twin.engine.batch.run_twin_batch` of every run at once in this
    process (one ``mujoco.batch`` of all of them, one thread, the controllers
    in numpy) - the twin runs alone.
``sweep_serial`` and ``sweep_all_cores``
    The validation's own sweep (:func:`twin.validation.montecarlo.run_chunk`:
    twin batch, the reduced model's prediction, metrics, mismatch): in this
    process, and over a process pool of ``workers`` processes (started and
    warmed up before the clock starts).

Wall-clock times: run it on a quiet machine. Not used by any test (no timed tests).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace

from twin.design.designs import design_all
from twin.engine.scalar import run_closed_loop
from twin.errors import RunDiverged
from twin.scenario import Scenario
from twin.engine.batch import SimSpec, run_twin_batch
from twin.process.cores import cores
from twin.process.executors import open_executor
from twin.validation.montecarlo import chunk_tasks, run_chunk, sample_key
from twin.validation.sampling import draw_sample
from twin.validation.tasks import PRELOAD
from twin.engine.sweep import Task, run_tasks


@dataclass(frozen=True)
class Throughput:
    """Seconds per way of running ``samples`` x ``controllers`` twin runs of ``duration`` s."""

    samples: int
    controllers: int
    duration: float  # simulated s per run
    physics_steps: int  # per run
    workers: int
    one_by_one_s: float
    batched_s: float
    sweep_serial_s: float
    sweep_all_cores_s: float

    @property
    def runs(self) -> int:
        return self.samples * self.controllers

    def samples_per_second(self, seconds: float) -> float:
        return self.samples / seconds

    def us_per_step(self, seconds: float) -> float:
        """Wall microseconds per physics step of one run (all runs added)."""
        return 1e6 * seconds / (self.runs * self.physics_steps)

    def to_dict(self) -> dict:
        out = asdict(self)
        for way in ("one_by_one", "batched", "sweep_serial", "sweep_all_cores"):
            s = getattr(self, f"{way}_s")
            out[f"{way}_samples_per_s"] = self.samples_per_second(s)
            out[f"{way}_runs_per_s"] = self.runs / s
            out[f"{way}_us_per_step"] = self.us_per_step(s)
        return out

    def format(self) -> str:
        lines = [f"{self.samples} samples x {self.controllers} controllers, {self.duration:g} s each "
                 f"({self.physics_steps} physics steps per run); all cores = {self.workers} processes"]
        for way, label in (("one_by_one", "one by one (run_closed_loop)"), ("batched", "batched (mujoco.batch)"),
                           ("sweep_serial", "sweep, one process"), ("sweep_all_cores", "sweep, all cores")):
            s = getattr(self, f"{way}_s")
            lines.append(f"  {label:32s} {s:8.2f} s  {self.samples_per_second(s):7.2f} samples/s  "
                         f"{self.runs / s:7.2f} runs/s  {self.us_per_step(s):6.2f} us/step")
        return "\n".join(lines)


def measure_throughput(*, samples: int = 8, duration: float = 5.0, workers: int | None = None,
                       scenario: Scenario | None = None, designs: dict | None = None) -> Throughput:
    """Time the four ways of running the same sweep (module docstring).

    Parameters
    ----------
    samples
        Perturbed plants (each run by every controller).
    duration
        Simulated seconds per run.
    workers
        Processes for the all-cores sweep (default: every core).
    scenario, designs
        The scenario (default: the paper's, with ``duration``) and its designs
        (default: :func:`twin.design.designs.design_all`).
    """
    base = scenario or Scenario()
    mc = replace(base.validation.monte_carlo, samples=samples,
                 chunk_size=max(1, -(-samples // (workers or cores()))))
    sc = replace(base, duration=duration, validation=replace(base.validation, monte_carlo=mc))
    designs = design_all(base) if designs is None else designs
    drawn = [draw_sample(sc, i, replace(mc, fault_samples=())) for i in range(samples)]
    sims = [SimSpec(plant=s.plant, case=s.case, design=d, label=f"{n}/{s.name}") for s in drawn
            for n, d in designs.items()]

    at_step = sc.monte_carlo_scenario()  # the twin runs at the Monte Carlo's step, as run_chunk runs them
    t0 = time.perf_counter()
    for sim in sims:
        try:
            run_closed_loop(scenario=replace(at_step, plant=sim.plant), design=sim.design, plant_kind="twin",
                            case=sim.case)
        except RunDiverged:
            pass
    one_by_one = time.perf_counter() - t0

    t0 = time.perf_counter()
    run_twin_batch(scenario=at_step, sims=sims)
    batched = time.perf_counter() - t0

    t0 = time.perf_counter()
    for task in chunk_tasks(sc, designs, range(samples)):
        run_chunk(task)
    serial = time.perf_counter() - t0

    n = workers or cores()
    with open_executor("local", workers=n, preload=PRELOAD) as ex:
        list(ex.map(_noop, range(n)))  # the pool is up before the clock starts
        tasks = [Task(run_chunk, t, tuple(sample_key(i) for i in t.indices), "chunk")
                 for t in chunk_tasks(sc, designs, range(samples))]
        t0 = time.perf_counter()
        run_tasks(ex, tasks)
        all_cores = time.perf_counter() - t0
    return Throughput(samples=samples, controllers=len(designs), duration=duration,
                      physics_steps=round(duration / at_step.physics_timestep), workers=n,
                      one_by_one_s=one_by_one, batched_s=batched, sweep_serial_s=serial,
                      sweep_all_cores_s=all_cores)


def _noop(i: int) -> int:
    return i
