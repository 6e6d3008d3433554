"""The reduced model: the linear design model against the nonlinear ODE, and the belt mode.

Facts checked:

- with the backlash engaged (``|delta| > alpha``) and LuGre linearized, the
  ODE is affine and ``A``, ``B2`` equal its finite-difference Jacobians and
  ``B1`` its derivative in ``d_alpha`` (relative 1e-6); and
  ``f(x, tau) = A x + B1 d_alpha + B2 tau`` holds for *every* state, in the
  band too (eq. 13 makes the dead zone exact as a disturbance);
- friction and damping removed: the non-rigid eigenvalues are the two-mass
  belt mode ``omega^2 = K_L (1/J_l + 1/(g_dl^2 J_d*))`` (relative 1e-9);
- the drive sees ``-T/g_dl`` (eq. 15), not ``+T/g_dl`` (printed eq. 9): the
  ODE's power balance closes.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from twin.errors import ParameterError
from twin.reduced.model import RIGID_STATE_NAMES, STATE_NAMES, ReducedPlant, belt_mode, design_model
from twin.scenario import LuGreMode, ReducedOptions
from twin.scenario.parameters import InertiaBox, InertiaCase, PlantParams

PLANT = PlantParams()
BOX = InertiaBox()
G_DL = PLANT.transmission.g_dl
ALPHA = PLANT.backlash
LINEAR = ReducedOptions(dead_zone=True, lugre=LuGreMode.LINEAR)
OFF = ReducedOptions(dead_zone=True, lugre=LuGreMode.OFF)

unit = st.floats(0.0, 1.0)
cases = st.sampled_from(BOX.cases()) | st.builds(
    lambda s, t: InertiaCase(
        "sample",
        BOX.J_d_star[0] + s * (BOX.J_d_star[1] - BOX.J_d_star[0]),
        BOX.J_l[0] + t * (BOX.J_l[1] - BOX.J_l[0])),
    unit, unit)


def _state(theta_l, delta, omega_d, omega_l, z_d, z_l):
    """State with load-side belt stretch ``delta = theta_d/g_dl - theta_l``."""
    return np.array([G_DL * (theta_l + delta), theta_l, omega_d, omega_l, z_d, z_l])


engaged_states = st.builds(
    lambda th, mag, sign, wd, wl, zd, zl: _state(th, sign * (ALPHA + mag), wd, wl, zd, zl),
    st.floats(-3.0, 3.0), st.floats(0.005, 0.2), st.sampled_from((1.0, -1.0)),
    st.floats(-20.0, 20.0), st.floats(-5.0, 5.0), st.floats(-2e-3, 2e-3), st.floats(-2e-3, 2e-3))
any_states = st.builds(
    _state, st.floats(-3.0, 3.0), st.floats(-0.2, 0.2),
    st.floats(-20.0, 20.0), st.floats(-5.0, 5.0), st.floats(-2e-3, 2e-3), st.floats(-2e-3, 2e-3))
torques = st.floats(-0.5, 0.5)


def _f(plant: ReducedPlant, x, tau) -> np.ndarray:
    return np.asarray(plant.derivatives(list(x), tau), dtype=float)


def _assert_rel(actual, expected, rel):
    """``|actual - expected| <= rel |expected|`` entrywise, with the floor ``rel * 1e-6 * max|expected|``.

    The floor lets structural zeros absorb rounding (1e-12 of the largest entry).
    """
    actual, expected = np.asarray(actual), np.asarray(expected)
    floor = rel * 1e-6 * np.max(np.abs(expected))
    err = np.abs(actual - expected)
    bad = ~(err <= rel * np.abs(expected) + floor)  # a NaN on either side fails too
    assert not bad.any(), f"max error {err.max():.3g} at {np.argwhere(bad)[:3].tolist()}"


@given(case=cases, x=engaged_states, tau=torques)
def test_A_and_B2_are_the_jacobian_of_the_engaged_ode(case, x, tau):
    plant = ReducedPlant(PLANT, case, LINEAR)
    m = design_model(PLANT, case.J_d_star, case.J_l)
    steps = np.array([1e-4, 1e-4, 1e-3, 1e-3, 1e-7, 1e-7])  # small against the 5 mrad margin to the band
    jac = np.empty((6, 6))
    for k, h in enumerate(steps):
        e = np.zeros(6)
        e[k] = h
        jac[:, k] = (_f(plant, x + e, tau) - _f(plant, x - e, tau)) / (2 * h)
    _assert_rel(jac, m.A, 1e-6)
    b2 = (_f(plant, x, tau + 1e-3) - _f(plant, x, tau - 1e-3)) / 2e-3
    _assert_rel(b2, m.B2[:, 0], 1e-6)


@given(case=cases, x=engaged_states, tau=torques)
def test_B1_is_the_derivative_in_the_backlash_disturbance(case, x, tau):
    """Engaged, ``d_alpha = -alpha sgn(delta)``, so ``df/d alpha = -sgn(delta) B1``."""
    m = design_model(PLANT, case.J_d_star, case.J_l)
    sign = np.sign(x[0] / G_DL - x[1])
    h = 1e-4
    f = [_f(ReducedPlant(dataclasses.replace(PLANT, backlash=ALPHA + s * h), case, LINEAR), x, tau)
         for s in (1.0, -1.0)]
    b1 = -sign * (f[0] - f[1]) / (2 * h)
    _assert_rel(b1, m.B1[:, 0], 1e-6)


@given(case=cases, x=any_states, tau=torques)
def test_ode_is_the_linear_model_with_the_backlash_disturbance(case, x, tau):
    """``x' = A x + B1 d_alpha + B2 tau`` with ``d_alpha`` of eq. 14, inside the band and out."""
    plant = ReducedPlant(PLANT, case, LINEAR)
    m = design_model(PLANT, case.J_d_star, case.J_l)
    delta = x[0] / G_DL - x[1]
    d_alpha = -np.clip(delta, -ALPHA, ALPHA)
    linear = m.A @ x + m.B1[:, 0] * d_alpha + m.B2[:, 0] * tau
    scale = np.abs(m.A) @ np.abs(x) + np.abs(m.B1[:, 0]) * ALPHA + np.abs(m.B2[:, 0] * tau)
    np.testing.assert_array_less(np.abs(_f(plant, x, tau) - linear), 1e-12 * scale + 1e-300)


@given(case=cases, x=any_states, tau=torques)
def test_rigid_model_is_the_ode_without_lugre(case, x, tau):
    """``friction_states=False``: the 4-state model is the ODE with LuGre off."""
    m = design_model(PLANT, case.J_d_star, case.J_l, friction_states=False)
    assert m.state_names == RIGID_STATE_NAMES and m.A.shape == (4, 4)
    x = x.copy()
    x[4:] = 0.0
    f = _f(ReducedPlant(PLANT, case, OFF), x, tau)
    d_alpha = -np.clip(x[0] / G_DL - x[1], -ALPHA, ALPHA)
    linear = m.A @ x[:4] + m.B1[:, 0] * d_alpha + m.B2[:, 0] * tau
    np.testing.assert_allclose(f[:4], linear, rtol=1e-12, atol=1e-9)
    assert f[4] == f[5] == 0.0


def test_design_model_layout():
    """State order, ``C`` picks ``theta_l``, the input enters the drive acceleration only."""
    m = design_model(PLANT, 4.0e-4, 6.5e-3)
    assert m.state_names == STATE_NAMES == (
        "theta_d", "theta_l", "omega_d", "omega_l", "z_d", "z_l")
    x = np.arange(1.0, 7.0)
    assert (m.C @ x).tolist() == [x[1]]
    assert m.B2[:, 0].tolist() == [0, 0, 1 / 4.0e-4, 0, 0, 0]
    K, g = PLANT.K_L, G_DL
    assert m.B1[:, 0].tolist() == pytest.approx([0, 0, -K / (g * 4.0e-4), K / 6.5e-3, 0, 0], rel=1e-15)
    assert m.A.shape == (6, 6) and m.B1.shape == m.B2.shape == (6, 1) and m.C.shape == (1, 6)
    with pytest.raises(ValueError):
        m.A[0, 0] = 1.0  # frozen


def _undamped(plant: PlantParams) -> PlantParams:
    return dataclasses.replace(plant, c_d=0.0, c_l=0.0)


@given(case=cases, K_L=st.floats(0.5, 50.0))
def test_undamped_belt_mode_is_the_two_mass_frequency(case, K_L):
    plant = _undamped(dataclasses.replace(PLANT, K_L=K_L))
    m = design_model(plant, case.J_d_star, case.J_l, friction_states=False)
    ev = np.linalg.eigvals(m.A)
    order = np.argsort(np.abs(ev))
    rigid, flexible = ev[order[:2]], ev[order[2:]]
    omega2 = K_L * (1.0 / case.J_l + 1.0 / (G_DL**2 * case.J_d_star))
    # the rigid pair is a double zero (a Jordan block: eigvals resolve it to ~sqrt(eps))
    assert np.all(np.abs(rigid) < 1e-6 * np.sqrt(omega2))
    assert np.all(np.abs(flexible.real) <= 1e-9 * np.sqrt(omega2))
    np.testing.assert_allclose(flexible.imag**2, omega2, rtol=1e-9)
    assert sorted(np.sign(flexible.imag)) == [-1.0, 1.0]
    wn, zeta = belt_mode(plant, case.J_d_star, case.J_l)
    assert wn**2 == pytest.approx(omega2, rel=1e-12)
    assert abs(zeta) < 1e-9


def test_belt_mode_at_the_paper_condition():
    """Nominal (minimum) inertias: 51.19 rad/s (8.147 Hz); damping from c_d, c_l alone."""
    wn, zeta = belt_mode(PLANT, 4.0e-4, 6.5e-3)
    assert wn == pytest.approx(np.sqrt(8.45 * (1 / 6.5e-3 + 1 / (16 * 4.0e-4))), rel=1e-12)
    assert wn == pytest.approx(51.19, abs=0.01)
    m = design_model(PLANT, 4.0e-4, 6.5e-3, friction_states=False)
    pair = [p for p in m.poles() if p.imag > 0][0]
    assert zeta == pytest.approx(-pair.real / abs(pair), rel=1e-12)
    assert 0.0 < zeta < 0.2


@given(case=cases, x=any_states, tau=torques)
def test_power_balance_of_the_ode(case, x, tau):
    """LuGre off: ``d/dt (kinetic + belt energy) = tau omega_d - c_d omega_d^2 - c_l omega_l^2``.

    The belt energy is ``K_L D_alpha(delta)^2 / 2``. This closes only with the
    drive-side reaction ``-T/g_dl`` of eq. 4/15; the printed eq. 9 (``+T/g_dl``)
    would leave ``2 T omega_d / g_dl`` over.
    """
    plant = ReducedPlant(PLANT, case, OFF)
    theta_d, theta_l, w_d, w_l = x[:4]
    f = _f(plant, x, tau)
    T = plant.belt_torque(theta_d, theta_l)
    energy_rate = (case.J_d_star * w_d * f[2] + case.J_l * w_l * f[3]
                   + T * (f[0] / G_DL - f[1]))
    supplied = tau * w_d - PLANT.c_d * w_d**2 - PLANT.c_l * w_l**2
    scale = abs(tau * w_d) + PLANT.c_d * w_d**2 + PLANT.c_l * w_l**2 + abs(T) * (abs(w_d) / G_DL + abs(w_l))
    assert abs(energy_rate - supplied) <= 1e-12 * scale + 1e-300


def test_friction_reports_the_lugre_torques():
    case = BOX.paper_case()
    x = [0.0, 0.0, 0.3, -0.2, 4e-4, -1e-4]
    lin = ReducedPlant(PLANT, case, LINEAR)
    f_d, f_l = lin.friction(x)
    a_d, a_l = PLANT.linearization_gain_drive, PLANT.linearization_gain_load
    fd, fl = PLANT.lugre_drive, PLANT.lugre_load
    assert f_d == pytest.approx(fd.sigma0 * 4e-4 + fd.sigma1 * (0.3 - a_d * 4e-4), rel=1e-12)
    assert f_l == pytest.approx(fl.sigma0 * -1e-4 + fl.sigma1 * (-0.2 + a_l * 1e-4), rel=1e-12)
    assert ReducedPlant(PLANT, case, OFF).friction(x) == (0.0, 0.0)


@pytest.mark.parametrize("J_d_star, J_l, name", ((0.0, 6.5e-3, "J_d_star"), (4e-4, -1.0, "J_l"),
                                                 (float("nan"), 6.5e-3, "J_d_star")))
def test_design_model_refuses_non_positive_inertia(J_d_star, J_l, name):
    with pytest.raises(ParameterError) as info:
        design_model(PLANT, J_d_star, J_l)
    assert info.value.name == name
    with pytest.raises(ParameterError):
        belt_mode(PLANT, J_d_star, J_l)


# --- survivors of the complete mutation run of twin/reduced/model.py (docs/maintainers/mutation.md) ---------


def test_the_model_s_dictionary_is_its_inertias_and_matrices():
    """The ``model --json`` vertex: ``J_d``, ``J_l`` and the four matrices as nested lists, nothing else."""
    import json

    m = design_model(PLANT, 4.0e-4, 6.5e-3)
    d = m.to_dict()
    assert d == {"J_d": 4.0e-4, "J_l": 6.5e-3, "A": m.A.tolist(), "B1": m.B1.tolist(), "B2": m.B2.tolist(),
                 "C": m.C.tolist()}
    assert json.loads(json.dumps(d)) == d
    assert (m.J_d_star, m.J_l) == (4.0e-4, 6.5e-3)


def test_the_bristle_couples_into_the_acceleration_with_sigma0_less_sigma1_a():
    """eq. 22-23 substituted into the friction torque ``sigma0 z + sigma1 z'``: ``(sigma0 - sigma1 a) z + sigma1 omega``
    on each disc, so ``A[2, 4] = -(sigma0 - sigma1 a_d) / J_d*`` and ``A[3, 5] = -(sigma0 - sigma1 a_l) / J_l``."""
    J_d, J_l = 4.0e-4, 6.5e-3
    A = design_model(PLANT, J_d, J_l).A
    assert np.isfinite(A).all()
    for row, col, f, a, J in ((2, 4, PLANT.lugre_drive, PLANT.linearization_gain_drive, J_d),
                              (3, 5, PLANT.lugre_load, PLANT.linearization_gain_load, J_l)):
        assert A[row, col] == pytest.approx(-(f.sigma0 - f.sigma1 * a) / J, rel=1e-14)
