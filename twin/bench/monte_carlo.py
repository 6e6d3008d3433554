"""Monte Carlo bench: the validation's sweep in samples per second, and its stepping floor."""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from controllers.registry import paper_names
from twin.bench.closed_loop import replay_torques
from twin.bench.timing import TARGET_SAMPLES, best_time, timed
from twin.plant.physics import twin_ids
from twin.engine.loop import LoopSettings
from twin.engine.scalar import run_closed_loop
from twin.scenario import Scenario
from twin.process.cores import cores


@dataclass(frozen=True)
class MonteCarloBench:
    """The Monte Carlo sweep in samples per second (:func:`twin.bench.throughput.measure_throughput`).

    A sample is a perturbed plant run by every controller, as in ``belt-twin validate``.
    """

    samples: int
    controllers: int  # twin runs per sample
    seconds: float  # simulated per run
    workers: int
    one_by_one_s: float  # run_closed_loop per run, twin only
    one_by_one_per_s: float
    batched_s: float  # one run_twin_batch of every run (mujoco.batch, one thread), twin only
    batched_per_s: float
    sweep_serial_s: float  # the validation's chunks in this process: twin batch, prediction, metrics
    sweep_serial_per_s: float
    sweep_all_cores_s: float  # the same chunks over `workers` processes (pool started before the clock)
    sweep_all_cores_per_s: float
    projected_s: float  # TARGET_SAMPLES samples at sweep_all_cores_per_s
    physics_step: float  # s, the Monte Carlo's physics step (validation.monte_carlo.physics_timestep)
    integrator: str  # and its integrator
    stepping_s: float  # mj_step alone for one run at that step (the nominal run's torques replayed)
    stepping_floor_s: float  # TARGET_SAMPLES samples' stepping spread perfectly over the cores: the C floor
    outside_c_share: float  # of the one-process sweep, the share not spent in mj_step (1 - runs x stepping_s / it)
    command_samples: int  # samples of the whole `belt-twin validate` timed here
    command_s: float  # that whole command (design, consistency, budget, Monte Carlo, report, session)
    command_projected_s: float  # the whole command at TARGET_SAMPLES: command_s + the extra samples at the sweep rate
    fixed_s: float  # of command_s, what does not grow with the samples: command_s - command_samples at the sweep rate
    command_floor_s: float  # the whole command at TARGET_SAMPLES were its Monte Carlo C stepping alone: fixed + floor


def bench_monte_carlo(scenario: Scenario, designs, *, samples: int, workers: int) -> MonteCarloBench:
    """``samples`` perturbed plants of ``scenario.duration``, every design, four ways (:mod:`twin.bench`, 3)."""
    from twin.engine.batch import stripped_twin_model
    from twin.bench.throughput import measure_throughput

    t = measure_throughput(samples=samples, duration=scenario.duration, workers=workers, scenario=scenario,
                           designs=dict(designs))
    nominal = scenario.box.paper_case()
    mc = scenario.monte_carlo_scenario()  # the Monte Carlo's own step and integrator
    loop = LoopSettings.from_scenario(mc, mc.effects)
    hinf = designs[paper_names()[0]]  # the paper's proposed design
    torques = run_closed_loop(scenario=mc, design=hinf, plant_kind="twin", case=nominal).tau[:-1].tolist()
    model = stripped_twin_model(plant=mc.plant, case=nominal, effects=mc.effects, physics_timestep=mc.physics_timestep,
                                integrator=mc.physics_integrator)
    ids = twin_ids(model)
    stepping_s = best_time(lambda: replay_torques(model, ids, torques, loop.substeps), repeats=3)
    rate = t.samples_per_second(t.sweep_all_cores_s)
    command_s = _time_validate(scenario, designs, samples=samples, workers=workers)
    fixed_s = max(0.0, command_s - samples / rate)
    floor_s = TARGET_SAMPLES * t.controllers * stepping_s / min(workers, cores())
    return MonteCarloBench(
        samples=t.samples, controllers=t.controllers, seconds=t.duration, workers=t.workers,
        one_by_one_s=t.one_by_one_s, one_by_one_per_s=t.samples_per_second(t.one_by_one_s),
        batched_s=t.batched_s, batched_per_s=t.samples_per_second(t.batched_s),
        sweep_serial_s=t.sweep_serial_s, sweep_serial_per_s=t.samples_per_second(t.sweep_serial_s),
        sweep_all_cores_s=t.sweep_all_cores_s, sweep_all_cores_per_s=rate,
        projected_s=TARGET_SAMPLES / rate, physics_step=mc.physics_timestep, integrator=mc.physics_integrator.value,
        stepping_s=stepping_s,
        stepping_floor_s=floor_s,
        outside_c_share=max(0.0, 1.0 - t.runs * stepping_s / t.sweep_serial_s),
        command_samples=samples, command_s=command_s,
        command_projected_s=command_s + (TARGET_SAMPLES - samples) / rate, fixed_s=fixed_s,
        command_floor_s=fixed_s + floor_s)


def _time_validate(scenario: Scenario, designs, *, samples: int, workers: int) -> float:
    """Wall time of the whole :func:`twin.validation.run.validate` of ``samples`` samples (a temporary folder)."""
    from twin.design.design_set import HAND, DesignSet
    from twin.validation.run import validate, with_overrides

    hand = DesignSet(HAND, dict(designs))  # the bench's own hand-weighted designs (bench_synthesis)
    with tempfile.TemporaryDirectory(prefix="belt-twin-bench-") as tmp:
        seconds, _ = timed(lambda: validate(with_overrides(scenario, samples=samples), Path(tmp) / "validation",
                                            executor="local", workers=workers, designs=hand))
    return seconds
