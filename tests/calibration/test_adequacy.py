"""The adequacy test of a fit (``twin.calibration.adequacy``): the noise floor, each threshold at its limit,
the Ljung-Box statistic against a textbook computation and scipy's chi-square law, and the example machine
of docs/calibration.md judged by its own twin (the model right)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from twin.calibration.adequacy import (ALPHA, COLOUR_LIMIT, LAGS, RMS_LIMIT, adequacy, explains, ljung_box,
                                       reading_noise)

Q = 2 * math.pi / 16000  # the default encoder's count (rad)
N = 3000


def _white(seed=0, n=N):
    return np.random.default_rng(seed).normal(size=n)


def _coloured(phi=0.9, seed=1, n=N):
    """An AR(1) series: ``c_k = phi c_(k-1) + e_k``."""
    e, c = _white(seed, n), np.empty(n)
    c[0] = e[0]
    for k in range(1, n):
        c[k] = phi * c[k - 1] + e[k]
    return c


def _judge(residual_counts: np.ndarray):
    """``adequacy`` of a log that rests on one count (its floor q / sqrt(12): the second difference is 0)
    against a prediction that leaves ``residual_counts`` on both angles."""
    measured = np.zeros((residual_counts.size, 2))
    predicted = -np.column_stack([residual_counts, residual_counts]) * Q
    return adequacy(measured, predicted, resolution=Q, quantized=True)


def _at_ratio(series: np.ndarray, ratio: float) -> np.ndarray:
    """``series`` scaled so that its RMS is ``ratio`` quantization floors exactly."""
    return series * ratio * (1 / math.sqrt(12)) / math.sqrt(np.mean(series**2))


def _textbook_ljung_box(r, h):
    r = r - r.mean()
    n = r.size
    acf = np.correlate(r, r, mode="full")[n - 1:] / np.sum(r * r)
    return n * (n + 2) * sum(acf[k] ** 2 / (n - k) for k in range(1, h + 1))


def test_ljung_box_is_the_textbook_statistic_and_its_chi_square_p_value():
    for series, white in ((_white(), True), (_coloured(phi=0.3), False)):
        q, p = ljung_box(series)
        oracle = _textbook_ljung_box(series, LAGS)
        assert q == pytest.approx(oracle, rel=1e-12)
        assert p == pytest.approx(chi2.sf(oracle, LAGS), rel=1e-9)
        assert (p > 0.05) if white else (p < 1e-20), (q, p)
    assert ljung_box(np.full(600, 3.0)) == (0.0, 1.0)


def test_reading_noise_is_the_noise_and_quantization_of_slowly_moving_readings():
    """A disc turning slowly (0.3 count a sample), read with 0.5 count of noise: the second-difference
    estimate is the reading error's RMS, sqrt(0.5^2 + 1/12) counts (within 3 %); without noise, at
    0.05 count a sample (a count held for 20 samples), it is below the quantization floor, which then
    is the floor."""
    rng = np.random.default_rng(4)
    angle = 0.3 * np.arange(20000)
    for s in (0.5, 1.0):
        read = np.floor(angle + rng.normal(0.0, s, angle.size))
        assert reading_noise(read[:, None])[0] == pytest.approx(math.sqrt(s**2 + 1 / 12), rel=0.03)
    noiseless = np.floor(angle / 6)[:, None] * Q
    judged = adequacy(np.column_stack([noiseless, noiseless]), np.column_stack([noiseless, noiseless]),
                      resolution=Q, quantized=True)
    assert judged.angles[0].reading_noise < 1 / math.sqrt(12)
    assert judged.angles[0].floor == pytest.approx(1 / math.sqrt(12))


def test_rms_limit_bites_just_above_it():
    white = _white()
    below, above = _judge(_at_ratio(white, 0.99 * RMS_LIMIT)), _judge(_at_ratio(white, 1.01 * RMS_LIMIT))
    assert below.angles[0].ratio == pytest.approx(0.99 * RMS_LIMIT) and below.angles[0].p_value > ALPHA
    assert below.ok and not above.ok
    message = above.message()
    assert message.startswith("the model does not explain the log: residual ")
    assert f"counts (theta_d) against a floor of {1 / math.sqrt(12):.3g}" in message


def test_colour_is_judged_only_above_the_colour_limit():
    coloured = _coloured()
    assert ljung_box(coloured)[1] < 1e-100
    assert _judge(_at_ratio(coloured, 0.99 * COLOUR_LIMIT)).ok
    misfit = _judge(_at_ratio(coloured, 1.01 * COLOUR_LIMIT))
    assert not misfit.ok and "coloured: Ljung-Box p = " in misfit.message()


def _mixed_to_p(target_p: float) -> np.ndarray:
    """White noise plus as much AR(1) colour as makes the Ljung-Box p-value ``target_p`` (bisection)."""
    white, colour = _white(5), _coloured(phi=0.5, seed=6)
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ljung_box(white + mid * colour)[1] > target_p else (lo, mid)
    return white + 0.5 * (lo + hi) * colour


def test_alpha_bites_between_the_colour_and_rms_limits():
    ratio = 0.5 * (COLOUR_LIMIT + RMS_LIMIT)
    for factor, ok in ((1.1, True), (0.9, False)):
        judged = _judge(_at_ratio(_mixed_to_p(factor * ALPHA), ratio))
        assert judged.angles[0].p_value == pytest.approx(factor * ALPHA, rel=1e-3)
        assert judged.ok is ok
    assert explains(RMS_LIMIT, ALPHA) and not explains(RMS_LIMIT, 0.99 * ALPHA)
    assert explains(COLOUR_LIMIT, 0.0) and not explains(math.inf, 1.0)


def test_the_example_machine_is_explained_by_its_own_twin(tmp_path):
    """docs/calibration.md's example log (every default parameter moved, the 12 s excitation, 0.5 count of
    noise), predicted by the machine's own twin, the encoders' zeros at the residual's mean (as the fit
    finds them): the model is right, and the test says so with the margin its thresholds were chosen
    on (RMS ratios 0.95 / 1.00 against 1.5; the 11-parameter fit on this log: 0.95 / 1.00)."""
    from twin.calibration.excitation import excitation_profile
    from twin.calibration.fit import predict
    from twin.calibration.log import read_log
    from twin.calibration.synthetic import MOVES, moved_scenario, synthetic_log
    from twin.scenario import Scenario

    prior = Scenario()
    truth = moved_scenario(prior, MOVES)
    profile = excitation_profile(prior.excitation, sample_time=prior.control_period,
                                 torque_limit=prior.plant.torque_limit)
    synthetic_log(truth, profile.tau, noise_counts=0.5, seed=0, out=tmp_path / "machine.csv")
    log = read_log(tmp_path / "machine.csv", scenario=prior)
    predicted = predict(truth, log, case=prior.box.paper_case().name)
    predicted = predicted + np.mean(log.angles - predicted, axis=0)
    judged = adequacy(log.angles, predicted, resolution=prior.plant.encoder_resolution, quantized=log.quantized)
    assert judged.ok, judged.message()
    for angle in judged.angles:
        assert angle.ratio < 1.1 and angle.p_value > ALPHA, angle
        assert angle.floor == pytest.approx(math.sqrt(0.5**2 + 1 / 12), rel=0.08)
