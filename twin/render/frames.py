"""The video's frames in simulated time: which trajectory samples each frame shows.

Frames are taken at ``t_k = k / fps`` from ``t = 0`` to the last sample
(``floor(t_end fps) + 1`` frames), each signal interpolated linearly from the
trajectory, and stamped with presentation time ``t_k``: the video plays in
real time and its timestamps are simulated time (what :mod:`twin.review`
assumes when it logs ``video/*.mp4`` beside the plots).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from twin.errors import ParameterError
from twin.render.settings import check_fps
from twin.runs.trajectory import Trajectory


@dataclass(frozen=True, eq=False)
class FrameSamples:
    """The trajectory at the video's frame instants ``t = k / fps`` (linear interpolation)."""

    t: np.ndarray  # s
    ref: np.ndarray  # rad
    theta_d: np.ndarray  # rad
    theta_l: np.ndarray  # rad
    tau: np.ndarray  # N m
    backlash_angle: np.ndarray  # rad, load side

    def __len__(self) -> int:
        return int(self.t.size)


def frame_count(t_end: float, fps: Fraction) -> int:
    """Frames at ``k / fps`` for ``k = 0, 1, ...`` up to ``t_end`` (``floor(t_end fps) + 1``)."""
    return int(math.floor(t_end * fps + 1e-9)) + 1


def resample(trajectory: Trajectory, fps) -> FrameSamples:
    """``trajectory`` at ``k / fps`` from 0 to its last sample; before its first sample it holds.

    Raises
    ------
    ParameterError
        ``trajectory``: non-finite values in the columns drawn, or the last
        sample before ``t = 0``.
    """
    rate = check_fps(fps)
    if not isinstance(trajectory, Trajectory):
        raise ParameterError("trajectory", type(trajectory).__name__, "a twin.runs.trajectory.Trajectory")
    columns = ("t", "ref", "theta_d", "theta_l", "tau", "backlash_angle")
    for name in columns:
        if not np.all(np.isfinite(getattr(trajectory, name))):
            raise ParameterError(f"trajectory.{name}", "non-finite values", "finite values to draw")
    t_end = float(trajectory.t[-1])
    if t_end < 0:
        raise ParameterError("trajectory.t", t_end, "a trajectory that reaches t >= 0 (video starts at 0)")
    n = frame_count(t_end, rate)
    times = np.arange(n) * (rate.denominator / rate.numerator)
    return FrameSamples(times, *(np.interp(times, trajectory.t, getattr(trajectory, c))
                                 for c in columns[1:]))
