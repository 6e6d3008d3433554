"""The loop's robustness margins: equal to a hand computation on a loop built here, and they bite."""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

from controllers.loop_certificate import (deflated_spectral_radius, discretize, invariant_support, loop_matrix,
                                          operating_law)
from controllers.broken_loop import loop_matrices, loop_response, plant_input_loop
from controllers.margins import box_margins, frequency_grid, point_margins
from controllers.runtime import linear_realization
from twin.design.bristle import bristle_curves
from twin.design.designs import design_one
from twin.design.loop_models import dense_grid, linearized_plant, with_margins
from twin.paper.report import margin_cells
from twin.scenario import Scenario

# its module-scoped fixtures are built once: the whole file runs on one xdist worker (pyproject.toml)
pytestmark = pytest.mark.xdist_group("margins")

REST = (0.0, 0.0)


@pytest.fixture(scope="module")
def small():
    """The paper's scenario on a 3 x 3 grid of the box (9 points: cheap)."""
    sc = Scenario()
    return dataclasses.replace(sc, design=dataclasses.replace(
        sc.design, loop=dataclasses.replace(sc.design.loop, grid_points=3)))


@pytest.fixture(scope="module")
def lq(small):
    """The hand-weighted robust_lq (no bristle states, exact velocity estimate of the counts), with margins."""
    return with_margins(small, design_one(small, "robust_lq"))


def _hand_loop(sc: Scenario, design, case, *, friction: bool = True) -> control.StateSpace:
    """``L(z)`` built here from the plant's matrices and the gain alone.

    The plant at rest with its bristle states removed by hand: on ``z - theta
    = 0`` (the invariant of the pre-sliding spring) ``z = theta``; or the plant
    without friction. Its ZOH by ``expm`` of the augmented matrix. The law
    written out from ``K``: the backward-difference velocities ``(1 - z^-1) /
    T`` and the trapezoidal integral of ``e = -theta_l``, ``T/2 (1 + z^-1) /
    (1 - z^-1)``.
    """
    p = linearized_plant(sc.plant, case, REST if friction else None)
    A = p.A[:4, :4] + (p.A[:4, 4:] @ np.eye(2, 4) if friction else 0)  # z_d = theta_d, z_l = theta_l
    B = p.B[:4]
    T = design.sample_time
    E = scipy.linalg.expm(np.block([[A, B], [np.zeros((1, 5))]]) * T)
    P = control.ss(E[:4, :4], E[:4, 4:], np.eye(2, 4), np.zeros((2, 1)), T)
    K = dict(zip(design.state_names, design.K))
    z = control.tf([1, 0], [1], T)
    diff = (z - 1) / (T * z)
    C_d = K["theta_d"] + K["omega_d"] * diff
    C_l = K["theta_l"] + K["omega_l"] * diff - K["int_e"] * T / 2 * (z + 1) / (z - 1)
    return -(control.ss(C_d) * P[0, 0] + control.ss(C_l) * P[1, 0])


def _hand_margins(L: control.StateSpace, T: float) -> dict:
    """Disk, gain and delay margins of ``L`` by python-control on a dense grid, refined by scipy."""
    w = np.logspace(-3, math.log10(0.999 * math.pi / T), 20000)
    dm = control.disk_margins(L, w, returnall=True)[0]
    i = int(np.argmin(dm))
    alpha = scipy.optimize.minimize_scalar(
        lambda f: control.disk_margins(L, np.array([f]), returnall=True)[0][0],
        bounds=(w[i - 1], w[i + 1]), method="bounded", options={"xatol": 1e-10 * w[i]}).fun
    H = lambda f: complex(np.asarray(L(np.exp(1j * f * T))).ravel()[0])  # noqa: E731
    resp = np.array([H(f) for f in w])
    m = np.abs(resp) - 1
    delays = []
    for k in np.flatnonzero(np.sign(m[:-1]) != np.sign(m[1:])):
        wc = scipy.optimize.brentq(lambda f: abs(H(f)) - 1, w[k], w[k + 1], xtol=1e-14, rtol=1e-14)
        pm = math.degrees(np.angle(H(wc))) + 180.0
        delays.append(math.radians(pm % 360.0) / (wc * T))
    gains = []
    for k in np.flatnonzero(np.sign(resp.imag[:-1]) != np.sign(resp.imag[1:])):
        if resp[k].real < 0:
            wp = scipy.optimize.brentq(lambda f: H(f).imag, w[k], w[k + 1], xtol=1e-14, rtol=1e-14)
            gains.append(1 / abs(H(wp)))
    return {"disk_margin": alpha, "delay_margin_samples": min(delays), "gain_margin": min(g for g in gains if g > 1)}


def _radius(L: control.StateSpace, *, delay: int = 0, gain: float = 1.0) -> float:
    """Spectral radius of the closed loop of ``gain z^-delay L`` (negative feedback), built with python-control."""
    if delay:
        shift = np.eye(delay, k=-1)
        line = control.ss(shift, np.eye(delay, 1), np.eye(1, delay, k=delay - 1), 0, L.dt)  # z^-delay
        L = L * line
    closed = control.feedback(gain * L, 1)
    return float(np.abs(np.linalg.eigvals(closed.A)).max())


@pytest.mark.parametrize("friction", [True, False])
def test_margins_at_one_point_equal_a_hand_computation(small, lq, friction):
    [box] = [b for b in lq.loop_certificate.margins if b.friction is friction]
    case = {c.name: c for c in dense_grid(small)}[box.delay_worst_point]
    hand = _hand_margins(_hand_loop(small, lq, case, friction=friction), lq.sample_time)
    ctl = lq.runtime_controller(torque_limit=None)
    L = plant_input_loop(discretize(linearized_plant(small.plant, case, REST if friction else None), lq.sample_time),
                         linear_realization(ctl), lq.sample_time)
    ours = point_margins(L, lq.sample_time)
    for key, value in hand.items():
        assert getattr(ours, key) == pytest.approx(value, rel=1e-6), key
    assert box.delay_margin_samples == pytest.approx(hand["delay_margin_samples"], rel=1e-6)
    # the disk's gain and phase follow from alpha (balanced disk): g = (2 + alpha) / (2 - alpha)
    a = hand["disk_margin"]
    assert ours.disk_gain_margin_db == pytest.approx(20 * math.log10((2 + a) / (2 - a)), rel=1e-6)
    assert ours.disk_phase_margin_deg == pytest.approx(math.degrees(2 * math.atan(a / 2)), rel=1e-6)


@pytest.mark.parametrize("friction", [True, False])
def test_the_screens_loop_matrices_are_python_controls_series_to_the_bit(small, lq, friction):
    """The screen reads L's matrices without building a StateSpace per point: the same arrays as
    ``-(C * P)`` (the law has states: a non-trivial block structure)."""
    case = dense_grid(small)[-1]
    plant = discretize(linearized_plant(small.plant, case, REST if friction else None), lq.sample_time)
    law = linear_realization(lq.runtime_controller(torque_limit=None))
    L, ours = plant_input_loop(plant, law, lq.sample_time), loop_matrices(plant, law, lq.sample_time)
    assert np.asarray(law.A).size > 0 and ours.dt == L.dt
    for name in "ABCD":
        np.testing.assert_array_equal(getattr(ours, name), np.asarray(getattr(L, name)), err_msg=name)


def test_the_stacked_response_is_python_controls_to_the_bit(small, lq):
    """loop_response evaluates L on the unit circle exactly as ``L.frequency_response`` does."""
    case = dense_grid(small)[0]
    L = plant_input_loop(discretize(linearized_plant(small.plant, case, REST), lq.sample_time),
                         linear_realization(lq.runtime_controller(torque_limit=None)), lq.sample_time)
    w = frequency_grid(lq.sample_time)
    ours = loop_response(L, w)
    np.testing.assert_array_equal(ours, np.asarray(L.frequency_response(w).complex).ravel())
    assert ours.shape == w.shape and np.ptp(np.abs(ours)) > 1.0  # a response that varies, not a constant


def test_the_delay_and_gain_margins_bite(small, lq):
    box = lq.loop_certificate.margins[0]
    assert box.delay_test_agrees and box.tolerated_delay_samples == math.ceil(box.delay_margin_samples) - 1
    case = {c.name: c for c in dense_grid(small)}[box.delay_worst_point]
    L = _hand_loop(small, lq, case)
    d = box.tolerated_delay_samples
    assert d >= 2
    assert _radius(L, delay=d - 1) < 1 and _radius(L, delay=d) < 1  # one sample less, and the margin itself
    assert _radius(L, delay=d + 1) > 1  # the margin exceeded by one sample
    g = box.gain_margin
    assert _radius(L, gain=g * (1 - 1e-4)) < 1 < _radius(L, gain=g * (1 + 1e-4))


def test_the_box_minimum_is_the_smallest_point(small, lq):
    box = lq.loop_certificate.margins[0]
    ctl = lq.runtime_controller(torque_limit=None)
    law, T = linear_realization(ctl), lq.sample_time
    points = {c.name: point_margins(plant_input_loop(discretize(linearized_plant(small.plant, c, REST), T), law, T), T)
              for c in dense_grid(small)}
    assert box.points == len(points) == 9 and not box.unstable_points
    for key, at in (("disk_margin", box.disk_worst_point), ("gain_margin", box.gain_worst_point),
                    ("delay_margin_samples", box.delay_worst_point)):
        smallest = min(points, key=lambda n: getattr(points[n], key))
        assert getattr(box, key) == pytest.approx(getattr(points[smallest], key), rel=1e-9), key
        assert getattr(points[at], key) == pytest.approx(getattr(box, key), rel=1e-9), key


def test_an_unstable_point_has_no_margin(small):
    hand_hinf = design_one(small, "hinf", loop=False)  # cancels the friction: unstable without it
    law = operating_law(hand_hinf.runtime_controller(torque_limit=None), bristle_curves(small.plant), REST)
    plants = [linearized_plant(small.plant, c, None) for c in small.box.vertices()[:2]]
    T = hand_hinf.sample_time
    support = invariant_support(4, "lugre")
    assert deflated_spectral_radius(loop_matrix(discretize(plants[0], T), law, sample_time=T, delay=0), support)[0] > 1
    box = box_margins(law, "lugre", "rest", plants, T)
    assert box.unstable_points == tuple(p.name for p in plants)
    assert (box.disk_margin, box.gain_margin, box.delay_margin_samples, box.tolerated_delay_samples) == (0, 1, 0, -1)
    assert box.to_dict()["delay_frequency"] is None  # no crossover sets it: null, not NaN


def test_the_margins_are_in_controllers_json(lq):
    record = lq.to_dict()["loop_certificate"]["margins"]
    assert [(r["operating_point"], r["friction"]) for r in record] == [("rest", True), ("rest", False)]
    assert set(record[0]) >= {"disk_margin", "disk_gain_margin_db", "disk_phase_margin_deg", "gain_margin",
                              "delay_margin_samples", "tolerated_delay_samples", "delay_worst_point"}
    assert design_one(Scenario(), "robust_lq", loop=False).loop_certificate is None


def test_the_report_cells_show_the_smallest_margins_or_why_not(lq):
    record = lq.to_dict()["loop_certificate"]["margins"]
    disk = min(record, key=lambda m: m["disk_margin"])
    delay = min(record, key=lambda m: m["delay_margin_samples"])
    assert margin_cells(record) == (f"{disk['disk_gain_margin_db']:.3g} / {disk['disk_phase_margin_deg']:.3g}",
                                    f"{min(m['gain_margin'] for m in record):.3g}",
                                    f"{delay['delay_margin_samples']:.3g} ({delay['tolerated_delay_samples']} tolerated)")
    assert margin_cells(None) == ("not run",) * 3
    record[1]["unstable_points"] = ["box_1_1"]
    assert margin_cells(record) == ("none: unstable without friction",) * 3
