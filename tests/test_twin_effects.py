"""Every effect switch of the twin is live: switching it on changes the torque-pulse response."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from twin.builder import build_twin
from twin.parameters import InertiaBox, PlantParams
from twin.physics import twin_ids
from twin.scenario import Effects

PLANT = PlantParams()
CASE = InertiaBox().paper_case()
H = 1e-4
NONE = Effects.none()


def on(base: Effects = NONE, **switches) -> Effects:
    return dataclasses.replace(base, **{k: True for k in switches})


def pulse_response(effects: Effects, *, torque: float = 0.2) -> np.ndarray:
    """``[theta_d, theta_l]`` every ms over 2 s after ``torque`` for 50 ms (from rest)."""
    m = build_twin(plant=PLANT, case=CASE, effects=effects, timestep=H, scene=False).model
    d = mujoco.MjData(m)
    ids = twin_ids(m)
    out = np.empty((2000, 2))
    for k in range(2000):
        d.ctrl[ids.ctrl_motor] = torque if k < 50 else 0.0
        mujoco.mj_step(m, d, 10)
        out[k] = d.qpos[ids.qpos_drive], d.qpos[ids.qpos_load]
    assert sum(w.number for w in d.warning) == 0
    return out


# (effect, base it is switched on from, pulse torque N m, least change of theta_l in rad).
# The bases differ where an effect needs another to exist: the idler's own inertia
# matters only across the slack or the drive belt, and the drive belt needs the idler.
# The stated changes are about half of those measured (7.6e-3, 0.118, 0.037, 0.036,
# 0.0154, 1.05e-3, 0.53 rad); the discretization error of a pulse is ~1e-4 rad.
LIVE = [
    ("belt_damping", NONE, 0.2, 3e-3),
    ("lugre", NONE, 0.2, 0.05),
    ("physical_backlash", NONE, 0.2, 0.015),  # as the reduced model's dead zone (massless idler)
    ("physical_backlash", on(idler_inertia=True), 0.2, 0.015),  # as the slack hinge
    ("idler_inertia", on(physical_backlash=True), 0.2, 7e-3),  # dead zone -> slack hinge with the 36T
    ("drive_belt_compliance", on(idler_inertia=True), 0.2, 5e-4),
    ("torque_saturation", NONE, 0.8, 0.2),  # a pulse above the 0.5 N m limit
]


@pytest.mark.parametrize("effect, base, torque, least", LIVE,
                         ids=[f"{e}-{i}" for i, (e, *_) in enumerate(LIVE)])
def test_switching_an_effect_on_changes_the_pulse_response(effect, base, torque, least):
    assert not getattr(base, effect)
    before = pulse_response(base, torque=torque)
    after = pulse_response(dataclasses.replace(base, **{effect: True}), torque=torque)
    assert np.abs(after[:, 1] - before[:, 1]).max() > least


def test_a_rigidly_geared_idler_without_slack_is_the_lumped_one():
    """idler_inertia alone cannot change anything: rigidly geared, J_p/g_di^2 rides on the drive."""
    assert np.array_equal(pulse_response(NONE), pulse_response(on(idler_inertia=True)))
