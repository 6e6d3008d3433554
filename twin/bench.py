"""Benchmarks: how fast each part of belt-twin runs, measured in one process and one run.

:func:`run_bench` (``belt-twin bench``) measures, in this order:

1. **Synthesis** (:func:`bench_synthesis`): :func:`twin.designs.design_one`
   for each controller, its first call in the process and the best of the
   repeated calls (wall time: LMI synthesis and certificate), with the
   synthesis proper (``Design.synthesis_time``) beside it.
2. **Closed loop** (:func:`bench_closed_loop`): the twin's
   :func:`~twin.closed_loop.run_closed_loop` (nominal case, the hinf design)
   against raw ``mujoco.mj_step`` of the same compiled model for the same
   number of physics steps, and the reduced model's run of the same length.
   The raw baseline *replays the run's torques*: it steps the very states the
   closed loop stepped (MuJoCo's cost depends on the state: an engaged slack
   hinge is a constraint to solve, a slack at rest in the middle of its gap
   is none), so ``twin_over_raw`` is the controller and bookkeeping overhead
   alone. ``replay_exact`` says the replay ended in the run's final state
   bit for bit. One ``mj_step(nstep=N)`` call from rest at zero torque is
   reported too (``raw_rest_s``: the C floor on the cheapest states).
3. **Monte Carlo** (:func:`bench_monte_carlo`): the validation's own
   throughput measurement (:func:`twin.validation.throughput.measure_throughput`)
   of the perturbed plants of :func:`twin.validation.sampling.draw_sample`,
   each sample run by every controller (as ``belt-twin validate`` runs it), in
   samples per second: one run at a time, batched (``mujoco.batch`` in C, the
   controllers in numpy), the validation's sweep in one process and across
   all local cores. Beside them, the floor: ``mj_step`` alone for one run on
   the batch's model, times the runs of :data:`TARGET_SAMPLES` samples,
   spread perfectly over the cores.
4. **Reproduce** (:func:`bench_reproduce`): the whole
   :func:`twin.reproduce.reproduce` into a temporary folder, and
   :func:`twin.review.write_session` of that same run folder timed on its own:
   the Rerun logging's share of the job.
5. **Rendering** (:func:`bench_render`): :func:`twin.render.measure_render_fps`.
6. **Calibration** (:func:`bench_calibration`): ``belt-twin calibrate``'s fit
   (:func:`twin.calibration.fit.fit_log`) of a synthetic machine (the prior
   with :data:`twin.calibration.synthetic.MOVES` applied, driven by the
   ``excite`` profile, 0.5 count of noise, read by the encoders): the fit's
   wall time, its twin rollouts and one rollout of the log timed alone (the
   fit's cost is its rollouts; several candidates roll out at once on the
   cores), and how close it came to the truth.

Timing: :func:`time.perf_counter`, the best of ``repeats`` runs (the least
disturbed by other processes on the machine) with the garbage collector
paused; the twin, its raw replay and the reduced model are timed interleaved
so that their ratios come from the same stretch of machine load (the Monte
Carlo ways are timed once each, by the validation's own function). Every
figure is a number in the report (:meth:`BenchReport.to_dict`); the issue's
targets (:func:`check_targets`) are judged on the full sizes only
(``--quick`` exercises every measurement on small sizes; its figures are not
the targets' conditions).
"""

from __future__ import annotations

import dataclasses
import gc
import math
import os
import platform
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from controllers.design import DESIGNS, HINF
from twin.builder import build_twin
from twin.closed_loop import LoopSettings, run_closed_loop
from twin.designs import design_one
from twin.errors import ParameterError
from twin.physics import TwinPhysics, twin_ids
from twin.progress import Progress
from twin.scenario import Scenario

#: Monte Carlo sweep size of the throughput target (samples of the scenario's duration).
TARGET_SAMPLES = 1000


# ----------------------------------------------------------------------------- sizes


@dataclass(frozen=True)
class BenchSizes:
    """How much each measurement runs. :meth:`full` is the targets' condition, :meth:`quick` CI's."""

    duration: float  # s simulated per closed-loop run and per Monte Carlo sample
    repeats: int  # best of this many (closed loop)
    synthesis_repeats: int  # calls per controller after the first
    samples: int  # Monte Carlo samples (each run by every controller)
    workers: int  # worker processes (all local cores)
    reproduce_duration: float  # s simulated per reproduce run
    render_frames: int
    render_size: tuple[int, int]
    calibration_log: float = 6.0  # s of excitation the calibration is timed on
    calibration_parameters: tuple[str, ...] = ("K_L", "c_belt", "backlash", "c_d", "c_l", "lugre_drive.coulomb",
                                               "lugre_drive.static", "lugre_load.coulomb", "lugre_load.static")

    def __post_init__(self):
        for name in ("duration", "reproduce_duration", "calibration_log"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0 \
                    or not math.isfinite(value):
                raise ParameterError(name, value, "a duration > 0 s")
        for name, low in (("repeats", 1), ("synthesis_repeats", 1), ("samples", 1), ("workers", 1),
                          ("render_frames", 2)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ParameterError(name, value, f"a whole number >= {low}")

    @classmethod
    def full(cls, scenario: Scenario, *, workers: int | None = None) -> "BenchSizes":
        """The scenario's duration (5 s: the targets' runs), best of 5, 4 Monte Carlo samples per core."""
        n = _workers(workers)
        return cls(duration=scenario.duration, repeats=5, synthesis_repeats=3, samples=4 * n, workers=n,
                   reproduce_duration=scenario.duration, render_frames=60, render_size=(640, 480))

    @classmethod
    def quick(cls, scenario: Scenario, *, workers: int | None = None) -> "BenchSizes":
        """Every measurement on small sizes (CI): 0.2 s runs, a few samples, a short reproduce
        (0.3 s: the effort matching needs the step's torque peak, within its first 0.15 s)."""
        n = _workers(workers)
        return cls(duration=min(0.2, scenario.duration), repeats=2, synthesis_repeats=1,
                   samples=n, workers=n,
                   reproduce_duration=min(0.3, scenario.duration), render_frames=8,
                   render_size=(160, 120), calibration_log=1.0, calibration_parameters=("K_L",))


def _workers(workers: int | None) -> int:
    if workers is None:
        return os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError("workers", workers, "a whole number of worker processes >= 1")
    return workers


# ----------------------------------------------------------------------------- timing


def best_time(fn: Callable[[], object], *, repeats: int) -> float:
    """Best wall time of ``repeats`` calls of ``fn`` (s), the garbage collector paused."""
    return min(timed(fn)[0] for _ in range(repeats))


def timed(fn: Callable[[], object]) -> tuple[float, object]:
    """``(seconds, result)`` of one call of ``fn``, the garbage collector paused."""
    gc.collect()
    enabled = gc.isenabled()
    gc.disable()
    try:
        start = time.perf_counter()
        result = fn()
        seconds = time.perf_counter() - start
    finally:
        if enabled:
            gc.enable()
    return seconds, result


def _shorter(scenario: Scenario, duration: float) -> Scenario:
    return scenario if duration == scenario.duration else dataclasses.replace(scenario, duration=duration)


# ----------------------------------------------------------------------------- synthesis


@dataclass(frozen=True)
class SynthesisBench:
    """One controller's :func:`~twin.designs.design_one`: first call and repeated (s)."""

    controller: str
    first_s: float  # the first call in this process (wall: synthesis + certificate)
    repeated_s: float  # best of the repeated calls
    synthesis_s: float  # Design.synthesis_time of the best repeated call (scaling, LMI solve, residual)
    certificate_s: float  # repeated_s - synthesis_s: the certificate and the bookkeeping
    solver_iterations: int  # Clarabel's iterations


def bench_synthesis(scenario: Scenario, *, repeats: int) -> tuple[tuple[SynthesisBench, ...], dict]:
    """Each controller of :data:`controllers.design.DESIGNS`: first call, then ``repeats`` more.

    Returns the measurements and the designs (of the last call), keyed by name.
    """
    out, designs = [], {}
    for name in DESIGNS:
        first, design = timed(lambda: design_one(scenario, name))
        best, best_design = math.inf, design
        for _ in range(repeats):
            seconds, design = timed(lambda: design_one(scenario, name))
            if seconds < best:
                best, best_design = seconds, design
        out.append(SynthesisBench(controller=name, first_s=first, repeated_s=best,
                                  synthesis_s=best_design.synthesis_time,
                                  certificate_s=best - best_design.synthesis_time,
                                  solver_iterations=int(best_design.solver.iterations)))
        designs[name] = design
    return tuple(out), designs


# ----------------------------------------------------------------------------- closed loop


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


def _replay(model: mujoco.MjModel, ids, torques: Sequence[float], substeps: int) -> mujoco.MjData:
    data = mujoco.MjData(model)
    ctrl, motor, step = data.ctrl, ids.ctrl_motor, mujoco.mj_step
    for tau in torques:
        ctrl[motor] = tau
        step(model, data, nstep=substeps)
    return data


def bench_closed_loop(scenario: Scenario, design, *, repeats: int, case: str | None = None) -> ClosedLoopBench:
    """Time :func:`~twin.closed_loop.run_closed_loop` of ``design`` at ``case`` (module docstring, 2)."""
    c = scenario.box.paper_case() if case is None else scenario.box.case(case)
    effects = scenario.effects
    loop = LoopSettings.from_scenario(scenario, effects)
    steps = loop.samples * loop.substeps

    def twin_run():
        return run_closed_loop(scenario=scenario, design=design, plant="twin", case=c)

    def build():
        twin = build_twin(plant=scenario.plant, case=c, effects=effects, timestep=scenario.physics_timestep,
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
        for key, fn in (("twin", twin_run), ("raw", lambda: _replay(model, ids, torques, loop.substeps)),
                        ("rest", rest), ("build", build),
                        ("reduced", lambda: run_closed_loop(scenario=scenario, design=design,
                                                            plant="reduced", case=c))):
            seconds, result = timed(fn)
            best[key] = min(best[key], seconds)
            if key == "raw":
                data = result
    exact = bool(data.qpos[ids.qpos_load] == trajectory.theta_l[-1]
                 and data.qpos[ids.qpos_drive] == trajectory.theta_d[-1]
                 and data.qvel[ids.qvel_load] == trajectory.omega_l[-1])
    return ClosedLoopBench(
        controller=design.name, case=case, seconds=loop.samples * loop.sample_time, physics_steps=steps,
        control_samples=loop.samples, repeats=repeats, twin_s=best["twin"], build_s=best["build"],
        raw_step_s=best["raw"], raw_rest_s=best["rest"], reduced_s=best["reduced"],
        twin_over_raw=best["twin"] / best["raw"], twin_over_raw_rest=best["twin"] / best["rest"],
        reduced_over_twin=best["reduced"] / best["twin"], raw_step_us=best["raw"] / steps * 1e6,
        replay_exact=exact)


# ----------------------------------------------------------------------------- Monte Carlo


@dataclass(frozen=True)
class MonteCarloBench:
    """The Monte Carlo sweep in samples per second (:func:`twin.validation.throughput.measure_throughput`).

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


def bench_monte_carlo(scenario: Scenario, designs, *, samples: int, workers: int) -> MonteCarloBench:
    """``samples`` perturbed plants of ``scenario.duration``, every design, four ways (module docstring, 3)."""
    from twin.validation.batch import stripped_twin_model
    from twin.validation.throughput import measure_throughput

    t = measure_throughput(samples=samples, duration=scenario.duration, workers=workers, scenario=scenario,
                           designs=dict(designs))
    nominal = scenario.box.paper_case()
    mc = scenario.monte_carlo_scenario()  # the Monte Carlo's own step and integrator
    loop = LoopSettings.from_scenario(mc, mc.effects)
    torques = run_closed_loop(scenario=mc, design=designs[HINF], plant="twin", case=nominal).tau[:-1].tolist()
    model = stripped_twin_model(plant=mc.plant, case=nominal, effects=mc.effects, timestep=mc.physics_timestep,
                                integrator=mc.physics_integrator)
    ids = twin_ids(model)
    stepping_s = best_time(lambda: _replay(model, ids, torques, loop.substeps), repeats=3)
    rate = t.samples_per_second(t.sweep_all_cores_s)
    command_s = _time_validate(scenario, designs, samples=samples, workers=workers)
    return MonteCarloBench(
        samples=t.samples, controllers=t.controllers, seconds=t.duration, workers=t.workers,
        one_by_one_s=t.one_by_one_s, one_by_one_per_s=t.samples_per_second(t.one_by_one_s),
        batched_s=t.batched_s, batched_per_s=t.samples_per_second(t.batched_s),
        sweep_serial_s=t.sweep_serial_s, sweep_serial_per_s=t.samples_per_second(t.sweep_serial_s),
        sweep_all_cores_s=t.sweep_all_cores_s, sweep_all_cores_per_s=rate,
        projected_s=TARGET_SAMPLES / rate, physics_step=mc.physics_timestep, integrator=mc.physics_integrator.value,
        stepping_s=stepping_s,
        stepping_floor_s=TARGET_SAMPLES * t.controllers * stepping_s / min(workers, os.cpu_count() or 1),
        outside_c_share=max(0.0, 1.0 - t.runs * stepping_s / t.sweep_serial_s),
        command_samples=samples, command_s=command_s,
        command_projected_s=command_s + (TARGET_SAMPLES - samples) / rate)


def _time_validate(scenario: Scenario, designs, *, samples: int, workers: int) -> float:
    """Wall time of the whole :func:`twin.validation.run.validate` of ``samples`` samples (a temporary folder)."""
    from twin.validation.run import validate, with_overrides

    with tempfile.TemporaryDirectory(prefix="belt-twin-bench-") as tmp:
        seconds, _ = timed(lambda: validate(with_overrides(scenario, samples=samples), Path(tmp) / "validation",
                                            executor="local", workers=workers, designs=dict(designs)))
    return seconds


# ----------------------------------------------------------------------------- reproduce


@dataclass(frozen=True)
class ReproduceBench:
    """The whole :func:`~twin.reproduce.reproduce` and the Rerun logging's share of it."""

    seconds: float  # simulated per run
    runs: int
    reproduce_s: float
    comparison_s: float  # the fair comparison inside it (matching, runs, fronts)
    session_s: float  # write_session of the same run folder, timed on its own
    session_share: float  # session_s / reproduce_s
    session_bytes: int  # size of the recording


def bench_reproduce(scenario: Scenario, *, workers: int | None = None) -> ReproduceBench:
    """One :func:`~twin.reproduce.reproduce` into a temporary folder, then its Rerun logging alone.

    ``workers`` as ``belt-twin reproduce`` runs it (every core by default).
    """
    from twin.reproduce import reproduce
    from twin.review import write_session

    with tempfile.TemporaryDirectory(prefix="belt-twin-bench-") as tmp:
        out = Path(tmp) / "run"
        seconds, result = timed(lambda: reproduce(scenario, out, workers=workers))
        rrd = Path(tmp) / "session.rrd"
        session_s, _ = timed(lambda: write_session(result.path, out=rrd, title=result.path.name))
        size = rrd.stat().st_size
    return ReproduceBench(seconds=scenario.duration, runs=result.runs, reproduce_s=seconds,
                          comparison_s=result.comparison_seconds, session_s=session_s, session_share=session_s / seconds, session_bytes=size)


# ----------------------------------------------------------------------------- rendering


@dataclass(frozen=True)
class RenderBench:
    """:func:`twin.render.measure_render_fps` (frames per second)."""

    frames: int
    width: int
    height: int
    backend: str
    gl_renderer: str
    render_fps: float  # pose, mj_forward, draw, read back
    video_fps: float  # the whole video: render, overlay, H.264 encoding, MP4


def bench_render(scenario: Scenario, *, frames: int, size: tuple[int, int]) -> RenderBench:
    """Rendering speed of the scenario's nominal twin (needs a GL backend: ``MUJOCO_GL=egl`` headless)."""
    from twin.render import measure_render_fps

    speed = measure_render_fps(frames=frames, size=size, scenario=scenario)
    return RenderBench(frames=speed.frames, width=speed.width, height=speed.height, backend=speed.backend,
                       gl_renderer=speed.gl_renderer, render_fps=speed.render_fps, video_fps=speed.fps)


# ----------------------------------------------------------------------------- calibration


@dataclass(frozen=True)
class CalibrationBench:
    """One :func:`~twin.calibration.fit.fit_log` of a synthetic machine (module docstring, 6)."""

    log_s: float  # s of excitation
    samples: int
    parameters: int
    physics_steps: int  # per rollout of the log
    fit_s: float  # the whole fit: both horizons, the intervals' Jacobian
    iterations: int
    rollouts: int
    rollout_s: float  # one rollout of the log (model build included), best of 3
    fit_over_rollouts: float  # fit_s / (rollouts * rollout_s): below 1 when candidates run in parallel
    worst_error_pct: float  # largest |estimate / truth - 1| over the fitted parameters, %
    truth_in_interval: int  # fitted parameters whose 95 % interval holds the truth
    residual_counts: float  # RMS after the fit, both angles (counts)


def bench_calibration(scenario: Scenario, *, log_s: float, names: Sequence[str]) -> CalibrationBench:
    """Time the fit of ``names`` to ``log_s`` of the excitation played on the moved twin."""
    from twin.builder import build_scenario_twin
    from twin.calibration.fit import fit_log
    from twin.calibration.log import read_log
    from twin.calibration.rollout import initial_state, rollout_angles
    from twin.calibration.synthetic import MOVES, moved_scenario, synthetic_log
    from twin.excitation import excitation_profile

    prior = dataclasses.replace(scenario, excitation=dataclasses.replace(scenario.excitation, duration=log_s))
    truth = moved_scenario(prior, {n: MOVES[n] for n in names if n in MOVES})
    profile = excitation_profile(prior.excitation, period=prior.control_period,
                                 torque_limit=prior.plant.torque_limit)
    with tempfile.TemporaryDirectory(prefix="belt-twin-bench-") as tmp:
        path = Path(tmp) / "log.csv"
        synthetic_log(truth, profile.tau, noise_counts=0.5, seed=0, out=path)
        log = read_log(path, scenario=prior)
    fit_s, fit = timed(lambda: fit_log(prior, log, names=names))

    def one_rollout():
        model = build_scenario_twin(prior, prior.box.paper_case().name, scene=False).model
        start = initial_state(model, transmission=prior.plant.transmission, theta_d=0.0, theta_l=0.0)
        return rollout_angles([model], initial_states=start, tau=log.tau, substeps=prior.control_substeps)

    rollout_s = best_time(one_rollout, repeats=3)
    true = np.array([fit.parameters.value_of(truth, n) for n in fit.parameters.names])
    return CalibrationBench(
        log_s=log_s, samples=len(log), parameters=len(fit.parameters.names),
        physics_steps=(len(log) - 1) * prior.control_substeps, fit_s=fit_s, iterations=fit.iterations,
        rollouts=fit.residual_evaluations, rollout_s=rollout_s,
        fit_over_rollouts=fit_s / (fit.residual_evaluations * rollout_s),
        worst_error_pct=float(100 * np.max(np.abs(fit.values / true - 1.0))),
        truth_in_interval=int(np.sum(np.abs(fit.values - true) <= fit.half_widths)),
        residual_counts=float(fit.rms(fit.predicted_fit)[2] / prior.plant.encoder_resolution))


# ----------------------------------------------------------------------------- report


@dataclass(frozen=True)
class Machine:
    """Where the bench ran."""

    cores: int  # os.cpu_count()
    cpu: str  # /proc/cpuinfo model name (platform.processor() elsewhere)
    platform: str
    python: str
    mujoco: str
    numpy: str
    load_before: float | None  # 1-minute load average when the bench started (None where unknown)
    load_after: float | None


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _load() -> float | None:
    try:
        return float(os.getloadavg()[0])
    except (AttributeError, OSError):
        return None


@dataclass(frozen=True)
class TargetCheck:
    """One target of the benchmark issue: ``value <= limit``; ``met`` is ``None`` under ``--quick``."""

    name: str
    value: float
    limit: float
    unit: str
    met: bool | None


@dataclass(frozen=True)
class BenchReport:
    """Every figure of one ``belt-twin bench`` run."""

    quick: bool
    scenario: str
    sizes: BenchSizes
    machine: Machine
    synthesis: tuple[SynthesisBench, ...]
    closed_loop: ClosedLoopBench
    monte_carlo: MonteCarloBench
    reproduce: ReproduceBench
    render: RenderBench
    calibration: CalibrationBench
    targets: tuple[TargetCheck, ...]
    total_s: float

    def to_dict(self) -> dict:
        """JSON-ready: nested dicts and lists; ``synthesis`` keyed by controller."""
        data = dataclasses.asdict(self)
        data["synthesis"] = {s.controller: dataclasses.asdict(s) for s in self.synthesis}
        data["targets"] = {t.name: dataclasses.asdict(t) for t in self.targets}
        return data


def check_targets(*, quick: bool, synthesis, closed_loop: ClosedLoopBench, monte_carlo: MonteCarloBench,
                  reproduce: ReproduceBench) -> tuple[TargetCheck, ...]:
    """The issue's targets against the figures (``met = None`` when ``quick``)."""

    def check(name, value, limit, unit):
        return TargetCheck(name, float(value), float(limit), unit, None if quick else bool(value <= limit))

    checks = [check("twin_over_raw", closed_loop.twin_over_raw, 1.5, "x")]
    checks += [check(f"synthesis_{s.controller}", s.repeated_s, 0.3, "s") for s in synthesis]
    checks.append(check(f"monte_carlo_{TARGET_SAMPLES}", monte_carlo.command_projected_s, 60.0, "s"))
    checks.append(check("reproduce", reproduce.reproduce_s, 60.0, "s"))
    return tuple(checks)


def run_bench(scenario: Scenario | None = None, *, quick: bool = False, workers: int | None = None,
              progress: Progress | None = None) -> BenchReport:
    """Every measurement of the module docstring, in one process.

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
    progress.total = 6
    start, load_before = time.perf_counter(), _load()

    synthesis, designs = bench_synthesis(scenario, repeats=sizes.synthesis_repeats)
    progress.step("synthesis: " + ", ".join(f"{s.controller} {s.repeated_s:.3f} s" for s in synthesis))
    run = _shorter(scenario, sizes.duration)
    design = designs[HINF]
    closed_loop = bench_closed_loop(run, design, repeats=sizes.repeats)
    progress.step(f"closed loop: twin {closed_loop.twin_s:.3f} s, raw {closed_loop.raw_step_s:.3f} s, "
                  f"reduced {closed_loop.reduced_s:.3f} s")
    monte_carlo = bench_monte_carlo(run, designs, samples=sizes.samples, workers=sizes.workers)
    progress.step(f"Monte Carlo: {monte_carlo.sweep_all_cores_per_s:.2f} samples/s on {sizes.workers} workers")
    rep = _shorter(scenario, sizes.reproduce_duration)
    if quick:  # the fair comparison's fronts at two points, the loop certificate on a 3 x 3 grid
        rep = dataclasses.replace(rep, comparison=dataclasses.replace(rep.comparison, front_points=2),
                                  design=dataclasses.replace(rep.design, loop=dataclasses.replace(
                                      rep.design.loop, grid_points=3)))
    reproduce = bench_reproduce(rep, workers=sizes.workers)
    progress.step(f"reproduce: {reproduce.reproduce_s:.2f} s")
    render = bench_render(scenario, frames=sizes.render_frames, size=sizes.render_size)
    progress.step(f"render: {render.render_fps:.1f} frames/s")
    calibration = bench_calibration(scenario, log_s=sizes.calibration_log, names=sizes.calibration_parameters)
    progress.step(f"calibration: {calibration.fit_s:.1f} s")

    machine = Machine(cores=os.cpu_count() or 1, cpu=_cpu_model(), platform=platform.platform(),
                      python=sys.version.split()[0], mujoco=mujoco.__version__, numpy=np.__version__,
                      load_before=load_before, load_after=_load())
    targets = check_targets(quick=quick, synthesis=synthesis, closed_loop=closed_loop,
                            monte_carlo=monte_carlo, reproduce=reproduce)
    return BenchReport(quick=quick, scenario=scenario.name, sizes=sizes, machine=machine,
                       synthesis=synthesis, closed_loop=closed_loop, monte_carlo=monte_carlo,
                       reproduce=reproduce, render=render, calibration=calibration, targets=targets,
                       total_s=time.perf_counter() - start)


# ----------------------------------------------------------------------------- table


def _target_text(t: TargetCheck) -> str:
    mark = "n/a (quick)" if t.met is None else ("met" if t.met else "MISSED")
    return f"<= {t.limit:g} {t.unit}: {mark}"


def bench_table(report: BenchReport) -> str:
    """The report as a plain-text table: measurement, figure, target."""
    r, cl, mc, rp, rd = report, report.closed_loop, report.monte_carlo, report.reproduce, report.render
    cb = report.calibration
    targets = {t.name: _target_text(t) for t in r.targets}
    rows: list[tuple[str, str, str]] = []
    for s in r.synthesis:
        rows.append((f"synthesis {s.controller}: first / repeated",
                     f"{s.first_s:.3f} s / {s.repeated_s:.3f} s (LMI {s.synthesis_s:.3f} s)",
                     targets[f"synthesis_{s.controller}"]))
    rows += [
        (f"twin closed loop, {cl.seconds:g} s {cl.case} ({cl.physics_steps} steps)",
         f"{cl.twin_s:.3f} s (model build {cl.build_s:.3f} s)", ""),
        ("raw mj_step, the run's torques replayed", f"{cl.raw_step_s:.3f} s ({cl.raw_step_us:.2f} us/step)",
         "same final state" if cl.replay_exact else "final state differs"),
        ("twin / raw stepping", f"{cl.twin_over_raw:.2f} x", targets["twin_over_raw"]),
        ("raw mj_step from rest, zero torque", f"{cl.raw_rest_s:.3f} s (twin / it {cl.twin_over_raw_rest:.2f} x)",
         ""),
        (f"reduced closed loop, {cl.seconds:g} s", f"{cl.reduced_s:.3f} s ({cl.reduced_over_twin:.2f} x twin)",
         ""),
        (f"Monte Carlo one by one ({mc.samples} samples x {mc.controllers} runs of {mc.seconds:g} s)",
         f"{mc.one_by_one_per_s:.2f} samples/s", "twin runs only"),
        ("Monte Carlo batched (mujoco.batch, 1 thread)", f"{mc.batched_per_s:.2f} samples/s", "twin runs only"),
        ("Monte Carlo sweep, one process", f"{mc.sweep_serial_per_s:.2f} samples/s", "with the predictions"),
        (f"Monte Carlo sweep, all cores ({mc.workers} processes)", f"{mc.sweep_all_cores_per_s:.2f} samples/s",
         "with the predictions"),
        (f"Monte Carlo sweep of {TARGET_SAMPLES} samples, projected", f"{mc.projected_s:.1f} s",
         f"at {mc.integrator} {mc.physics_step:g} s"),
        (f"  its C stepping alone at {mc.integrator} {mc.physics_step:g} s, perfectly parallel",
         f"{mc.stepping_floor_s:.1f} s ({mc.stepping_s:.3f} s per run)", "the floor"),
        ("  share of the one-process sweep outside C (mj_step)", f"{100 * mc.outside_c_share:.0f} %",
         "controllers, predictions, metrics"),
        (f"belt-twin validate --samples {mc.command_samples}, whole command", f"{mc.command_s:.1f} s",
         "design, consistency, budget at the reference step, Monte Carlo, report"),
        (f"belt-twin validate --samples {TARGET_SAMPLES}, projected", f"{mc.command_projected_s:.1f} s",
         targets[f"monte_carlo_{TARGET_SAMPLES}"]),
        (f"reproduce ({rp.runs} runs of {rp.seconds:g} s)", f"{rp.reproduce_s:.2f} s", targets["reproduce"]),
        ("  of which the fair comparison", f"{rp.comparison_s:.2f} s ({100 * rp.comparison_s / rp.reproduce_s:.1f} %)",
         ""),
        ("  of which Rerun logging", f"{rp.session_s:.2f} s ({100 * rp.session_share:.1f} %)", ""),
        (f"rendering {rd.width}x{rd.height} ({rd.backend})",
         f"{rd.render_fps:.1f} frames/s, {rd.video_fps:.1f} with encoding", ""),
        (f"calibration: {cb.parameters} parameters, {cb.log_s:g} s log ({cb.physics_steps} steps a rollout)",
         f"{cb.fit_s:.1f} s ({cb.iterations} iterations, {cb.rollouts} rollouts)",
         f"worst error {cb.worst_error_pct:.2g} %, truth in {cb.truth_in_interval}/{cb.parameters} intervals"),
        ("  one rollout of the log", f"{cb.rollout_s:.3f} s (fit / rollouts {cb.fit_over_rollouts:.2f} x)",
         f"residual {cb.residual_counts:.3f} counts"),
    ]
    w0 = max(len(a) for a, _, _ in rows)
    w1 = max(len(b) for _, b, _ in rows)
    m = r.machine
    load = ("" if m.load_before is None or m.load_after is None
            else f", load average {m.load_before:.2f} -> {m.load_after:.2f}")
    lines = [f"belt-twin bench{' --quick' if r.quick else ''}: scenario {r.scenario}, {m.cores} cores, "
             f"{m.cpu}, Python {m.python}, MuJoCo {m.mujoco}{load}", ""]
    lines += [f"{a:<{w0}}  {b:<{w1}}  {c}".rstrip() for a, b, c in rows]
    lines += ["", f"bench total {r.total_s:.1f} s"]
    return "\n".join(lines) + "\n"
