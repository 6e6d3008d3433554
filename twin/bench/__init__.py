"""Benchmarks: how fast each part of belt-twin runs, measured in one process and one run.

May use every part but ``commands`` and ``cli``.

:func:`run_bench` (``belt-twin bench``) measures, in this order:

1. **Synthesis** (:func:`bench_synthesis`): :func:`twin.design.designs.design_one`
   for each controller, its first call in the process and the best of the
   repeated calls (wall time: LMI synthesis and certificate), with the
   synthesis proper (``Design.synthesis_time``) beside it.
2. **Closed loop** (:func:`bench_closed_loop`): the twin's
   :func:`~twin.engine.scalar.run_closed_loop` (nominal case, the hinf design)
   against raw ``mujoco.mj_step`` of the same compiled model for the same
   number of physics steps, and the reduced model's run of the same length.
   The raw baseline *replays the run's torques*: it steps the very states the
   closed loop stepped (MuJoCo's cost depends on the state: an engaged slack
   hinge is a constraint to solve, a slack at rest in the middle of its backlash
   is none), so ``twin_over_raw`` is the controller and bookkeeping overhead
   alone. ``replay_exact`` says the replay ended in the run's final state
   bit for bit. One ``mj_step(nstep=N)`` call from rest at zero torque is
   reported too (``raw_rest_s``: the C floor on the cheapest states).
3. **Monte Carlo** (:func:`bench_monte_carlo`): the
   throughput measurement (:func:`twin.bench.throughput.measure_throughput`)
   of the perturbed plants of :func:`twin.validation.sampling.draw_sample`,
   each sample run by every controller (as ``belt-twin validate`` runs it), in
   samples per second: one run at a time, batched (``mujoco.batch`` in C, the
   controllers in numpy), the validation's sweep in one process and across
   all local cores. Beside them, the floor: ``mj_step`` alone for one run on
   the batch's model, times the runs of :data:`TARGET_SAMPLES` samples,
   spread perfectly over the cores.
   Then the ``warp`` backend (:func:`bench_warp`): :data:`TARGET_SAMPLES`
   samples (the quick sizes' under ``--quick``) as MuJoCo Warp worlds, the
   twin alone and the validation's sweep as one chunk, timed only where a
   CUDA device is present ("not run: no CUDA device" otherwise: never a CPU
   figure in a GPU row).
4. **Reproduce** (:func:`bench_reproduce`): the whole
   :func:`twin.paper.reproduce.reproduce` into a temporary folder, and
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

from twin.bench.calibration import CalibrationBench, bench_calibration
from twin.bench.closed_loop import ClosedLoopBench, bench_closed_loop
from twin.bench.monte_carlo import MonteCarloBench, bench_monte_carlo
from twin.bench.render import RenderBench, bench_render
from twin.bench.report import Machine, TargetCheck, BenchReport, bench_table
from twin.bench.reproduce import ReproduceBench, bench_reproduce
from twin.bench.run import check_targets, run_bench
from twin.bench.synthesis import SynthesisBench, bench_synthesis
from twin.bench.timing import TARGET_SAMPLES, BenchSizes, best_time, timed
from twin.bench.warp import WarpBench, bench_warp

__all__ = [
    "TARGET_SAMPLES", "BenchSizes", "best_time", "timed", "SynthesisBench", "bench_synthesis",
    "ClosedLoopBench", "bench_closed_loop", "MonteCarloBench", "bench_monte_carlo", "CalibrationBench",
    "bench_calibration", "ReproduceBench", "bench_reproduce", "RenderBench", "bench_render", "Machine",
    "TargetCheck", "BenchReport", "bench_table", "check_targets", "run_bench", "WarpBench", "bench_warp",
]
