"""One closed-loop run judged: ok, not settled, unstable or diverged; and the mismatch to a prediction.

Status of a run, checked in this order:

``diverged``
    The run stopped: a non-finite state, a MuJoCo warning or a runaway load
    angle (:class:`~twin.errors.RunDiverged`, with its cause and time).
``unstable``
    It ran to the end but its load-angle error grew: ``max |r - theta_l|``
    over the tail (the last 20 % of the run, :data:`twin.runs.metrics.TAIL_FRACTION`)
    exceeds the step ``|r - theta_l(0)|`` it started from.
``not_settled``
    Bounded, but not inside the 2 % band over the whole tail
    (``settling_time_s`` is ``None``, :mod:`twin.runs.metrics`).
``ok``
    Settled.

The mismatch between a twin run and a prediction is
:func:`twin.runs.mismatch.load_angle_mismatch` on the two runs' common control instants.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from twin.runs.metrics import TAIL_FRACTION, StepMetrics, step_metrics
from twin.runs.mismatch import LoadAngleMismatch, load_angle_mismatch
from twin.runs.trajectory import Trajectory
from twin.engine.batch import BatchRun


class RunStatus(enum.StrEnum):
    """The verdict on one run (module docstring)."""

    OK = "ok"
    NOT_SETTLED = "not_settled"
    UNSTABLE = "unstable"
    DIVERGED = "diverged"


@dataclass(frozen=True)
class RunOutcome:
    """A run's status, why, and its step metrics (``None`` for a diverged run)."""

    status: RunStatus
    cause: str | None
    metrics: StepMetrics | None

    @property
    def completed(self) -> bool:
        """Whether the run reached its end (any status but ``diverged``)."""
        return self.status is not RunStatus.DIVERGED

    def to_dict(self) -> dict:
        return {"status": self.status.value, "cause": self.cause,
                "metrics": None if self.metrics is None else self.metrics.to_dict()}


def judge(run: BatchRun, *, reference: float) -> RunOutcome:
    """The :class:`RunOutcome` of ``run`` towards the step target ``reference``."""
    if run.failure is not None:
        return RunOutcome(RunStatus.DIVERGED, f"{run.failure.cause} (t = {run.failure.time:.4f} s)", None)
    metrics = step_metrics(t=run.t, reference=reference, theta_l=run.theta_l, tau=run.tau)
    t = run.t
    tail = t >= t[-1] - TAIL_FRACTION * (t[-1] - t[0])
    step = abs(reference - run.theta_l[0])
    worst = float(np.max(np.abs(reference - run.theta_l[tail])))
    if worst > step:
        return RunOutcome(RunStatus.UNSTABLE, f"the load-angle error grew to {worst:.4g} rad in the last "
                                              f"{TAIL_FRACTION:.0%} of the run, beyond the step of {step:.4g} rad",
                          metrics)
    if not metrics.settled:
        return RunOutcome(RunStatus.NOT_SETTLED, "not inside the 2 % band over the last "
                                                 f"{TAIL_FRACTION:.0%} of the run", metrics)
    return RunOutcome(RunStatus.OK, None, metrics)


def _trajectory(run: BatchRun, t: np.ndarray, reference: float) -> Trajectory:
    nan = np.full(t.shape, np.nan)
    return Trajectory(t=t, ref=np.full(t.shape, reference), theta_d=run.theta_d, theta_l=run.theta_l,
                      omega_d=run.omega_d, omega_l=run.omega_l, tau=run.tau, backlash_angle=nan,
                      friction_d=nan, friction_l=nan)


def prediction_mismatch(twin: BatchRun, prediction: BatchRun, *, twin_outcome: RunOutcome,
                        prediction_outcome: RunOutcome, reference: float) -> LoadAngleMismatch | None:
    """``theta_l`` twin minus prediction (:class:`~twin.runs.mismatch.LoadAngleMismatch`), or ``None``.

    ``None`` when the twin diverged, or when the prediction diverged or is
    unstable: a prediction that does not converge predicts nothing to be
    compared with (the controller does not stabilize the reduced model).
    The two runs must hold the same number of rows at the same control
    instants (the twin's ``t`` labels both).
    """
    if not twin_outcome.completed or prediction_outcome.status in (RunStatus.DIVERGED, RunStatus.UNSTABLE):
        return None
    if twin.t.shape != prediction.t.shape or not np.allclose(twin.t, prediction.t, rtol=0, atol=1e-9):
        raise ValueError(f"{twin.label}: the twin and the prediction are not sampled at the same instants")
    return load_angle_mismatch(_trajectory(twin, twin.t, reference), _trajectory(prediction, twin.t, reference),
                          twin_metrics=twin_outcome.metrics, reduced_metrics=prediction_outcome.metrics)


def subsample(run: BatchRun, every: int) -> BatchRun:
    """Every ``every``-th row of ``run`` (a run at the physics step onto the control instants)."""
    if every == 1:
        return run
    return BatchRun(label=run.label, t=run.t[::every], theta_d=run.theta_d[::every],
                    theta_l=run.theta_l[::every], omega_d=run.omega_d[::every], omega_l=run.omega_l[::every],
                    tau=run.tau[::every], failure=run.failure)
