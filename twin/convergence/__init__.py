"""The physics-step study: integrators x steps against a fine reference, error in encoder counts, cost.

May use ``engine`` (the batched twin runs), ``validation`` (the Monte Carlo and its outcomes) and
everything below them, and ``presentation``.

:func:`run_study` (``belt-twin convergence``) runs the paper's closed loops
(every controller at the four vertices, vertex1 the paper's case, every effect on)
on the twin for every ``(integrator, step)`` of a ladder, twice: with exact
angles (``encoder_quantization`` off: the loop is then a smooth function of
the plant, and the runs converge pointwise) and as the scenario runs them
(quantized encoders, estimated velocities). Against a **reference** of the
same loops, fine enough that halving its step changes the exact-angle load
angle by less than ``halving_tolerance`` (1e-6 rad), it reports per
``(integrator, step)``:

- the max and RMS load-angle error of the exact-angle runs, in rad and in
  encoder counts, and where the max is (run and time);
- the changes of the step metrics (settling time, IAE, steady-state error,
  final angle) of both loops;
- the **sensitivity** of the quantized runs: a quantized loop with stick-slip
  is not pointwise convergent in the step (a one-count difference in a
  reading changes the torque, which changes when the load sticks), so for
  each run the first time it parts from the reference by more than one
  encoder count and the largest difference, and whether its metrics agree
  (IAE within 0.5 %, final angle and steady-state error within one count,
  settling within 2 ms);
- the cost: CPU seconds per simulated second of one run (the exact-angle
  batch of every run, controllers included, by ``time.process_time``);
- or that the step is refused (:mod:`twin.scenario.integration`) and why.

The reference. The twin's error is first order in the step for both
integrators, because the stop's contact force switches on with a jump at
each impact (a discontinuous right-hand side): halving an RK4 step from
2.5e-5 s to 3.1e-6 s halves the change each time (8.8e-6, 4.3e-6, 2.2e-6 rad,
robust_lq at vertex4, largest at the backlash crossing t = 2.23 s), so a plain run
meeting 1e-6 rad would need about 4e-7 s (1.3e7 RK4 steps a run). The
reference is therefore the Richardson extrapolation ``R(h) = 2 y(h/2) - y(h)``
of RK4 runs, which cancels that first-order term: halving ``h`` from 2.5e-5 s
changes ``R`` by 1.9e-7 rad on the same run (the study measures it on every
run and halves further where needed).

Then it chooses a step per purpose (:func:`choose`):

- **reference runs and the mismatch budget**: the cheapest entry whose
  exact-angle max and RMS errors are no worse than today's
  (``implicitfast`` at 1e-4 s, measured in the same study);
- **the Monte Carlo**: the cheapest entry whose exact-angle max error is
  below 1 % of ``validation.thresholds.mismatch_max_rad`` and that flips no
  verdict (twin status; mismatch within the threshold) on a subset of Monte
  Carlo samples run at the scenario's reference step.

Everything lands in ``convergence.json`` and ``figures/convergence.png``
(error against cost, one curve per integrator).
"""

from twin.convergence.accuracy import IAE_REL_TOL, SETTLING_TOL_S, pointwise, metric_changes, parting
from twin.convergence.runs import TODAY, LADDER, StudySettings, LoopRuns, run_loops, reference_runs
from twin.convergence.study import MC_ERROR_FRACTION, verdict_flips, choose, Study, run_study

__all__ = [
    "TODAY", "LADDER", "StudySettings", "LoopRuns", "run_loops", "reference_runs", "IAE_REL_TOL",
    "SETTLING_TOL_S", "pointwise", "metric_changes", "parting", "MC_ERROR_FRACTION", "verdict_flips",
    "choose", "Study", "run_study",
]
