"""The closed loop's scalar encoder read equals the array one, edges included."""

import math

import numpy as np
from hypothesis import given, strategies as st

from twin.plant.encoders import quantize, quantize_angle

RES = 2 * math.pi / 16000


@given(st.floats(min_value=-50.0, max_value=50.0, allow_nan=False))
def test_scalar_read_equals_array_read(angle):
    assert quantize_angle(angle, RES) == quantize(angle, RES)


def test_scalar_read_on_edges():
    counts = np.arange(-20000, 20000, 997)
    for c in counts:
        angle = float(c) * RES
        assert quantize_angle(angle, RES) == quantize(angle, RES) == float(c) * RES
