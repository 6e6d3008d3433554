"""The mismatch between the twin and the reduced model on the same controller and case."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from twin.runs.metrics import StepMetrics
from twin.runs.trajectory import Trajectory


@dataclass(frozen=True)
class LoadAngleMismatch:
    """``theta_l`` of the twin minus that of the reduced model (same sample instants)."""

    rms_rad: float
    max_rad: float  # max |mismatch|
    settling_time_diff_s: float | None  # twin minus reduced; None if either did not settle
    steady_state_error_diff_rad: float  # twin minus reduced
    limit_cycle_pp_diff_rad: float  # twin minus reduced

    def to_dict(self) -> dict:
        return dict(vars(self))


def load_angle_difference(twin: Trajectory, reduced: Trajectory) -> np.ndarray:
    """``theta_l`` of the twin minus that of the reduced model, sample by sample: the one
    twin-minus-reduced of the package (the mismatch, the consistency check and the figures read it)."""
    if twin.t.shape != reduced.t.shape or not np.array_equal(twin.t, reduced.t):
        raise ValueError("the twin and reduced runs must share their sample instants")
    return twin.theta_l - reduced.theta_l


def load_angle_mismatch(twin: Trajectory, reduced: Trajectory, *, twin_metrics: StepMetrics,
                   reduced_metrics: StepMetrics) -> LoadAngleMismatch:
    """The mismatch of two runs sampled at the same instants (the closed loop's control samples)."""
    mismatch = load_angle_difference(twin, reduced)
    ts = (None if not (twin_metrics.settled and reduced_metrics.settled)
          else twin_metrics.settling_time_s - reduced_metrics.settling_time_s)
    return LoadAngleMismatch(
        rms_rad=float(np.sqrt(np.mean(mismatch ** 2))), max_rad=float(np.max(np.abs(mismatch))),
        settling_time_diff_s=ts,
        steady_state_error_diff_rad=twin_metrics.steady_state_error_rad - reduced_metrics.steady_state_error_rad,
        limit_cycle_pp_diff_rad=twin_metrics.limit_cycle_pp_rad - reduced_metrics.limit_cycle_pp_rad,
    )
