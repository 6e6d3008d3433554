"""Calibration bench: one ``calibrate`` of a synthetic log, timed."""

from __future__ import annotations

import dataclasses
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from twin.bench.timing import best_time, timed
from twin.scenario import Scenario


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
    from twin.plant.builder import build_scenario_twin
    from twin.calibration.fit import fit_log
    from twin.calibration.log import read_log
    from twin.engine.rollout import initial_state, rollout_angles
    from twin.calibration.synthetic import MOVES, moved_scenario, synthetic_log
    from twin.calibration.excitation import excitation_profile

    prior = dataclasses.replace(scenario, excitation=dataclasses.replace(scenario.excitation, duration=log_s))
    truth = moved_scenario(prior, {n: MOVES[n] for n in names if n in MOVES})
    profile = excitation_profile(prior.excitation, sample_time=prior.control_period,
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
