""":func:`run_bench`: every measurement in one process and one run, the targets checked."""

from __future__ import annotations

import dataclasses
import datetime
import platform
import sys
import time

import mujoco
import numpy as np

from controllers.registry import paper_names
from twin.bench.calibration import bench_calibration
from twin.bench.closed_loop import ClosedLoopBench, bench_closed_loop
from twin.bench.monte_carlo import MonteCarloBench, bench_monte_carlo
from twin.bench.render import bench_render
from twin.bench.commands import bench_commands
from twin.bench.report import BenchReport, Machine, TargetCheck, checkout_commit, cpu_model, load_average
from twin.bench.reproduce import ReproduceBench, bench_reproduce
from twin.bench.synthesis import bench_synthesis
from twin.bench.timing import BenchSizes, TARGET_SAMPLES, shorter_scenario
from twin.bench.warp import WarpBench, bench_warp
from twin.errors import ParameterError
from twin.process.progress import Progress
from twin.scenario import Scenario
from twin.process.cores import cores


def check_targets(*, quick: bool, synthesis, closed_loop: ClosedLoopBench, monte_carlo: MonteCarloBench,
                  reproduce: ReproduceBench, warp: WarpBench | None = None) -> tuple[TargetCheck, ...]:
    """The issue's targets against the figures (``met = None`` when ``quick``); the Warp backend's only where
    it ran (on a CUDA device)."""

    def check(name, value, limit, unit):
        return TargetCheck(name, float(value), float(limit), unit, None if quick else bool(value <= limit))

    checks = [check("twin_over_raw", closed_loop.twin_over_raw, 1.5, "x")]
    checks += [check(f"synthesis_{s.controller}", s.synthesis_s, 0.3, "s") for s in synthesis]
    checks += [check(f"refinement_{s.controller}", s.refinement_s, 3.0, "s") for s in synthesis]
    checks.append(check(f"monte_carlo_{TARGET_SAMPLES}", monte_carlo.command_projected_s, 60.0, "s"))
    checks.append(check("reproduce", reproduce.reproduce_s, 60.0, "s"))
    if warp is not None and warp.ran:  # the whole Monte Carlo sweep of TARGET_SAMPLES on one GPU
        checks.append(check(f"monte_carlo_warp_{TARGET_SAMPLES}", warp.sweep_s, 10.0, "s"))
    return tuple(checks)


def run_bench(scenario: Scenario | None = None, *, quick: bool = False, workers: int | None = None,
              progress: Progress | None = None) -> BenchReport:
    """Every measurement of :mod:`twin.bench`, in one process.

    Parameters
    ----------
    scenario
        The scenario (``Scenario()``, the paper's, by default).
    quick
        Small sizes (:meth:`BenchSizes.quick`): every measurement, in well under a minute.
    workers
        Worker processes of the all-cores Monte Carlo (every local core by default).
    progress
        One step per measurement; silent by default.
    """
    scenario = Scenario() if scenario is None else scenario
    if not isinstance(scenario, Scenario):
        raise ParameterError("scenario", type(scenario).__name__, "a Scenario")
    sizes = (BenchSizes.quick if quick else BenchSizes.full)(scenario, workers=workers)
    progress = progress or Progress(0, enabled=False)
    progress.total = 8
    start, load_before = time.perf_counter(), load_average()
    date_utc = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    commit = checkout_commit()  # the code measured: the checkout as it was when the bench started

    synthesis, designs = bench_synthesis(scenario, repeats=sizes.synthesis_repeats)
    progress.step("synthesis: " + ", ".join(f"{s.controller} {s.repeated_s:.3f} s" for s in synthesis))
    run = shorter_scenario(scenario, sizes.duration)
    design = designs[paper_names()[0]]  # the paper's proposed design, hinf
    closed_loop = bench_closed_loop(run, design, repeats=sizes.repeats)
    progress.step(f"closed loop: twin {closed_loop.twin_s:.3f} s, raw {closed_loop.raw_step_s:.3f} s, "
                  f"reduced {closed_loop.reduced_s:.3f} s")
    monte_carlo = bench_monte_carlo(run, designs, samples=sizes.samples, workers=sizes.workers)
    progress.step(f"Monte Carlo: {monte_carlo.sweep_all_cores_per_s:.2f} samples/s on {sizes.workers} workers")
    # on a GPU the sample count is the target's own (a GPU's time hardly grows with the worlds)
    warp = bench_warp(run, designs, samples=sizes.samples if quick else TARGET_SAMPLES)
    progress.step("Monte Carlo on the warp backend: " + (f"{warp.sweep_s:.2f} s on {warp.device}" if warp.ran
                                                          else warp.status))
    rep = shorter_scenario(scenario, sizes.reproduce_duration)
    if quick:  # the fair comparison's fronts at two points, the LMI family, no baseline, the design's grid at
        # the vertices alone and the loop certificate's on 3 x 3: every step of reproduce at a fraction of its
        # cost (its figure is no target here)
        rep = dataclasses.replace(rep, comparison=dataclasses.replace(rep.comparison, front_points=2,
                                                                      synthesis="lmi", baselines=False),
                                  design=dataclasses.replace(rep.design, grid_points=1, loop=dataclasses.replace(
                                      rep.design.loop, grid_points=3)))
    reproduce = bench_reproduce(rep, workers=sizes.workers)
    progress.step(f"reproduce: {reproduce.reproduce_s:.2f} s")
    render = bench_render(scenario, frames=sizes.render_frames, size=sizes.render_size)
    progress.step(f"render: {render.render_fps:.1f} frames/s")
    calibration = bench_calibration(scenario, log_s=sizes.calibration_log, names=sizes.calibration_parameters)
    progress.step(f"calibration: {calibration.fit_s:.1f} s")

    commands = bench_commands(scenario, quick=quick)
    progress.step("commands: " + ", ".join(f"{c.command} " + ("not run" if c.code is None else
                                                              f"{c.seconds:.2f} s" if c.seconds is not None
                                                              else f"exit {c.code}") for c in commands))
    machine = Machine(cores=cores(), cpu=cpu_model(), platform=platform.platform(),
                      python=sys.version.split()[0], mujoco=mujoco.__version__, numpy=np.__version__,
                      load_before=load_before, load_after=load_average(), date_utc=date_utc,
                      commit=commit)
    targets = check_targets(quick=quick, synthesis=synthesis, closed_loop=closed_loop,
                            monte_carlo=monte_carlo, reproduce=reproduce, warp=warp)
    return BenchReport(quick=quick, scenario=scenario.name, sizes=sizes, machine=machine,
                       synthesis=synthesis, closed_loop=closed_loop, monte_carlo=monte_carlo,
                       reproduce=reproduce, render=render, calibration=calibration, targets=targets,
                       total_s=time.perf_counter() - start, warp=warp, commands=commands)
