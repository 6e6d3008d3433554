"""Dead-zone backlash (eq. 11-14): ``D_alpha``, the disturbance ``d_alpha`` and the gap position."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from support.oracles import backlash_disturbance, dead_zone, backlash_angle
from twin.reduced.model import ReducedPlant
from twin.scenario import LuGreMode, ReducedOptions
from twin.scenario.parameters import InertiaBox, PlantParams

PLANT = PlantParams()
G_DL = PLANT.transmission.g_dl
angles = st.floats(-50.0, 50.0)
stretches = st.floats(-2.0, 2.0) | st.sampled_from((0.021, -0.021, 0.0, 0.021 + 1e-15))
gaps = st.floats(0.0, 0.5) | st.just(PLANT.backlash)


def _eq11(delta: float, alpha: float) -> float:
    """Eq. 11 written case by case (the boundary ``|delta| = alpha`` belongs to the band)."""
    if delta > alpha:
        return delta - alpha
    if delta < -alpha:
        return delta + alpha
    return 0.0


@given(theta_d=angles, theta_l=angles, alpha=gaps)
def test_dead_zone_is_delta_plus_disturbance(theta_d, theta_l, alpha):
    """Eq. 13: ``D_alpha = g_dl^-1 theta_d - theta_l + d_alpha``, exactly."""
    delta = theta_d / G_DL - theta_l
    D = float(dead_zone(delta, alpha))
    d = float(backlash_disturbance(delta, alpha))
    assert D == delta + d
    assert D == _eq11(delta, alpha)
    assert -alpha <= d <= alpha


@given(delta=stretches, alpha=gaps)
def test_dead_zone_is_zero_in_the_band_and_slope_one_outside(delta, alpha):
    D = float(dead_zone(delta, alpha))
    if abs(delta) <= alpha:
        assert D == 0.0
        assert float(backlash_disturbance(delta, alpha)) == -delta
    else:
        assert D == pytest.approx(delta - np.sign(delta) * alpha, rel=1e-15, abs=1e-300)
        assert np.sign(D) == np.sign(delta)


@given(delta=stretches, alpha=gaps)
def test_dead_zone_and_disturbance_are_odd(delta, alpha):
    assert float(dead_zone(-delta, alpha)) == -float(dead_zone(delta, alpha))
    assert float(backlash_disturbance(-delta, alpha)) == -float(backlash_disturbance(delta, alpha))


@given(a=stretches, b=stretches, alpha=gaps)
def test_dead_zone_is_continuous(a, b, alpha):
    """1-Lipschitz, hence continuous; ``d_alpha`` too (it is ``D_alpha - delta``)."""
    assert abs(float(dead_zone(a, alpha)) - float(dead_zone(b, alpha))) <= abs(a - b) * (1 + 1e-12)
    da, db = float(backlash_disturbance(a, alpha)), float(backlash_disturbance(b, alpha))
    assert abs(da - db) <= abs(a - b) * (1 + 1e-12)


@pytest.mark.parametrize("alpha", (PLANT.backlash, 1e-3, 0.3))
def test_no_jump_at_the_band_edges(alpha):
    for edge in (alpha, -alpha):
        for eps in (1e-6, 1e-9, 1e-12):
            assert abs(float(dead_zone(edge + eps, alpha))) <= eps * (1 + 1e-6)
            assert abs(float(dead_zone(edge - eps, alpha))) <= eps * (1 + 1e-6)


def test_without_backlash_the_belt_is_engaged():
    delta = np.linspace(-1, 1, 101)
    np.testing.assert_array_equal(dead_zone(delta, 0.0), delta)
    np.testing.assert_array_equal(backlash_disturbance(delta, 0.0), np.zeros_like(delta))


@given(delta=stretches, alpha=gaps)
def test_backlash_angle_is_minus_the_disturbance(delta, alpha):
    """``backlash_angle = -d_alpha`` lies in ``[-alpha, alpha]`` (docs/model.md)."""
    pos = float(backlash_angle(delta, alpha))
    assert pos == -float(backlash_disturbance(delta, alpha))
    assert -alpha <= pos <= alpha


@given(theta_d=angles, theta_l=angles)
def test_reduced_plant_transmits_K_L_times_the_dead_zone(theta_d, theta_l):
    """The ODE's belt torque is eq. 12, ``T = K_L D_alpha``, and its gap position is ``-d_alpha``."""
    plant = ReducedPlant(PLANT, InertiaBox().paper_case(), ReducedOptions(lugre=LuGreMode.OFF))
    delta = theta_d / G_DL - theta_l
    assert plant.belt_torque(theta_d, theta_l) == pytest.approx(
        PLANT.K_L * float(dead_zone(delta, PLANT.backlash)), rel=1e-12, abs=1e-12)
    assert plant.backlash_angle(theta_d, theta_l) == pytest.approx(
        float(backlash_angle(delta, PLANT.backlash)), rel=1e-12, abs=1e-15)
    engaged = ReducedPlant(PLANT, InertiaBox().paper_case(), ReducedOptions(dead_zone=False))
    assert engaged.belt_torque(theta_d, theta_l) == pytest.approx(PLANT.K_L * delta, rel=1e-12, abs=1e-12)
    assert engaged.backlash_angle(theta_d, theta_l) == 0.0
