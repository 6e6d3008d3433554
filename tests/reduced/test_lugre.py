"""LuGre friction (eq. 17-20) and its linearization (eq. 21-23).

The curves are the oracles of ``tests/support/oracles.py`` (written from the paper, not
used by the program); the program's LuGre is the reduced model's ODE
(:class:`~twin.reduced.model.ReducedPlant`), the design model's bristle rows and
:meth:`~twin.scenario.parameters.LuGre.linearization_gain`. Facts checked:

- after settling at a constant speed ``v`` the friction is the steady-state
  curve ``g(v) sgn(v) + sigma2 v`` (relative 1e-6), four decades of speed,
  both signs, both discs' parameter sets;
- ``|z| <= F_s / sigma0`` is invariant for any velocity history;
- the linearized bristle dynamics is the first-order lag ``1/(s + a)``,
  ``a = sigma0 |v_avg| / F_c``, and at the paper's average speed the nonlinear
  bristle follows it (the paper's Figures 3-4).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import signal
from scipy.integrate import solve_ivp

from support.oracles import (
    bristle_rate,
    friction_torque,
    linear_bristle_rate,
    linear_friction_torque,
    steady_state_friction,
    stribeck,
)
from twin.reduced.model import ReducedPlant, design_model
from twin.scenario import LuGreMode, ReducedOptions
from twin.scenario.parameters import InertiaBox, LuGre, PlantParams

PLANT = PlantParams()
DISCS = {
    "drive": (PLANT.lugre_drive, PLANT.c_d, PLANT.mean_speed_drive),
    "load": (PLANT.lugre_load, PLANT.c_l, PLANT.mean_speed_load),
}
SPEEDS = np.logspace(-3, 1, 9)  # rad/s, four decades


def _g(f: LuGre, v: float) -> float:
    """The Stribeck curve written out once more, scalar, to check the oracle."""
    return f.coulomb + (f.static - f.coulomb) * math.exp(
        -(abs(v) / f.stribeck_velocity) ** f.stribeck_exponent)


def _settle(f: LuGre, v: float) -> float:
    """Integrate eq. 18 at constant ``v`` from ``z = 0`` until 40 time constants have passed."""
    beta = f.sigma0 * abs(v) / _g(f, v)  # bristle pole at speed v, 1/s
    sol = solve_ivp(lambda t, z: [float(bristle_rate(f, z[0], v))], (0.0, 40.0 / beta), [0.0],
                    method="LSODA", rtol=1e-12, atol=1e-18 * f.static / f.sigma0,
                    jac=lambda t, z: [[-beta]])
    assert sol.success
    return float(sol.y[0, -1])


@pytest.mark.parametrize("disc", DISCS)
@pytest.mark.parametrize("sign", (1.0, -1.0))
def test_settled_friction_is_the_steady_state_curve(disc, sign):
    f, viscous, _ = DISCS[disc]
    for speed in SPEEDS:
        v = sign * speed
        z = _settle(f, v)
        settled = float(friction_torque(f, z, v, viscous=viscous))
        expected = _g(f, v) * math.copysign(1.0, v) + viscous * v
        assert settled == pytest.approx(expected, rel=1e-6), f"v = {v}"
        assert float(steady_state_friction(f, v, viscous=viscous)) == pytest.approx(expected, rel=1e-12)


def test_steady_state_curve_has_static_and_coulomb_limits():
    """At ``v -> 0+`` the curve starts at ``F_s``; far above ``v_s`` it is ``F_c``."""
    for f, _, _ in DISCS.values():
        assert float(stribeck(f, 0.0)) == f.static
        assert float(stribeck(f, 50 * f.stribeck_velocity)) == pytest.approx(f.coulomb, rel=1e-15)
        assert float(steady_state_friction(f, -1e-9)) == pytest.approx(-f.static, rel=1e-9)


lugres = st.builds(
    lambda s0, s1, fc, ratio, vs, n: LuGre(sigma0=s0, sigma1=s1, coulomb=fc, static=fc * ratio,
                                          stribeck_velocity=vs, stribeck_exponent=n),
    s0=st.floats(0.1, 1e4), s1=st.floats(0.0, 10.0), fc=st.floats(1e-4, 10.0),
    ratio=st.floats(1.0, 5.0), vs=st.floats(1e-3, 1.0), n=st.sampled_from((1.0, 2.0, 0.5)),
) | st.sampled_from([f for f, _, _ in DISCS.values()])
velocities = st.floats(-20.0, 20.0) | st.sampled_from((0.0, 1e-12, -1e-12))


@given(f=lugres, v=velocities)
def test_bristle_rate_points_inward_on_the_bound(f, v):
    """Nagumo: on ``z = +-F_s/sigma0`` the rate ``z'`` never points out of the band."""
    z_max = f.static / f.sigma0
    assert float(bristle_rate(f, z_max, v)) <= 1e-12 * max(abs(v), 1.0)
    assert float(bristle_rate(f, -z_max, v)) >= -1e-12 * max(abs(v), 1.0)


@given(f=lugres,
       z0=st.floats(-1.0, 1.0),
       history=st.lists(st.tuples(velocities, st.floats(1e-6, 2.0)), min_size=1, max_size=40))
def test_bristle_state_stays_in_the_band_for_any_velocity_history(f, z0, history):
    """``|z(t)| <= F_s / sigma0`` for all t when it starts inside.

    The history is piecewise constant (any measurable history is a limit of
    such). On a segment of constant ``v`` eq. 18 is affine in ``z``,
    ``z' = b0 + b1 z`` with ``b0 = v``, ``b1 = -sigma0 |v| / g(v) <= 0``, so
    the exact solution is ``z_ss + (z - z_ss) exp(b1 h)``, a convex
    combination of ``z`` and ``z_ss = sgn(v) g(v) / sigma0``. Since
    ``F_c <= g <= F_s``, ``|z_ss| <= F_s / sigma0`` and the band is invariant.
    The coefficients are read from :func:`twin.lugre.bristle_rate` itself.
    """
    z_max = f.static / f.sigma0
    z = z0 * z_max
    for v, h in history:
        b0 = float(bristle_rate(f, 0.0, v))
        b1 = float(bristle_rate(f, 1.0, v)) - b0
        assert b1 <= 0.0
        probe = 0.37 * z_max
        assert float(bristle_rate(f, probe, v)) == pytest.approx(b0 + b1 * probe, rel=1e-9, abs=1e-15)
        if b1 < 0.0:
            z_ss = -b0 / b1
            assert abs(z_ss) <= z_max * (1 + 1e-12)
            z = z_ss + (z - z_ss) * math.exp(b1 * h)
        else:  # v == 0: the bristle holds its deflection
            z = z + b0 * h
        assert abs(z) <= z_max * (1 + 1e-12)


@given(f=lugres, v=velocities, z=st.floats(-1.0, 1.0))
def test_friction_torque_is_eq_17(f, v, z):
    z = z * f.static / f.sigma0
    rate = v - f.sigma0 * abs(v) * z / _g(f, v)
    expected = f.sigma0 * z + f.sigma1 * rate + 0.3 * v
    assert float(friction_torque(f, z, v, viscous=0.3)) == pytest.approx(expected, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("disc", DISCS)
def test_linearization_gain_is_eq_23_at_the_paper_speeds(disc):
    f, _, speed = DISCS[disc]
    paper_speed = {"drive": 0.1012, "load": 0.16548}[disc]  # rad/s, paper section 2.4
    assert speed == paper_speed
    a = f.linearization_gain(speed)
    assert a == pytest.approx(f.sigma0 * paper_speed / f.coulomb, rel=1e-15)
    assert f.linearization_gain(-speed) == a  # |v_avg|
    prop = {"drive": PLANT.linearization_gain_drive, "load": PLANT.linearization_gain_load}[disc]
    assert prop == pytest.approx(a, rel=1e-15)


@pytest.mark.parametrize("disc, row, col", (("drive", 4, 2), ("load", 5, 3)))
def test_linearized_bristle_is_a_first_order_lag(disc, row, col):
    """In the design model, ``omega -> z`` is ``1/(s + a)``; its step response is ``(1 - e^-at)/a``."""
    f, _, speed = DISCS[disc]
    a = f.sigma0 * speed / f.coulomb
    m = design_model(PLANT, 4.0e-4, 6.5e-3)
    lag = signal.StateSpace([[m.A[row, row]]], [[m.A[row, col]]], [[1.0]], [[0.0]])
    num, den = signal.ss2tf(lag.A, lag.B, lag.C, lag.D)
    np.testing.assert_allclose(num.ravel(), [0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(den, [1.0, a], rtol=1e-15)
    # the bristle row is driven by its own disc's speed and nothing else
    others = np.delete(m.A[row], [row, col])
    assert np.all(others == 0.0)
    t = np.linspace(0.0, 8.0 / a, 400)
    _, y = signal.step(lag, T=t)
    np.testing.assert_allclose(a * y, 1.0 - np.exp(-a * t), atol=1e-9)
    # the module's linear rate and torque are the same lag and eq. 20
    z, v = 3e-4, 0.2
    assert float(linear_bristle_rate(f, z, v, speed)) == pytest.approx(v - a * z, rel=1e-15)
    assert float(linear_friction_torque(f, z, v, speed)) == pytest.approx(
        (f.sigma0 - f.sigma1 * a) * z + f.sigma1 * v, rel=1e-12)


@pytest.mark.parametrize("disc", DISCS)
def test_nonlinear_bristle_follows_the_lag_at_the_average_speed(disc):
    """The paper's Figures 3-4: a speed step of ``|v_avg|``, nonlinear eq. 18 against eq. 22.

    The two differ only by ``g(v_avg) / F_c - 1``, which the Stribeck curve
    makes tiny when ``v_avg >> v_s`` (assumption of eq. 21).
    """
    f, _, speed = DISCS[disc]
    a = f.sigma0 * speed / f.coulomb
    t = np.linspace(0.0, 10.0 / a, 200)
    sol = solve_ivp(lambda _, z: [float(bristle_rate(f, z[0], speed))], (0.0, t[-1]), [0.0],
                    t_eval=t, method="LSODA", rtol=1e-12, atol=1e-18 * f.static / f.sigma0)
    linear = speed / a * (1.0 - np.exp(-a * t))
    deviation = np.max(np.abs(sol.y[0] - linear)) / np.max(linear)
    stribeck_residual = _g(f, speed) / f.coulomb - 1.0
    assert deviation <= 1.01 * stribeck_residual + 1e-9
    assert deviation < 1e-8


states = st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), velocities, velocities,
                   st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))


@given(x=states, mode=st.sampled_from(list(LuGreMode)))
def test_reduced_plant_friction_is_eq_17_18_or_eq_22(x, mode):
    """The ODE's bristle rates and friction torques against the oracles, both discs, each mode."""
    case = InertiaBox().paper_case()
    plant = ReducedPlant(PLANT, case, ReducedOptions(dead_zone=False, lugre=mode))
    fd, fl = PLANT.lugre_drive, PLANT.lugre_load
    x = list(x)
    x[4] *= fd.static / fd.sigma0
    x[5] *= fl.static / fl.sigma0
    tau = 0.1
    if mode is LuGreMode.NONLINEAR:
        rates = (float(bristle_rate(fd, x[4], x[2])), float(bristle_rate(fl, x[5], x[3])))
        torques = (float(friction_torque(fd, x[4], x[2])), float(friction_torque(fl, x[5], x[3])))
    elif mode is LuGreMode.LINEAR:
        rates = (float(linear_bristle_rate(fd, x[4], x[2], PLANT.mean_speed_drive)),
                 float(linear_bristle_rate(fl, x[5], x[3], PLANT.mean_speed_load)))
        torques = (float(linear_friction_torque(fd, x[4], x[2], PLANT.mean_speed_drive)),
                   float(linear_friction_torque(fl, x[5], x[3], PLANT.mean_speed_load)))
    else:
        rates = torques = (0.0, 0.0)
    got = plant.derivatives(x, tau)
    assert got[4:] == pytest.approx(list(rates), rel=1e-12, abs=1e-15)
    assert plant.friction(x) == pytest.approx(torques, rel=1e-12, abs=1e-15)
    # Newton on each disc with the engaged belt T = K_L delta (eq. 9-10)
    g = PLANT.transmission.teeth_idler_bottom * PLANT.transmission.teeth_load / (
        PLANT.transmission.teeth_drive_pinion * PLANT.transmission.teeth_idler_top)
    T = PLANT.K_L * (x[0] / g - x[1])
    assert got[2] == pytest.approx((tau - PLANT.c_d * x[2] - torques[0] - T / g) / case.J_d_star,
                                   rel=1e-9, abs=1e-9)
    assert got[3] == pytest.approx((T - PLANT.c_l * x[3] - torques[1]) / case.J_l, rel=1e-9, abs=1e-9)
