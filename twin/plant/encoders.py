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
from fractions import Fraction

import numpy as np

from twin.errors import ParameterError, require_positive


_EDGE_DIGITS = 9  # counts are rounded to 1e-9 before the floor (edges under round-off)

# The rule is math.floor(round(angle / q, 9)), Python's round being correctly rounded. For arrays:
# floor(round(c, 9)) is floor(c) + 1 exactly when c lies less than 0.5e-9 (the real number) below the
# next whole count, and floor(c) otherwise. The gap t = (floor(c) + 1) - c is exact in floating point
# wherever it is small (Sterbenz), so the test is one comparison with the double nearest 0.5e-9, made
# strict or not by which side of the real number it is.
_HALF_EDGE = 0.5 * 10.0**-_EDGE_DIGITS
_HALF_EDGE_ABOVE = Fraction(_HALF_EDGE) > Fraction(1, 2 * 10**_EDGE_DIGITS)


def _whole_counts(angles: np.ndarray, resolution: float) -> np.ndarray:
    """``floor(round(a / resolution, 9))`` of every entry (floats), vectorized and bit-exact."""
    c = np.asarray(angles, dtype=float) / resolution
    n = np.floor(c)
    t = (n + 1.0) - c
    return n + ((t < _HALF_EDGE) if _HALF_EDGE_ABOVE else (t <= _HALF_EDGE))


def encoder_counts(angle, resolution: float):
    """Whole counts ``floor(angle / resolution)`` (an int array, or an int for a scalar)."""
    require_positive("resolution", resolution)
    counts = _whole_counts(angle, resolution).astype(np.int64)
    return int(counts) if counts.ndim == 0 else counts


def quantize(angle, resolution: float):
    """The angle an encoder of ``resolution`` (rad per count) reads: ``floor(angle / q) q``."""
    require_positive("resolution", resolution)
    q = quantize_angles(angle, resolution)
    return float(q) if q.ndim == 0 else q


def quantize_angles(angles, resolution: float) -> np.ndarray:
    """:func:`quantize_angle` of every entry, vectorized and bit-exact (the batched loops call it).

    ``resolution`` is trusted, as in :func:`quantize_angle`.
    """
    return _whole_counts(angles, resolution) * resolution


def quantize_angle(angle: float, resolution: float) -> float:
    """The encoder's reading of one float, in plain arithmetic: the scalar loop calls it every sample.

    ``resolution`` is trusted (validated where the loop is set up).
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
