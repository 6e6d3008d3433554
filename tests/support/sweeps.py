"""The slow triangle sweep of the drive disc that the lost-motion tests share.

The drive follows 0 -> +amplitude -> -amplitude -> +amplitude at ``speed`` rad/s under a
stiff PD law, slowly enough that the load is quasi-static and the lost motion between
drive and load is the backlash.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np


def triangle_sweep_torque(t: float, *, speed: float, amplitude: float, t1: float, t2: float,
                          angle: float, velocity: float) -> float:
    """Motor torque (N m) that makes the drive follow the triangle at time ``t``.

    ``t1`` ends the rise, ``t2`` the fall; ``angle`` and ``velocity`` are the drive's.
    """
    ref, rate = ((speed * t, speed) if t < t1 else
                 (amplitude - speed * (t - t1), -speed) if t < t2 else
                 (-amplitude + speed * (t - t2), speed))
    return 2.0 * (ref - angle) + 0.05 * (rate - velocity)


def run_triangle_sweep(physics, *, speed: float, amplitude: float, ratio: float, physics_step: float,
                       control_period: float = 1e-3, on_step: Callable[[], None] | None = None) -> float:
    """Run the triangle on ``physics`` (a ``TwinPhysics``); the lost motion at the load (rad).

    The law acts every ``control_period`` (``physics_step`` substeps); ``ratio``
    turns the drive angle into the load's (``g_dl``); ``on_step`` is called after
    every control period. The lost motion is ``theta_l`` on the falling branch
    minus on the rising one, both where ``theta_d = 0``, away (0.5 s) from the
    turning points. Raises ``AssertionError`` on a MuJoCo warning.
    """
    m, d, ids = physics.mj_model, physics.mj_data, physics.ids
    t1, t2 = amplitude / speed, 3 * amplitude / speed
    n = round(5 * amplitude / speed / control_period)
    x, y = np.empty(n), np.empty(n)
    for k in range(n):
        d.ctrl[ids.ctrl_motor] = triangle_sweep_torque(k * control_period, speed=speed, amplitude=amplitude,
                                                       t1=t1, t2=t2, angle=d.qpos[ids.qpos_drive],
                                                       velocity=d.qvel[ids.qvel_drive])
        mujoco.mj_step(m, d, round(control_period / physics_step))
        x[k], y[k] = d.qpos[ids.qpos_drive] / ratio, d.qpos[ids.qpos_load]
        if on_step is not None:
            on_step()
    assert physics.warnings() == 0
    time = np.arange(n) * control_period

    def at_zero(mask):  # theta_l on one branch where theta_d = 0
        order = np.argsort(x[mask])
        return np.interp(0.0, x[mask][order], y[mask][order])

    back = (time > t1 + 0.5) & (time < t2 - 0.5)  # away from the turning points
    forth = time > t2 + 0.5
    return float(at_zero(back) - at_zero(forth))
