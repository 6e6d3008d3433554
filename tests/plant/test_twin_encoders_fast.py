"""The scalar loop's encoder read equals the batched loops' and the array one, edges included."""

import math

import numpy as np
from hypothesis import given, strategies as st

from twin.plant.encoders import encoder_counts, quantize, quantize_angle, quantize_angles

RES = 2 * math.pi / 16000


@given(st.floats(min_value=-50.0, max_value=50.0, allow_nan=False))
def test_scalar_read_equals_array_read(angle):
    assert quantize_angle(angle, RES) == quantize(angle, RES)


def test_scalar_read_on_edges():
    counts = np.arange(-20000, 20000, 997)
    for c in counts:
        angle = float(c) * RES
        assert quantize_angle(angle, RES) == quantize(angle, RES) == float(c) * RES


def test_quantized_angles_are_the_scalar_encoder():
    res = 2 * np.pi / 16000
    angles = np.concatenate([np.arange(-3, 3) * res, np.random.default_rng(5).normal(0, 2, 200)])
    assert quantize_angles(angles, res).tolist() == [quantize_angle(a, res) for a in angles]


def test_vectorized_quantization_is_the_scalar_encoder_at_the_count_edges():
    """Angles within 1e-13 to 1e-7 counts of an edge, on both sides: the 1e-9 edge rule, bit for bit."""
    res = 2 * np.pi / 16000
    rng = np.random.default_rng(7)
    k = rng.integers(-40000, 40000, 4000).astype(float)
    offset = 10 ** rng.uniform(-13, -7, 4000) * rng.choice([-1.0, 1.0], 4000)
    angles = np.concatenate([(k + offset) * res, k * res, (k - 5e-10) * res, rng.normal(0, 3, 1000)])
    ours = quantize_angles(angles, res)
    scalar = [quantize_angle(a, res) for a in angles.tolist()]
    assert ours.tolist() == scalar
    assert quantize(angles, res).tolist() == scalar  # the array read is the same rule
    assert (encoder_counts(angles, res) * res).tolist() == scalar
    bumped = ours > np.floor(angles / res) * res
    assert 100 < bumped.sum() < angles.size  # the edge rule acted, on some readings only
