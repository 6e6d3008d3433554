"""Incremental encoders: angles read as whole counts of the encoder resolution.

An incremental encoder counts the edges it has passed since power-up, so the
angle a controller reads is ``floor(theta / q) q`` with ``q = 2 pi / counts``
(1 count = 3.93e-4 rad at 16000 counts/rev, ECP 220): a reading in ``(theta - q, theta]``,
the same from either direction of travel. Position zero is an edge. An angle within
1e-9 count of an edge counts as on it, so that floating-point round-off does not
lose a count (one revolution reads 16000 counts, not 15999).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from twin.errors import ParameterError, require_positive


_EDGE_DIGITS = 9  # counts are rounded to 1e-9 before the floor (edges under round-off)


def _floor_counts(angle, resolution: float) -> np.ndarray:
    require_positive("resolution", resolution)
    return np.floor(np.round(np.asarray(angle, dtype=float) / resolution, _EDGE_DIGITS))


def encoder_counts(angle, resolution: float):
    """Whole counts ``floor(angle / resolution)`` (an int array, or an int for a scalar)."""
    counts = _floor_counts(angle, resolution).astype(np.int64)
    return int(counts) if counts.ndim == 0 else counts


def quantize(angle, resolution: float):
    """The angle an encoder of ``resolution`` (rad per count) reads: ``floor(angle / q) q``."""
    q = _floor_counts(angle, resolution) * resolution
    return float(q) if q.ndim == 0 else q


def quantize_angle(angle: float, resolution: float) -> float:
    """:func:`quantize` for one float, in plain arithmetic: the closed loop calls it every sample.

    ``resolution`` is trusted (validated where the loop is set up); Python's
    ``round`` to ``_EDGE_DIGITS`` matches numpy's for the counts met here.
    """
    return math.floor(round(angle / resolution, _EDGE_DIGITS)) * resolution


@dataclass(frozen=True)
class Encoder:
    """An encoder of ``counts_per_rev`` counts per revolution."""

    counts_per_rev: int

    def __post_init__(self):
        n = self.counts_per_rev
        if isinstance(n, bool) or not isinstance(n, int) or n <= 0:
            raise ParameterError("counts_per_rev", n, "a whole number of counts > 0")

    @property
    def resolution(self) -> float:
        """One count in rad."""
        return 2.0 * math.pi / self.counts_per_rev

    def read(self, angle):
        """The angle this encoder reads for the true ``angle`` (rad)."""
        return quantize(angle, self.resolution)

    def counts(self, angle):
        """The count this encoder shows for the true ``angle``."""
        return encoder_counts(angle, self.resolution)
