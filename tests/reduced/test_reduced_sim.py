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


# --- survivors of the complete mutation run of twin/reduced/simulator.py (docs/maintainers/mutation.md) ------


def test_a_bad_initial_state_is_refused_with_the_value_and_what_was_expected():
    sim = ReducedSimulator(PLANT, BOX.paper_case(), FULL, physics_timestep=H)
    for x0 in ([0.0] * 5, [math.inf] + [0.0] * 5, ["a"] * 6, 3.0):
        with pytest.raises(ParameterError) as info:
            sim.reset(x0)
        assert (info.value.name, info.value.value, info.value.expected) == ("x0", x0, "six finite numbers")
    assert sim.state == [0.0] * 6  # nothing changed


def test_stepping_in_pieces_is_stepping_at_once_while_both_discs_slide():
    """The state is the whole state: 3000 steps at once or as 1500 + 1500 (both discs moving at the split, so the
    bristle rates recomputed at the start of a call are those the single call carries over), bit for bit."""
    a = ReducedSimulator(PLANT, BOX.paper_case(), FULL, physics_timestep=H)
    b = ReducedSimulator(PLANT, BOX.paper_case(), FULL, physics_timestep=H)
    a.advance(0.2, 3000)
    b.advance(0.2, 1500)
    assert abs(b.omega_d) > 0.1 and abs(b.omega_l) > 0.1
    b.advance(0.2, 1500)
    assert a.state == b.state


def test_creeping_bristles_relax_as_the_ode_says():
    """Free discs decelerating from 3e-3 and -2e-3 rad/s through speeds where the bristle rate sigma0 |v| / g falls
    below 1 1/s (the drive stops and reverses): the simulator's state over 20 ms against Radau on the model's own
    ODE (rtol 1e-11); the bristle deflection is 1e-6 rad, the error 4e-10 (measured)."""
    case = BOX.paper_case()
    x0 = [0.0, 0.0, 3e-3, -2e-3, 0.0, 0.0]
    ref, x = _unforced_against_radau(case, x0, steps=200, rtol=1e-11)
    assert ref[2] * x0[2] < 0  # the drive reversed: it crossed the slow bristle rates
    np.testing.assert_allclose(x[[0, 1, 4, 5]], ref[[0, 1, 4, 5]], rtol=0, atol=1e-8)
    np.testing.assert_allclose(x[2:4], ref[2:4], rtol=0, atol=1e-6)
    pieces = ReducedSimulator(PLANT, case, FULL, physics_timestep=H)
    pieces.reset(x0)
    pieces.advance(0.0, 100)  # split where the speeds are near the Stribeck curve's knee: g(v) is still curved
    pieces.advance(0.0, 100)
    assert list(pieces.state) == x.tolist()  # bit for bit


@pytest.mark.parametrize("disc", ["drive", "load"])
def test_the_step_bound_counts_the_bristle_damping_when_it_dominates(disc):
    """A bristle damping sigma1 large enough that its rate (c + sigma1) / J beats the bristle springs: the
    mechanical rate is the spectral radius of the two-mass model written out here with that damping."""
    case = BOX.paper_case()
    J_d, J_l, K, g = case.J_d_star, case.J_l, PLANT.K_L, PLANT.transmission.g_dl
    key = "lugre_drive" if disc == "drive" else "lugre_load"
    sigma1 = 1.0 if disc == "drive" else 20.0  # 2500 and 3077 1/s against sqrt(sigma0 / J) of 158 and 88 1/s
    plant = dataclasses.replace(PLANT, **{key: dataclasses.replace(getattr(PLANT, key), sigma1=sigma1)})
    cd = plant.c_d + plant.lugre_drive.sigma1
    cl = plant.c_l + plant.lugre_load.sigma1
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-K / (g * g * J_d), K / (g * J_d), -cd / J_d, 0],
                  [K / (g * J_l), -K / J_l, 0, -cl / J_l]])
    rho = float(np.abs(np.linalg.eigvals(A)).max())
    springs = max(math.sqrt(plant.lugre_drive.sigma0 / J_d), math.sqrt(plant.lugre_load.sigma0 / J_l))
    assert rho > 10 * springs
    assert mechanical_rate(plant, case, FULL) == pytest.approx(rho, rel=1e-12)
    off = ReducedOptions(dead_zone=True, lugre=LuGreMode.OFF)  # no friction: neither the damping nor the springs
    A[2, 2], A[3, 3] = -plant.c_d / J_d, -plant.c_l / J_l
    assert mechanical_rate(plant, case, off) == pytest.approx(float(np.abs(np.linalg.eigvals(A)).max()), rel=1e-12)


def test_a_bad_physics_timestep_is_refused_with_its_value():
    for h in (0.0, -1e-4, math.nan):
        with pytest.raises(ParameterError) as info:
            ReducedSimulator(PLANT, BOX.paper_case(), FULL, physics_timestep=h)
        assert info.value.name == "physics_timestep" and (info.value.value == h or math.isnan(h))
    with pytest.raises(ParameterError) as info:
        ReducedSimulator(PLANT, BOX.paper_case(), FULL, physics_timestep=1e-2)
    assert (info.value.name, info.value.value) == ("physics_timestep", 1e-2)


def test_advance_refuses_with_the_value_and_what_was_expected_and_takes_zero_steps():
    sim = ReducedSimulator(PLANT, BOX.paper_case(), FULL, physics_timestep=H)
    for tau in (math.inf, "0.1", True):
        with pytest.raises(ParameterError) as info:
            sim.advance(tau, 1)
        assert (info.value.name, info.value.value, info.value.expected) == ("tau", tau, "a finite torque in N m")
    for n in (-1, 1.5, True):
        with pytest.raises(ParameterError) as info:
            sim.advance(0.1, n)
        assert (info.value.name, info.value.value, info.value.expected) == (
            "nsteps", n, "a whole number of steps >= 0")
    sim.advance(0.1, 0)  # nothing to do, and no error
    assert sim.state == [0.0] * 6 and sim.steps == 0


def test_a_too_coarse_step_is_refused_with_the_largest_step_accepted():
    case = BOX.paper_case()
    rate = mechanical_rate(PLANT, case, FULL)
    with pytest.raises(ParameterError) as info:
        ReducedSimulator(PLANT, case, FULL, physics_timestep=1e-2)
    assert info.value.expected == (f"<= {MAX_STEP_RATE / rate:.3g} s for the reduced model at case {case.name} "
                                   f"(fastest mechanical rate {rate:.4g} 1/s)")
    assert MAX_STEP_RATE / rate == pytest.approx(1.265e-3, rel=1e-3)  # 0.2 / sqrt(10 / 4e-4)


def test_the_simulator_s_model_is_the_plant_at_its_case():
    case = BOX.vertices()[3]
    sim = ReducedSimulator(PLANT, case, FULL, physics_timestep=H)
    x = [0.01, 0.002, 0.3, -0.1, 1e-4, -2e-4]
    assert sim.model.derivatives(x, 0.1) == ReducedPlant(PLANT, case, FULL).derivatives(x, 0.1)


def test_the_bristle_damping_term_near_the_stribeck_speed_matches_the_ode():
    """Free discs at 0.02 and 0.015 rad/s (the Stribeck speed, where g(v) bends most) with relaxed bristles: the
    bristles load up fast (z' = v - sigma0 |v| z / g far from 0), so the sigma1 z' part of the friction, evaluated
    in every RK4 stage, carries. 10 ms against Radau (rtol 1e-12) on the model's own ODE: measured errors 3.2e-7
    and 4.0e-8 rad/s on the speeds, 3.7e-9 and 9.2e-10 rad on the angles."""
    case = BOX.paper_case()
    x0 = [0.0, 0.0, 0.02, 0.015, 0.0, 0.0]
    ref, x = _unforced_against_radau(case, x0, steps=100, rtol=1e-12)
    err = np.abs(x - ref)
    assert err[0] < 1e-8 and err[1] < 2e-9 and err[2] < 6e-7 and err[3] < 2e-7, err


def _unforced_against_radau(case, x0, *, steps: int, rtol: float):
    """``(Radau's state, the simulator's state)`` after ``steps`` physics steps at zero torque from ``x0``."""
    plant = ReducedPlant(PLANT, case, FULL)
    ref = solve_ivp(lambda t, x: plant.derivatives(x, 0.0), (0.0, steps * H), x0, method="Radau", rtol=rtol,
                    atol=1e-16).y[:, -1]
    sim = ReducedSimulator(PLANT, case, FULL, physics_timestep=H)
    sim.reset(x0)
    sim.advance(0.0, steps)
    return ref, np.array(sim.state)
