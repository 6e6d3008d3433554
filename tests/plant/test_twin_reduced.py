"""The twin with every extra effect off is the reduced linear model (friction off)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from support.oracles import implicitfast_step_matrices
from twin.plant.builder import build_twin
from twin.plant.physics import twin_ids
from twin.reduced.model import ReducedPlant, belt_mode, design_model
from twin.scenario import Effects, LuGreMode, ReducedOptions
from twin.scenario.parameters import InertiaBox, PlantParams

PLANT = PlantParams()
BOX = InertiaBox()
H = 1e-4
CASES = BOX.cases()


def consistent_twin(case):
    return build_twin(plant=PLANT, case=case, effects=Effects.none(), physics_timestep=H, scene=False).model


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_transition_matrices_are_the_reduced_model(case):
    """mjd_transitionFD equals one implicitfast step of the design model, entry by entry.

    The reference is computed from ``design_model`` alone (no MuJoCo): each entry of
    ``A_d`` and ``B_d`` within 1e-7 absolute (the finite-difference step is 1e-6 on a
    linear model). The damping entries ``-c_d/J_d`` and ``-c_l/J_l`` move ``A_d`` by
    ``h c / J`` = 1e-3 and 7.7e-4: ten thousand times the tolerance.
    """
    m = consistent_twin(case)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    nx = 2 * m.nv + m.na
    A_d, B_d = np.zeros((nx, nx)), np.zeros((nx, m.nu))
    mujoco.mjd_transitionFD(m, d, 1e-6, True, A_d, B_d, None, None)
    ids = twin_ids(m)
    # twin state [qpos, qvel] in the design order [theta_d, theta_l, omega_d, omega_l]
    order = [ids.qvel_drive, ids.qvel_load, m.nv + ids.qvel_drive, m.nv + ids.qvel_load]
    assert nx == 4
    A_d, B_d = A_d[np.ix_(order, order)], B_d[order][:, [ids.ctrl_motor]]
    ref = design_model(PLANT, case.J_d_star, case.J_l, friction_states=False)
    A_ref, B_ref = implicitfast_step_matrices(np.asarray(ref.A), np.asarray(ref.B2), H)
    np.testing.assert_allclose(A_d, A_ref, rtol=0, atol=1e-7)
    np.testing.assert_allclose(B_d, B_ref, rtol=1e-6, atol=0)
    # the damping entries are resolved: a twin without c_d would be off by h c_d / J_d
    assert abs(A_d[2, 2] - A_ref[2, 2]) < 1e-4 * H * PLANT.c_d / case.J_d_star

    # the belt mode: the twin's discrete pole pair mapped back to continuous time
    s = np.log(np.linalg.eigvals(A_d).astype(complex)) / H
    pair = s[np.argmax(np.abs(s.imag))]
    ev = ref.poles()
    ref_pair = ev[np.argmax(np.abs(ev.imag))]
    wn, _ = belt_mode(PLANT, case.J_d_star, case.J_l)
    assert abs(abs(pair.imag) - abs(ref_pair.imag)) <= 0.005 * abs(ref_pair.imag)
    assert abs(abs(pair) - wn) <= 0.005 * wn


TAU, PULSE, SPAN = 0.2, 0.05, 2.0  # N m for 50 ms, then free for the rest of 2 s


@pytest.mark.parametrize("case", [BOX.paper_case(), BOX.vertices()[3]], ids=lambda c: c.name)
def test_torque_pulse_response_matches_the_reduced_ode(case):
    """Both angles within 1e-3 rad of the reduced ODE (dead zone, LuGre off) over 2 s."""
    m = consistent_twin(case)
    d = mujoco.MjData(m)
    ids = twin_ids(m)
    per_ms = round(1e-3 / H)
    times, angles = [], []
    for k in range(round(SPAN / 1e-3)):
        d.ctrl[ids.ctrl_motor] = TAU if k < round(PULSE / 1e-3) else 0.0
        mujoco.mj_step(m, d, per_ms)
        times.append(d.time)
        angles.append((d.qpos[ids.qpos_drive], d.qpos[ids.qpos_load]))
    times, angles = np.array(times), np.array(angles)

    plant = ReducedPlant(PLANT, case, ReducedOptions(dead_zone=False, lugre=LuGreMode.OFF))
    tight = dict(method="DOP853", rtol=1e-11, atol=1e-13)
    on = solve_ivp(lambda t, x: plant.derivatives(x, TAU), (0.0, PULSE), np.zeros(6),
                   dense_output=True, **tight)
    off = solve_ivp(lambda t, x: plant.derivatives(x, 0.0), (PULSE, SPAN + 1e-9), on.y[:, -1],
                    dense_output=True, **tight)
    during = times < PULSE - 1e-12
    ref = np.concatenate([on.sol(times[during]), off.sol(times[~during])], axis=1)
    err = np.abs(angles - ref[:2].T).max(axis=0)
    assert err[0] <= 1e-3 and err[1] <= 1e-3, err
    assert abs(angles[-1, 1]) > 0.3  # the pulse moved the load (no trivial match)
