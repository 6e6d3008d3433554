"""The fixed-step reduced-model integrator against exact and reference solutions."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.optimize import brentq

from twin.errors import ParameterError
from support.oracles import friction_torque, backlash_angle, steady_state_friction, stribeck
from twin.reduced.model import ReducedPlant, design_model
from twin.reduced.simulator import MAX_STEP_RATE, ReducedSimulator, mechanical_rate
from twin.scenario import LuGreMode, ReducedOptions
from twin.scenario.parameters import InertiaBox, InertiaCase, PlantParams

PLANT = PlantParams()
BOX = InertiaBox()
H = 1e-4  # the scenario's physics timestep
LINEAR = ReducedOptions(dead_zone=False, lugre=LuGreMode.OFF)
FULL = ReducedOptions()
# a held-torque profile (tau N m, duration s) that accelerates, reverses through
# the dead zone and v = 0 at speed, then creeps near the breakaway friction
PROFILE = ((0.2, 0.15), (-0.2, 0.15), (0.03, 0.2))


@pytest.mark.parametrize("case", [BOX.paper_case(), BOX.vertices()[3]], ids=lambda c: c.name)
def test_linear_step_matches_the_matrix_exponential(case):
    """Dead zone and LuGre off: x(t) = [e^{At} x0 + integral e^{As} ds B tau], from the augmented exponential."""
    m = design_model(PLANT, case.J_d_star, case.J_l, friction_states=False)
    A, B = np.array(m.A), np.array(m.B2)
    tau = 0.05
    M = np.zeros((5, 5))
    M[:4, :4], M[:4, 4] = A, B[:, 0] * tau
    sim = ReducedSimulator(PLANT, case, LINEAR, physics_timestep=H)
    err = 0.0
    for k in range(1, 101):  # 100 samples over 1 s
        sim.advance(tau, 100)
        exact = expm(M * k * 1e-2)[:4, 4]
        err = max(err, float(np.max(np.abs(np.array(sim.state[:4]) - exact))))
    assert sim.time == pytest.approx(1.0, abs=1e-12)
    assert sim.theta_l > 1.0  # the load really moved
    # RK4 on the 51 rad/s belt mode at 1e-4: ~1e-12 measured; the issue asks for 1e-6 rad
    assert err < 1e-9
    assert sim.state[4:] == [0.0, 0.0] and sim.backlash_angle == 0.0
    assert (sim.friction_d, sim.friction_l) == (0.0, 0.0)


def _reference(options, rtol=1e-10, atol=1e-13, method="Radau"):
    """solve_ivp on ReducedPlant.derivatives, restarted at each torque switch."""
    plant = ReducedPlant(PLANT, BOX.paper_case(), options)
    x, out = np.zeros(6), []
    for tau, duration in PROFILE:
        sol = solve_ivp(lambda t, y: plant.derivatives(y, tau), (0.0, duration), x,
                        method=method, rtol=rtol, atol=atol)
        assert sol.success
        x = sol.y[:, -1]
        out.append(x.copy())
    return out


def _error(options, h, reference):
    sim = ReducedSimulator(PLANT, BOX.paper_case(), options, physics_timestep=h)
    gaps, errs = [], []
    for (tau, duration), ref in zip(PROFILE, reference):
        for _ in range(10):
            sim.advance(tau, round(duration / h / 10))
            gaps.append(sim.backlash_angle)
        errs.append(np.abs(np.array(sim.state) - ref))
    return np.max(errs, axis=0), gaps


def test_full_nonlinear_model_matches_a_tight_reference():
    ref = _reference(FULL)
    # the reference itself: Radau (rtol 1e-10) and DOP853 (rtol 1e-12) agree to 7e-11 (measured)
    other = _reference(FULL, rtol=1e-12, atol=1e-14, method="DOP853")
    assert max(float(np.max(np.abs(a - b))) for a, b in zip(ref, other)) < 1e-9
    err, gaps = _error(FULL, H, ref)
    alpha = PLANT.backlash
    assert max(gaps) == pytest.approx(alpha) and min(gaps) == pytest.approx(-alpha)  # crossed the gap
    # measured at 1e-4: 3.6e-7 rad (theta_d), 8.7e-8 rad (theta_l), 1.9e-6 rad/s (omega_d);
    # one encoder count is 3.9e-4 rad
    assert err[0] < 1e-6 and err[1] < 3e-7
    assert err[2] < 1e-5 and err[3] < 1e-6
    assert err[4] < 1e-10 and err[5] < 1e-10


def test_splitting_is_second_order_on_the_linear_lugre_model():
    """Smooth case (paper's linear bristle lag, no dead zone): halving h divides the error by ~4."""
    options = ReducedOptions(dead_zone=False, lugre=LuGreMode.LINEAR)
    ref = _reference(options, rtol=1e-12, atol=1e-14, method="DOP853")
    e1, _ = _error(options, 2e-4, ref)
    e2, _ = _error(options, 1e-4, ref)
    ratio = e1[:4] / e2[:4]
    assert np.all((ratio > 3.6) & (ratio < 4.4)), ratio


def test_steady_sliding_speed_and_friction_are_the_analytic_balance():
    """At constant torque both discs slide at w_d = g_dl w_l with
    tau = c_d w_d + g_d(w_d) + (c_l w_l + g_l(w_l)) / g_dl and z = g(w) / sigma0."""
    tau, g = 0.3, PLANT.transmission.g_dl
    fd, fl = PLANT.lugre_drive, PLANT.lugre_load

    def balance(w):
        return PLANT.c_d * g * w + stribeck(fd, g * w) + (PLANT.c_l * w + stribeck(fl, w)) / g - tau

    w_l = brentq(balance, 1e-3, 100.0, xtol=1e-14)
    sim = ReducedSimulator(PLANT, BOX.paper_case(), FULL, physics_timestep=H)
    sim.advance(tau, 50000)  # 5 s: the belt mode rattling in the backlash has died out (~1e-10 left)
    assert sim.omega_l == pytest.approx(w_l, rel=1e-8)
    assert sim.omega_d == pytest.approx(g * w_l, rel=1e-8)
    assert sim.state[4] == pytest.approx(float(stribeck(fd, g * w_l)) / fd.sigma0, rel=1e-9)
    assert sim.friction_d == pytest.approx(float(steady_state_friction(fd, g * w_l)), rel=1e-8)
    assert sim.friction_l == pytest.approx(float(steady_state_friction(fl, w_l)), rel=1e-8)
    assert sim.backlash_angle == PLANT.backlash  # the belt pulls: engaged on the positive side


def test_bristle_states_stay_within_the_static_friction_bound():
    """|z| <= F_s / sigma0 under random held torques up to the limit (speeds to ~60 rad/s:
    k = sigma0 |v| / g up to 6e4 1/s, h k = 6, where explicit RK4 is unstable)."""
    rng = np.random.default_rng(7)
    sim = ReducedSimulator(PLANT, BOX.paper_case(), FULL, physics_timestep=H)
    sim.reset([0.0, 0.0, 0.0, 0.0, PLANT.lugre_drive.static / PLANT.lugre_drive.sigma0,
               -PLANT.lugre_load.static / PLANT.lugre_load.sigma0])
    zd_max = PLANT.lugre_drive.static / PLANT.lugre_drive.sigma0
    zl_max = PLANT.lugre_load.static / PLANT.lugre_load.sigma0
    worst, fastest = 0.0, 0.0
    for _ in range(400):
        sim.advance(float(rng.uniform(-0.5, 0.5)), int(rng.integers(1, 100)))
        s = sim.state
        worst = max(worst, abs(s[4]) / zd_max, abs(s[5]) / zl_max)
        fastest = max(fastest, abs(s[2]))
    assert fastest > 20.0  # the stiff regime was visited
    assert sim.finite and worst <= 1.0 + 1e-12


def test_rest_is_an_exact_equilibrium_and_stepping_is_deterministic():
    sim = ReducedSimulator(PLANT, BOX.paper_case(), FULL, physics_timestep=H)
    sim.advance(0.0, 1000)
    assert sim.state == [0.0] * 6
    a = ReducedSimulator(PLANT, BOX.paper_case(), FULL, physics_timestep=H)
    b = ReducedSimulator(PLANT, BOX.paper_case(), FULL, physics_timestep=H)
    a.advance(0.1, 200)
    b.advance(0.1, 50)
    b.advance(0.1, 150)
    assert a.state == b.state and a.steps == b.steps == 200  # bit for bit
    a.reset()
    assert a.state == [0.0] * 6 and a.time == 0.0


def test_signals_are_the_paper_formulas_at_the_simulated_state():
    """Gap position ``clip(theta_d/g_dl - theta_l, +-alpha)`` and eq. 17-18 friction, from the oracles."""
    sim = ReducedSimulator(PLANT, BOX.paper_case(), FULL, physics_timestep=H)
    sim.advance(0.15, 700)
    x = sim.state
    assert (sim.theta_d, sim.theta_l, sim.omega_d, sim.omega_l) == tuple(x[:4])
    assert x[2] > 0.1 and abs(x[4]) > 0  # moving, with a bristle deflection
    delta = x[0] / PLANT.transmission.g_dl - x[1]
    assert sim.backlash_angle == pytest.approx(float(backlash_angle(delta, PLANT.backlash)), rel=1e-14)
    assert sim.friction_d == pytest.approx(float(friction_torque(PLANT.lugre_drive, x[4], x[2])), rel=1e-12)
    assert sim.friction_l == pytest.approx(float(friction_torque(PLANT.lugre_load, x[5], x[3])), rel=1e-12)


# Steady friction across the Stribeck region: two heavy discs (1000 kg m^2, so the
# friction barely changes their speed) coasting inside a 10 rad gap (the belt never
# engages: each disc slides alone). Once the bristles have settled, the friction is
# the measured deceleration, -J dw/dt - c w: no friction function of the program
# is read, only the integrated speeds.
HEAVY = InertiaCase("heavy", 1000.0, 1000.0)
WIDE_GAP = dataclasses.replace(PLANT, backlash=10.0)
STRIBECK_SPEEDS = (0.004, 0.01, 0.02, 0.03, 0.06)  # rad/s; v_s = 0.02 on both discs


@pytest.mark.parametrize("sign", (1.0, -1.0), ids=("forward", "backward"))
def test_steady_friction_follows_the_stribeck_curve_across_v_s(sign):
    """Measured friction within 0.1 % of ``g(v) sgn(v)`` (eq. 19) on both discs, ``v/v_s`` 0.2 .. 3.

    A hump ``F_s - F_c`` 10 % off moves the friction by 2.9 % at 0.004 rad/s on the
    drive (0.5 / 15 of the total), 30 times the tolerance.
    """
    h, settle, window = 1e-3, 6.0, 0.5
    for v in STRIBECK_SPEEDS:
        v *= sign
        sim = ReducedSimulator(WIDE_GAP, HEAVY, FULL, physics_timestep=h)
        sim.reset([0.0, 0.0, v, v, 0.0, 0.0])
        sim.advance(0.0, round(settle / h))
        w0 = np.array(sim.state[2:4])
        sim.advance(0.0, round(window / h))
        w1 = np.array(sim.state[2:4])
        assert abs(sim.backlash_angle) < WIDE_GAP.backlash  # never engaged
        measured = -HEAVY.J_d_star * (w1 - w0) / window - np.array([PLANT.c_d, PLANT.c_l]) * (w0 + w1) / 2
        for disc, f, w in (("drive", PLANT.lugre_drive, (w0[0] + w1[0]) / 2),
                           ("load", PLANT.lugre_load, (w0[1] + w1[1]) / 2)):
            expected = math.copysign(
                f.coulomb + (f.static - f.coulomb) * math.exp(-(abs(w) / f.stribeck_velocity) ** 2), w)
            got = measured[0] if disc == "drive" else measured[1]
            assert got == pytest.approx(expected, rel=1e-3), f"{disc} at {v} rad/s"


def test_bad_arguments_name_the_parameter():
    sim = ReducedSimulator(PLANT, BOX.paper_case(), FULL, physics_timestep=H)
    for kwargs, name in ((dict(tau=math.nan, nsteps=1), "tau"), (dict(tau=0.1, nsteps=-1), "nsteps"),
                         (dict(tau=0.1, nsteps=1.5), "nsteps"), (dict(tau="0.1", nsteps=1), "tau")):
        with pytest.raises(ParameterError) as info:
            sim.advance(**kwargs)
        assert info.value.name == name
    for x0 in ([0.0] * 5, [math.inf] + [0.0] * 5, "state"):
        with pytest.raises(ParameterError) as info:
            sim.reset(x0)
        assert info.value.name == "x0"
    rate = mechanical_rate(PLANT, BOX.paper_case(), FULL)
    assert rate == pytest.approx(math.sqrt(PLANT.lugre_drive.sigma0 / BOX.paper_case().J_d_star))
    with pytest.raises(ParameterError) as info:
        ReducedSimulator(PLANT, BOX.paper_case(), FULL, physics_timestep=1.01 * MAX_STEP_RATE / rate)
    assert info.value.name == "physics_timestep"
    ReducedSimulator(PLANT, BOX.paper_case(), FULL, physics_timestep=0.99 * MAX_STEP_RATE / rate)
    with pytest.raises(ParameterError):
        ReducedSimulator(PLANT, BOX.paper_case(), FULL, physics_timestep=0.0)
