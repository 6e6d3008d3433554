"""Test oracles: the paper's backlash (eq. 11-14) and LuGre (eq. 17-23) written out with numpy.

These are the expected values other tests compare the program with. They are
written from the paper, independently of the production code (the reduced
model, the reduced simulator, MuJoCo's native LuGre and dead-zone tendon), and
are not imported by the program: a bug in the program cannot reach them.

Backlash, in load-side coordinates: ``delta = theta_d / g_dl - theta_l`` is the
belt's stretch seen at the load; the belt transmits ``T = K_L D_alpha(delta)``,
slack inside ``|delta| < alpha``. ``D_alpha = delta + d_alpha`` (eq. 13) defines
the disturbance ``d_alpha`` of eq. 14; the position inside the backlash, logged as
``backlash_angle``, is ``-d_alpha`` in ``[-alpha, alpha]``.

LuGre, rotational form on one disc, speed ``v`` in rad/s at that disc::

    g(v)  = F_c + (F_s - F_c) exp(-|v / v_s|^n)          (eq. 19, exponent n)
    z'    = v - sigma0 |v| z / g(v)                       (eq. 18)
    F     = sigma0 z + sigma1 z' + sigma2 v               (eq. 17; sigma2 = the disc's viscous c)

and its linearization (eq. 21-23) ``z' = v - a z`` with ``a = sigma0 |v_avg| / F_c``.

References
----------
C. Canudas de Wit, H. Olsson, K. J. Astrom, P. Lischinsky, "A new model for
control of systems with friction", IEEE TAC 40(3), 1995.
"""

from __future__ import annotations

import numpy as np


def dead_zone(delta, alpha: float):
    """``D_alpha(delta)`` of eq. 11: zero inside the band, slope one outside."""
    delta = np.asarray(delta, dtype=float)
    return np.sign(delta) * np.maximum(np.abs(delta) - alpha, 0.0)


def backlash_disturbance(delta, alpha: float):
    """``d_alpha(delta)`` of eq. 14, so that ``D_alpha = delta + d_alpha`` (eq. 13)."""
    delta = np.asarray(delta, dtype=float)
    return -np.clip(delta, -alpha, alpha)


def backlash_angle(delta, alpha: float):
    """Position inside the backlash, ``-d_alpha`` (rad, load side), in ``[-alpha, alpha]``."""
    return np.clip(np.asarray(delta, dtype=float), -alpha, alpha)


def stribeck(f, v):
    """``g(v)``: the Stribeck curve (N m), eq. 19 with exponent ``f.stribeck_exponent``."""
    v = np.asarray(v, dtype=float)
    return f.coulomb + (f.static - f.coulomb) * np.exp(
        -np.abs(v / f.stribeck_velocity) ** f.stribeck_exponent
    )


def bristle_rate(f, z, v):
    """``z'`` of eq. 18 (rad/s)."""
    return v - f.sigma0 * np.abs(v) * z / stribeck(f, v)


def friction_torque(f, z, v, *, viscous: float = 0.0):
    """Friction torque ``sigma0 z + sigma1 z' + viscous v`` (N m), eq. 17."""
    return f.sigma0 * z + f.sigma1 * bristle_rate(f, z, v) + viscous * v


def steady_state_friction(f, v, *, viscous: float = 0.0):
    """Friction after settling at constant speed ``v``: ``g(v) sgn(v) + viscous v``."""
    v = np.asarray(v, dtype=float)
    return stribeck(f, v) * np.sign(v) + viscous * v


def linearization_gain(f, mean_speed: float) -> float:
    """``a = sigma0 |v_avg| / F_c`` (1/s): the pole of the linear bristle lag, eq. 22-23."""
    return f.sigma0 * abs(mean_speed) / f.coulomb


def linear_bristle_rate(f, z, v, mean_speed: float):
    """``z' = v - a z`` of eq. 22."""
    return v - linearization_gain(f, mean_speed) * z


def linear_friction_torque(f, z, v, mean_speed: float):
    """Linearized friction ``sigma0 z + sigma1 (v - a z)`` (N m), eq. 20 with eq. 22."""
    return f.sigma0 * z + f.sigma1 * linear_bristle_rate(f, z, v, mean_speed)


def implicitfast_step_matrices(A, B, h):
    """One ``implicitfast`` Euler step of ``q'' = A[2:, :2] q + A[2:, 2:] q' + B u``, exactly.

    MuJoCo's documented scheme for velocity-dependent forces: ``v+ = v + h (M + h D)^-1 f``,
    ``q+ = q + h v+``; written here with ``M^-1 K = -A[2:, :2]``, ``M^-1 D = -A[2:, 2:]``.
    """
    n = A.shape[0] // 2
    Kn, Dn, Bn = -A[n:, :n], -A[n:, n:], B[n:]
    W = np.linalg.inv(np.eye(n) + h * Dn)  # (M + h D)^-1 M
    dv_dq, dv_dv, dv_du = -h * W @ Kn, np.eye(n) - h * W @ Dn, h * W @ Bn
    top = np.hstack([np.eye(n) + h * dv_dq, h * dv_dv])
    A_d = np.vstack([top, np.hstack([dv_dq, dv_dv])])
    return A_d, np.vstack([h * dv_du, dv_du])
