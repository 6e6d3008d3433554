"""The slow triangle sweep of the drive disc that the lost-motion tests share.

The drive follows 0 -> +amplitude -> -amplitude -> +amplitude at ``speed`` rad/s under a
stiff PD law, slowly enough that the load is quasi-static and the lost motion between
drive and load is the backlash gap.
"""

from __future__ import annotations


def triangle_sweep_torque(t: float, *, speed: float, amplitude: float, t1: float, t2: float,
                          angle: float, velocity: float) -> float:
    """Motor torque (N m) that makes the drive follow the triangle at time ``t``.

    ``t1`` ends the rise, ``t2`` the fall; ``angle`` and ``velocity`` are the drive's.
    """
    ref, rate = ((speed * t, speed) if t < t1 else
                 (amplitude - speed * (t - t1), -speed) if t < t2 else
                 (-amplitude + speed * (t - t2), speed))
    return 2.0 * (ref - angle) + 0.05 * (rate - velocity)
