"""Step metrics on synthetic signals whose metrics are known in closed form."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from twin.errors import ParameterError
from twin.runs.metrics import METRIC_KEYS, METRIC_WORDS, StepMetrics, settling_time, step_metrics

DT = 1e-3
T_END = 5.0


def _t():
    return np.linspace(0.0, T_END, round(T_END / DT) + 1)


def _second_order_error(t, zeta, wn):
    """``e(t) / r`` of the unit step response of ``wn^2 / (s^2 + 2 zeta wn s + wn^2)``."""
    wd = wn * math.sqrt(1 - zeta * zeta)
    return np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta * zeta) * np.sin(wd * t))


def _second_order_settling(zeta, wn, band):
    """Exact 2 % settling time: the extrema of e are at k pi / wd with |e| = exp(-k pi zeta / sqrt(1-zeta^2));
    the last crossing of the band lies after the last extremum above it and is found by root finding."""
    wd = wn * math.sqrt(1 - zeta * zeta)
    decay = math.pi * zeta / math.sqrt(1 - zeta * zeta)
    k = math.floor(-math.log(band) / decay)  # last k with exp(-k decay) > band
    assert math.exp(-k * decay) > band > math.exp(-(k + 1) * decay)
    f = lambda s: abs(float(_second_order_error(np.array(s), zeta, wn))) - band  # noqa: E731
    return brentq(f, k * math.pi / wd, (k + 1) * math.pi / wd, xtol=1e-14)


@pytest.mark.parametrize("zeta, wn", [(0.3, 10.0), (0.5, 6.0), (0.15, 20.0)])
def test_second_order_overshoot_and_settling_match_the_analytic_values(zeta, wn):
    r = math.pi / 2
    t = _t()
    y = r * (1 - _second_order_error(t, zeta, wn))
    m = step_metrics(t=t, reference=r, theta_l=y, tau=np.zeros_like(t))
    overshoot = 100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta * zeta))
    # sampling the peak at DT misses it by at most 0.5 |y''| (DT/2)^2 ~ wn^2 r DT^2 / 8
    assert m.overshoot_pct == pytest.approx(overshoot, abs=100 * wn**2 * DT**2 / 8)
    # linear interpolation of the crossing: error O(DT^2 |e''| / |e'|) << 1e-5 s here
    assert m.settling_time_s == pytest.approx(_second_order_settling(zeta, wn, 0.02), abs=1e-5)


def test_first_order_step_metrics_are_the_closed_forms():
    r, T = 1.2, 0.3
    t = _t()
    y = r * (1 - np.exp(-t / T))
    tau = 0.4 * np.exp(-t / T) - 0.05
    m = step_metrics(t=t, reference=r, theta_l=y, tau=tau)
    assert m.settling_time_s == pytest.approx(T * math.log(50), abs=1e-6)  # |e| = r e^{-t/T} = 0.02 r
    assert m.overshoot_pct == 0.0
    assert m.iae == pytest.approx(r * T * (1 - math.exp(-T_END / T)), rel=1e-6)  # trapezoid: O(DT^2/T^2)
    # tail [4, 5]: mean of r e^{-t/T} = r T (e^{-4/T} - e^{-5/T}) / 1
    assert m.steady_state_error_rad == pytest.approx(r * T * (math.exp(-4 / T) - math.exp(-5 / T)), rel=1e-5)
    assert m.limit_cycle_pp_rad == 0.0  # a one-way creep is no oscillation
    assert m.tail_drift_rad == pytest.approx(r * (math.exp(-4 / T) - math.exp(-5 / T)), rel=1e-9)
    assert m.peak_torque_nm == pytest.approx(0.35, abs=1e-15)


def test_limit_cycle_of_known_amplitude_never_settles():
    r, T, A, bias, f = math.pi / 2, 0.2, 0.04, 0.003, 2.0
    t = _t()
    y = (r - bias) * (1 - np.exp(-t / T)) + A * np.sin(2 * math.pi * f * t)
    m = step_metrics(t=t, reference=r, theta_l=y, tau=np.ones_like(t))
    assert A + bias > 0.02 * r  # the cycle leaves the 2 % band at its peaks
    assert m.settling_time_s is None and not m.settled
    # peaks at 0.125 + k/2 s lie on the 1 ms grid; the transient is e^{-20} there
    assert m.limit_cycle_pp_rad == pytest.approx(2 * A, abs=1e-8)
    # two whole periods in the tail: the sine averages out, the offset remains
    assert m.steady_state_error_rad == pytest.approx(bias, abs=1e-8)


def test_limit_cycle_tells_an_oscillation_from_a_creep():
    t = _t()
    tail = t >= 4.0
    creep = 0.01 * t  # one way, 0.01 rad over the tail
    cycle = 0.002 * np.sin(2 * math.pi * 4 * t)  # 0.004 rad peak to peak, four periods in the tail
    crept = step_metrics(t=t, reference=1.0, theta_l=1 - np.exp(-t / 0.1) + creep, tau=np.zeros_like(t))
    assert crept.limit_cycle_pp_rad == 0.0
    assert crept.tail_drift_rad == pytest.approx(0.01, abs=1e-12)
    both = step_metrics(t=t, reference=1.0, theta_l=1 - np.exp(-t / 0.1) + creep + cycle, tau=np.zeros_like(t))
    # the oscillation's swing, about its peak-to-peak: the creep adds to one way and takes from the other
    assert 0.004 - 0.01 / 8 <= both.limit_cycle_pp_rad <= 0.004 + 0.01 / 8
    assert np.ptp((creep + cycle)[tail]) > 0.01  # what the old max - min measure reported
    assert both.tail_drift_rad == pytest.approx(0.01, abs=1e-9)


def test_small_limit_cycle_inside_the_band_settles():
    r, T, A = 1.0, 0.2, 0.005
    t = _t()
    y = r * (1 - np.exp(-t / T)) + A * np.sin(2 * math.pi * 3 * t)
    m = step_metrics(t=t, reference=r, theta_l=y, tau=np.zeros_like(t))
    assert m.settled and 0.5 < m.settling_time_s < T * math.log(r / (0.02 - A))  # bound by the envelope
    assert m.limit_cycle_pp_rad == pytest.approx(2 * A, abs=1e-6)


def test_a_mirrored_step_has_the_same_metrics_and_opposite_error():
    t = _t()
    y = 1 - _second_order_error(t, 0.4, 8.0)
    up = step_metrics(t=t, reference=1.0, theta_l=0.97 * y, tau=0.2 * np.cos(t))
    down = step_metrics(t=t, reference=-1.0, theta_l=-0.97 * y, tau=-0.2 * np.cos(t))
    assert down.overshoot_pct == pytest.approx(up.overshoot_pct, abs=1e-12)
    assert down.settling_time_s == up.settling_time_s  # both None: stops 3 % short
    assert down.steady_state_error_rad == pytest.approx(-up.steady_state_error_rad, abs=1e-15)
    assert up.steady_state_error_rad == pytest.approx(0.03, abs=1e-6)
    assert down.iae == pytest.approx(up.iae, abs=1e-12)


def test_step_from_a_non_zero_start_uses_its_own_size():
    t = _t()
    y0, r, T = 0.5, 0.7, 0.1
    y = r - (r - y0) * np.exp(-t / T)
    m = step_metrics(t=t, reference=r, theta_l=y, tau=np.zeros_like(t))
    assert m.settling_time_s == pytest.approx(T * math.log(50), abs=1e-6)


def test_settling_time_interpolates_the_last_exit():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    assert settling_time(t, np.array([1.0, 0.5, 0.1, 0.0]), 0.3) == pytest.approx(1.5)
    assert settling_time(t, np.array([0.1, 0.5, 0.1, 0.0]), 0.3) == pytest.approx(1.5)
    assert settling_time(t, np.array([0.1, 0.0, 0.1, 0.0]), 0.3) == 0.0
    assert settling_time(t, np.array([1.0, 0.0, 0.1, 0.4]), 0.3) is None


def test_to_dict_is_valid_json_with_null_for_not_settled():
    m = StepMetrics(None, 1.5, 0.001, 0.2, 0.5, 0.004, -0.001)
    d = m.to_dict()
    assert tuple(d) == METRIC_KEYS
    text = json.dumps(d, allow_nan=False)
    assert json.loads(text)["settling_time_s"] is None
    assert StepMetrics.from_dict(json.loads(text)) == m
    with pytest.raises(ParameterError):
        StepMetrics.from_dict({"iae": 1.0})


@pytest.mark.parametrize("kwargs, name", [
    (dict(t=[0.0, 1.0, 2.0], reference=1.0, theta_l=[0.0, 1.0], tau=[0.0, 0.0, 0.0]), "theta_l"),
    (dict(t=[0.0, 1.0, 1.0], reference=1.0, theta_l=[0.0, 1.0, 1.0], tau=[0.0, 0.0, 0.0]), "t"),
    (dict(t=[0.0, 1.0, 2.0], reference=1.0, theta_l=[0.0, math.nan, 1.0], tau=[0.0, 0.0, 0.0]), "theta_l"),
    (dict(t=[0.0, 1.0, 2.0], reference=0.0, theta_l=[0.0, 0.0, 0.0], tau=[0.0, 0.0, 0.0]), "reference"),
    (dict(t=[0.0, 1.0, 2.0], reference=math.inf, theta_l=[0.0, 0.0, 0.0], tau=[0.0, 0.0, 0.0]), "reference"),
    (dict(t=[0.0], reference=1.0, theta_l=[0.0], tau=[0.0]), "t"),
    (dict(t=[0.0, 1.0], reference=1.0, theta_l=[0.0, 1.0], tau=[0.0, 0.0], band=0.0), "band"),
])
def test_bad_signals_name_the_parameter(kwargs, name):
    with pytest.raises(ParameterError) as info:
        step_metrics(**kwargs)
    assert info.value.name == name


def test_trajectory_metrics_use_the_final_reference():
    from twin.runs.metrics import trajectory_metrics
    from twin.runs.trajectory import Trajectory

    t = _t()
    r, T = math.pi / 2, 0.25
    y = r * (1 - np.exp(-t / T))
    zeros = np.zeros_like(t)
    tr = Trajectory(t, np.full_like(t, r), zeros, y, zeros, zeros, 0.1 * np.cos(t), zeros, zeros, zeros)
    assert trajectory_metrics(tr) == step_metrics(t=t, reference=r, theta_l=y, tau=0.1 * np.cos(t))
    assert trajectory_metrics(tr).settling_time_s == pytest.approx(T * math.log(50), abs=1e-6)


# --- found by mutation testing (docs/maintainers/mutation.md) ----------------------------------


def test_metrics_do_not_depend_on_when_the_record_starts():
    """A record starting at t0 = 5 s gives the same numbers (settling time counted from t[0])."""
    t = np.linspace(0.0, 2.0, 2001)
    y = 1.0 - np.exp(-5.0 * t)
    tau = np.exp(-t)
    at_zero = step_metrics(t=t, reference=1.0, theta_l=y, tau=tau)
    later = step_metrics(t=t + 5.0, reference=1.0, theta_l=y, tau=tau)
    assert at_zero.settling_time_s == pytest.approx(np.log(50.0) / 5.0, rel=1e-4)  # |e| = 0.02 at ln(50)/5
    for name in at_zero.to_dict():
        assert getattr(later, name) == pytest.approx(getattr(at_zero, name), rel=1e-9, abs=1e-12)


def test_a_tail_of_one_sample_takes_the_last_error():
    """Three samples at 0, 1 and 10 s: the 20 % tail holds only the last one, whose error is 0.25 rad."""
    m = step_metrics(t=[0.0, 1.0, 10.0], reference=1.0, theta_l=[0.0, 0.5, 0.75], tau=[0.1, -0.3, 0.2])
    assert m.steady_state_error_rad == 0.25 and m.limit_cycle_pp_rad == 0.0 and m.peak_torque_nm == 0.3


def test_the_trajectory_target_is_the_last_reference_sample():
    from twin.runs.metrics import trajectory_metrics

    class Record:  # a trajectory whose reference moves at its last sample
        t = np.array([0.0, 1.0, 2.0])
        ref = np.array([1.0, 1.0, 2.0])
        theta_l = np.array([0.0, 1.0, 2.0])
        tau = np.array([0.0, 0.0, 0.0])

    assert trajectory_metrics(Record()).steady_state_error_rad == 0.0


@pytest.mark.parametrize("kwargs, message", [
    (dict(t=[0.0, 1.0], theta_l=["a", "b"], tau=[0, 0]), "theta_l = ['a', 'b']: expected a 1-D array of numbers"),
    (dict(t=[0.0], theta_l=[0.0], tau=[0.0]), "t = 'array of shape (1,)': expected a 1-D array of at least 2 samples"),
    (dict(t=[0.0, 1.0, 2.0], theta_l=[0.0, 1.0], tau=[0.0, 0.0, 0.0]),
     "theta_l = '2 samples': expected 3 samples, as many as t"),
    (dict(t=[1.0, 0.0], theta_l=[0.0, 1.0], tau=[0.0, 0.0]),
     "t = 'non-increasing samples': expected strictly increasing sample instants"),
])
def test_signal_refusals_say_what_was_expected(kwargs, message):
    with pytest.raises(ParameterError) as info:
        step_metrics(reference=1.0, **kwargs)
    assert str(info.value) == message


def test_metrics_from_a_dict_with_missing_keys_is_refused_naming_them():
    with pytest.raises(ParameterError) as info:
        StepMetrics.from_dict({"iae": 0.1})
    assert str(info.value) == ("metrics = {'iae': 0.1}: expected an object with the keys settling_time_s, "
                               "overshoot_pct, steady_state_error_rad, iae, peak_torque_nm, limit_cycle_pp_rad, "
                               "tail_drift_rad")


def test_a_torque_of_another_length_is_refused_by_name():
    with pytest.raises(ParameterError) as info:
        step_metrics(t=[0.0, 1.0], reference=1.0, theta_l=[0.0, 1.0], tau=[0.0, 0.0, 0.0])
    assert str(info.value) == "tau = '3 samples': expected 2 samples, as many as t"


def test_every_metric_has_its_words_and_the_unit_its_name_says():
    assert tuple(METRIC_WORDS) == METRIC_KEYS  # the summary's rows, in the metrics' order
    suffix_units = {"_s": "s", "_pct": "%", "_rad": "rad", "_nm": "N m"}
    for key, (words, unit) in METRIC_WORDS.items():
        suffix = next((s for s in suffix_units if key.endswith(s)), None)
        assert unit == (suffix_units[suffix] if suffix else "rad s"), (key, unit)  # iae: rad s
        assert words and words == words.strip()


# --- survivors of the complete mutation run of twin/runs/metrics.py (docs/maintainers/mutation.md) ---------


@pytest.mark.parametrize("kwargs, message", [
    (dict(theta_l=[0.0, math.nan, 1.0]), "theta_l = 'non-finite samples': expected finite samples "
                                         "(a diverged run has no metrics)"),
    (dict(reference=True), "reference = True: expected a finite angle in rad"),
    (dict(reference="1"), "reference = '1': expected a finite angle in rad"),
    (dict(reference=math.nan), "reference = nan: expected a finite angle in rad"),
    (dict(band=1.0), "band = 1.0: expected a fraction in (0, 1)"),
    (dict(band=1.5), "band = 1.5: expected a fraction in (0, 1)"),
    (dict(tail=0.0), "tail = 0.0: expected a fraction in (0, 1)"),
    (dict(reference=0.25, theta_l=[0.25, 1.0, 1.0]), "reference = 0.25: expected different from "
                                                     "theta_l[0] = np.float64(0.25) (a step)"),
])
def test_every_step_refusal_names_the_parameter_its_value_and_what_was_expected(kwargs, message):
    args = dict(t=[0.0, 1.0, 2.0], reference=1.0, theta_l=[0.0, 1.0, 1.0], tau=[0.0, 0.0, 0.0]) | kwargs
    with pytest.raises(ParameterError) as info:
        step_metrics(**args)
    assert str(info.value) == message


def test_an_error_on_the_band_edge_is_inside_the_band():
    """|e| <= bound is settled: 0.25 is exact in binary, the step is 1, the band 0.25."""
    assert settling_time(np.array([0.0, 1.0, 2.0]), np.array([1.0, 0.25, 0.25]), 0.25) == pytest.approx(1.0)
    m = step_metrics(t=[0.0, 1.0, 2.0, 3.0], reference=1.0, theta_l=[0.0, 0.75, 0.75, 0.75], tau=[0.0] * 4,
                     band=0.25, tail=0.5)
    assert m.settling_time_s == pytest.approx(1.0)


def test_settling_as_the_steady_state_window_begins_counts_as_settled():
    """In the band from exactly t = 2 s, the tail's first sample (0..4 s, tail 0.5, band 0.25): settled, at 2 s."""
    t = [0.0, 1.0, 2.0, 3.0, 4.0]
    m = step_metrics(t=t, reference=1.0, theta_l=[0.0, 0.5, 0.75, 0.75, 0.75], tau=[0.0] * 5, band=0.25, tail=0.5)
    assert m.settling_time_s == 2.0
    late = step_metrics(t=t, reference=1.0, theta_l=[0.0, 0.5, 0.7, 0.75, 0.75], tau=[0.0] * 5, band=0.25,
                        tail=0.5)
    assert late.settling_time_s is None  # the band is left after 2 s, inside the window


def test_the_steady_state_error_is_the_tail_mean_whatever_the_tail_lasts():
    """An error from 0.1 to 0.2 over a tail of two samples 0.5 s apart: its mean 0.15 (not the last, 0.2,
    nor the integral times the duration, 0.0375)."""
    m = step_metrics(t=[0.0, 2.0, 2.5], reference=1.0, theta_l=[0.0, 0.9, 0.8], tau=[0.0] * 3, tail=0.25)
    assert m.steady_state_error_rad == pytest.approx(0.15, rel=1e-12)


def test_the_oscillation_of_a_signal_below_zero():
    """From -1 up to 0 (a rise of 1) and down to -0.5 (a fall of 0.5): the smaller, 0.5."""
    from twin.runs.metrics import oscillation

    assert oscillation(np.array([-1.0, 0.0, -0.5])) == 0.5


def test_trajectory_metrics_pass_the_band_and_tail_on():
    from twin.runs.metrics import trajectory_metrics

    class Record:
        t = np.linspace(0.0, 4.0, 401)
        ref = np.ones_like(t)
        theta_l = 1.0 - np.exp(-t)
        tau = np.zeros_like(t)

    wide = trajectory_metrics(Record(), band=0.1)
    assert wide.settling_time_s == pytest.approx(math.log(10.0), rel=1e-4)
    assert wide != trajectory_metrics(Record())
