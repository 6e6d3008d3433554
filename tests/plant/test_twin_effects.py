"""Every effect switch of the twin is live: switching it on changes the torque-pulse response."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
from scipy.linalg import expm

from twin.plant.builder import build_twin
from twin.plant.physics import twin_ids
from twin.scenario import Effects
from twin.scenario.parameters import InertiaBox, PlantParams

PLANT = PlantParams()
CASE = InertiaBox().paper_case()
H = 1e-4
NONE = Effects.none()


def on(base: Effects = NONE, **switches) -> Effects:
    return dataclasses.replace(base, **{k: True for k in switches})


def pulse_response(effects: Effects, *, torque: float = 0.2, pulse_ms: int = 50, physics_timestep: float = H) -> np.ndarray:
    """``[theta_d, theta_l]`` every ms over 2 s after ``torque`` for ``pulse_ms`` (from rest)."""
    m = build_twin(plant=PLANT, case=CASE, effects=effects, physics_timestep=physics_timestep, scene=False).model
    d = mujoco.MjData(m)
    ids = twin_ids(m)
    out = np.empty((2000, 2))
    for k in range(2000):
        d.ctrl[ids.ctrl_motor] = torque if k < pulse_ms else 0.0
        mujoco.mj_step(m, d, round(1e-3 / physics_timestep))
        out[k] = d.qpos[ids.qpos_drive], d.qpos[ids.qpos_load]
    assert sum(w.number for w in d.warning) == 0
    return out


STEPS, PULSE_MS = 2000, 50


def linear_pulse_response(M, D, K, drive: int, load: int, *, torque: float = 0.2) -> np.ndarray:
    """``M q'' + D q' + K q = e_drive tau``: ``[theta_d, theta_l]`` every ms, exact (matrix exponential)."""
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    aug = np.zeros((2 * n + 1, 2 * n + 1))
    aug[:n, n:2 * n] = np.eye(n)
    aug[n:2 * n, :n], aug[n:2 * n, n:2 * n] = -Minv @ K, -Minv @ D
    aug[n:2 * n, 2 * n] = Minv[:, drive]
    step = expm(aug * 1e-3)
    x = np.zeros(2 * n + 1)
    out = np.empty((STEPS, 2))
    for k in range(STEPS):
        x[2 * n] = torque if k < PULSE_MS else 0.0
        x = step @ x
        out[k] = x[drive], x[load]
    return out


def _belt(*coefs):
    row = np.array(coefs, dtype=float)
    return np.outer(row, row)


def _merged(c_belt: float):
    """Drive and load (idler lumped into J_d*), load belt on ``theta_d / g_dl - theta_l``."""
    g, p = 24 / 12 * 72 / 36, PLANT
    belt = _belt(1 / g, -1.0)
    return (np.diag([CASE.J_d_star, CASE.J_l]), np.diag([p.c_d, p.c_l]) + c_belt * belt, p.K_L * belt)


def _compliant():
    """Drive, idler hub (with its 36T pulley), load: drive belt and load belt as springs, no c_12."""
    p, g_di, g_il = PLANT, 24 / 12, 72 / 36
    J_p = p.J_idler_bottom + p.J_idler_backlash + p.J_idler_top
    drive_belt, load_belt = _belt(1 / g_di, -1.0, 0.0), _belt(0.0, 1 / g_il, -1.0)
    M = np.diag([CASE.J_d_star - J_p / g_di**2, J_p, CASE.J_l])
    D = np.diag([p.c_d, 0.0, p.c_l]) + p.c_drive_belt * drive_belt
    return M, D, p.K_drive_belt * drive_belt + p.K_L * load_belt


# An effect whose physics is linear changes the response by what the linear model with
# and without it predicts (matrices written here from the parameters, solved exactly).
# The twin's Euler step is first order: its error on the change must shrink about
# fourfold at a quarter of the step (at least threefold here), and stay below 20 % of
# the change at the scenario's step (measured: 0.6 % and 13.5 %; the stiff drive
# belt's mode at ~1600 rad/s is resolved by h w = 0.16).
LINEAR = [
    ("belt_damping", NONE, lambda: _merged(0.0), lambda: _merged(PLANT.c_belt), (0, 1)),
    ("drive_belt_compliance", on(idler_inertia=True), lambda: _merged(0.0), _compliant, (0, 2)),
]


@pytest.mark.parametrize("effect, base, before_model, after_model, dofs", LINEAR, ids=[e[0] for e in LINEAR])
def test_a_linear_effect_changes_the_response_as_the_linear_model_predicts(effect, base, before_model,
                                                                          after_model, dofs):
    assert not getattr(base, effect)
    ref_before = linear_pulse_response(*before_model(), 0, 1)[:, 1]
    ref_after = linear_pulse_response(*after_model(), *dofs)[:, 1]
    predicted = ref_after - ref_before
    size = np.abs(predicted).max()
    assert size > 5e-4

    def error(h):
        change = (pulse_response(on(base, **{effect: True}), physics_timestep=h)[:, 1]
                  - pulse_response(base, physics_timestep=h)[:, 1])
        return np.abs(change - predicted).max()

    coarse, fine = error(H), error(H / 4)
    assert coarse <= 0.2 * size and fine <= coarse / 3, (coarse, fine, size)


def test_the_saturation_clips_a_pulse_above_the_limit_to_the_limit():
    """The consistent twin is linear: a 0.8 N m pulse clipped at 0.5 N m is 5/8 of the unclipped one."""
    clipped = pulse_response(on(torque_saturation=True), torque=0.8)
    free = pulse_response(NONE, torque=0.8)
    np.testing.assert_allclose(clipped, free * (PLANT.torque_limit / 0.8), rtol=1e-9, atol=1e-12)
    assert np.array_equal(pulse_response(on(torque_saturation=True), torque=0.4), pulse_response(NONE, torque=0.4))


@pytest.mark.parametrize("base", [NONE, on(idler_inertia=True)], ids=["dead-zone", "slack-hinge"])
def test_with_backlash_the_load_waits_until_the_drive_crosses_the_gap(base):
    """From the middle of the gap the load is still until ``theta_d / g_dl`` reaches ``alpha``.

    Without backlash the engaged load moves in the first millisecond.
    """
    g = 24 / 12 * 72 / 36
    engaged = pulse_response(base)
    gap = pulse_response(on(base, physical_backlash=True))
    inside = gap[:, 0] / g < PLANT.backlash * 0.999
    assert inside[0] and not inside.all()  # the drive crossed the gap during the run
    first = np.argmin(inside)
    assert np.all(gap[:first, 1] == 0.0)  # the load has not moved at all
    assert abs(engaged[0, 1]) > 0.0 and abs(engaged[first - 1, 1]) > 1e-6


def test_lugre_holds_a_torque_below_the_coulomb_friction():
    """0.005 N m held for 2 s, below the drive's F_c = 0.01 N m: with LuGre the discs only preslide.

    The bristle bound ``|z| <= F_s / sigma0`` limits each disc's motion (1.5e-3 rad at
    the drive; the belt can pass at most g_dl * 0.005 = 0.02 N m to the load, below
    its F_c = 0.05 N m). Without friction the same torque turns the load by ~0.3 rad.
    """
    tau, g = 0.005, 24 / 12 * 72 / 36
    held = pulse_response(on(lugre=True), torque=tau, pulse_ms=STEPS)
    free = pulse_response(NONE, torque=tau, pulse_ms=STEPS)
    fd, fl = PLANT.lugre_drive, PLANT.lugre_load
    assert np.abs(held[:, 0]).max() <= fd.static / fd.sigma0 + g * fl.static / fl.sigma0
    assert np.abs(held[:, 1]).max() <= fl.static / fl.sigma0
    assert free[-1, 1] > 0.1


def test_the_idler_inertia_across_the_slack_changes_the_response():
    """Dead zone (massless idler) -> slack hinge with the 36T pulley's inertia on the load side.

    The change must exceed the integrator's error on a pulse (~1e-4 rad, see
    ``tests/plant/test_twin_reduced.py``) tenfold.
    """
    base = on(physical_backlash=True)
    change = pulse_response(on(base, idler_inertia=True))[:, 1] - pulse_response(base)[:, 1]
    assert np.abs(change).max() > 1e-3


def test_a_rigidly_geared_idler_without_slack_is_the_lumped_one():
    """idler_inertia alone cannot change anything: rigidly geared, J_p/g_di^2 rides on the drive."""
    assert np.array_equal(pulse_response(NONE), pulse_response(on(idler_inertia=True)))
