"""A user's state-space law runs its own matrices, and the designs' runtime laws export as StateSpace."""

from __future__ import annotations

import control
import numpy as np
import pytest

from controllers.errors import SpecError
from controllers.export import closed_loop_statespace, law_statespace
from controllers.linear_law import StateSpaceController, StateSpaceLaw, law_from_statespace
from controllers.loop_certificate import LoopPlant
from controllers.margins import MAX_TESTED_DELAY, box_margins
from controllers.runtime import LinearRealization, RuntimeController, VelocitySource, linear_realization

T = 1e-3
# the PID rule's gains at the default spec on the default box (u = K x_e, x_e = [theta_d, theta_l, omega_d, omega_l, q])
K = (0.0, -1.04044391, -0.0229451, 0.0, 3.0)
NAMES = ("theta_d", "theta_l", "omega_d", "omega_l", "int_e")
RNG = np.random.default_rng(7)


def runtime() -> RuntimeController:
    return RuntimeController(K=K, state_names=NAMES, sample_time=T, velocity=VelocitySource.ESTIMATED,
                             velocity_filter_time_constant=0.0167)


def test_the_runtime_controller_runs_the_law_s_matrices():
    law = StateSpaceLaw(A=[[0.9, 0.1], [0.0, 0.5]], B=[[1.0, 0.0], [0.2, -1.0]], C=[[0.3, -0.4]], D=[[0.0, 2.0]],
                        inputs=("theta_l", "reference"), sample_time=T)
    y = RNG.normal(size=(2, 200))
    expected = control.forced_response(law.to_statespace(), U=y).outputs
    ctl = StateSpaceController(law)
    got = [ctl.step(0.0, a, r) for a, r in y.T]
    assert np.allclose(got, expected, rtol=0, atol=1e-12)
    clipped = StateSpaceController(law, torque_limit=0.5)
    assert max(abs(clipped.step(0.0, a, r)) for a, r in y.T) == 0.5  # |D y| reaches 2 |r|: clipped


def test_an_exported_runtime_law_is_the_runtime_controller_between_saturations():
    ctl = runtime()
    ss = law_statespace(ctl)
    assert ss.input_labels == ["theta_d", "theta_l", "reference"] and ss.output_labels == ["torque"] and ss.dt == T
    user = StateSpaceController(law_from_statespace(ss, sample_time=T))
    # from rest (the first sample all zeros: the runtime law's start leaves its memory at zero too)
    y = np.vstack([np.zeros(3), np.cumsum(RNG.normal(scale=1e-3, size=(300, 3)), axis=0)])
    a = [ctl.step(*row) for row in y]
    b = [user.step(*row) for row in y]
    assert np.allclose(a, b, rtol=0, atol=1e-12) and max(map(abs, a)) > 1e-3


def test_the_sampled_loop_tracks_the_reference_exactly_at_steady_state():
    J_d, J_l, k, g = 0.00069, 0.0075, 8.45, 4.0
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-k / (g * g * J_d), k / (g * J_d), -0.004 / J_d, 0],
                  [k / (g * J_l), -k / J_l, 0, -0.05 / J_l]])
    loop = closed_loop_statespace(LoopPlant("centre", A, np.array([[0], [0], [1 / J_d], [0]])),
                                  linear_realization(runtime()), T)
    assert np.abs(np.linalg.eigvals(loop.A)).max() < 1  # stable
    assert control.dcgain(loop) == pytest.approx(np.array([[1.0], [0.0]]), abs=1e-9)  # integral action, no torque


@pytest.mark.parametrize("kwargs, message", [
    (dict(A=[[0.5]], B=[[1.0]], C=[[1.0]], D=[[0.0, 0.0]], inputs=("theta_l", "reference")), r"B = \[1, 1\]"),
    (dict(A=[[0.5, 0.0]], B=[[1.0]], C=[[1.0]], D=[[0.0]], inputs=("theta_l",)), r"A = \[1, 2\]"),
    (dict(A=[[0.5]], B=[[1.0]], C=[[1.0]], D=[[0.0]], inputs=("omega_l",)), "inputs = \\['omega_l'\\]"),
    (dict(A=[[np.nan]], B=[[1.0]], C=[[1.0]], D=[[0.0]], inputs=("theta_l",)), "A = 'a non-finite entry'"),
])
def test_a_bad_law_names_the_field(kwargs, message):
    with pytest.raises(SpecError, match=message):
        StateSpaceLaw(sample_time=T, **kwargs)


def test_a_continuous_or_two_output_system_is_refused():
    with pytest.raises(SpecError, match=r"dt = 0: expected a discrete-time system at the control period 0.001 s"):
        law_from_statespace(control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], inputs=["theta_l"]), sample_time=T)
    two = control.ss([[0.5]], [[1.0]], [[1.0], [1.0]], [[0.0], [0.0]], T, inputs=["theta_l"])
    with pytest.raises(SpecError, match="outputs"):
        law_from_statespace(two, sample_time=T)


@pytest.mark.parametrize("k, tolerated", [(50.0, 30), (1e-3, MAX_TESTED_DELAY)])
def test_the_direct_delay_test_stops_at_its_cap(k, tolerated):
    """u = -k theta_d on an integrator (theta_l a stable lag beside it): delay margin (pi/2 - w T/2) / (w T)
    samples, w T = 2 asin(k T / 2): 30.9 at k = 50; 1.6e6 at k = 1e-3, where the direct test stops at the cap."""
    plant = LoopPlant("integrator", np.diag([0.0, -1.0]), np.array([[1.0], [0.0]]))
    law = LinearRealization(np.zeros((1, 1)), np.zeros((1, 3)), np.zeros((1, 1)), np.array([[-k, 0.0, 0.0]]),
                            ("x1",), ("theta_d", "theta_l", "reference"))
    box = box_margins(law, "none", "rest", [plant], T)
    wT = 2 * np.arcsin(k * T / 2)
    assert box.delay_margin_samples == pytest.approx((np.pi / 2 - wT / 2) / wT, rel=1e-3)
    assert box.tolerated_delay_samples == tolerated and box.delay_test_agrees
