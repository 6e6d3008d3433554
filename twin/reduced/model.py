"""The paper's reduced model (sections 2-3, corrected; see docs/model.md).

Two inertias, ``J_d*`` (drive disc with the idler reflected) and ``J_l``
(load disc), coupled by the belt ``K_L`` acting on ``theta_d / g_dl - theta_l``
through the dead zone of eq. 11, viscous friction ``c_d``, ``c_l`` and LuGre
friction on both discs. Two forms:

- :func:`design_model`: the linear state-space model of eq. 24 in the state
  order ``[theta_d, theta_l, omega_d, omega_l, z_d, z_l]``, the backlash as the
  disturbance ``d_alpha`` and the friction linearized (eq. 22-23) and *coupled
  into the accelerations* (the printed A omits it);
- :class:`ReducedPlant`: the nonlinear ODE for simulation (dead zone and
  nonlinear LuGre, each switchable by :class:`~twin.scenario.ReducedOptions`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from twin.errors import require_positive
from twin.scenario import LuGreMode, ReducedOptions
from twin.scenario.parameters import InertiaCase, PlantParams

STATE_NAMES = ("theta_d", "theta_l", "omega_d", "omega_l", "z_d", "z_l")
RIGID_STATE_NAMES = STATE_NAMES[:4]


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class LinearModel:
    """``x' = A x + B1 d_alpha + B2 tau``, ``y = C x = theta_l`` at one inertia case."""

    state_names: tuple[str, ...]
    J_d_star: float
    J_l: float
    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C: np.ndarray

    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A``, sorted by real part then imaginary part."""
        ev = np.linalg.eigvals(self.A)
        return ev[np.lexsort((ev.imag, ev.real))]

    def to_dict(self) -> dict:
        """``J_d``, ``J_l`` and the matrices as nested lists (the ``model --json`` vertex)."""
        return {
            "J_d": self.J_d_star, "J_l": self.J_l,
            "A": self.A.tolist(), "B1": self.B1.tolist(),
            "B2": self.B2.tolist(), "C": self.C.tolist(),
        }


def design_model(plant: PlantParams, J_d_star: float, J_l: float, *,
                 friction_states: bool = True) -> LinearModel:
    """The linear design model at inertias ``(J_d_star, J_l)``.

    Parameters
    ----------
    plant
        The plant parameters (stiffness, damping, LuGre, linearization speeds).
    J_d_star, J_l
        Drive-side (idler reflected) and load inertias, kg m^2.
    friction_states
        With ``True`` the state is ``[theta_d, theta_l, omega_d, omega_l, z_d, z_l]``
        and the linearized LuGre torque ``(sigma0 - sigma1 a) z + sigma1 omega``
        acts on each disc; with ``False`` the friction is left out and the state
        is the first four.

    Returns
    -------
    LinearModel
        ``A`` (6x6 or 4x4), ``B1``, ``B2`` (columns), ``C`` (row picking theta_l).
    """
    require_positive("J_d_star", J_d_star)
    require_positive("J_l", J_l)
    g = plant.transmission.g_dl
    K = plant.K_L
    n = 6 if friction_states else 4
    A = np.zeros((n, n))
    A[0, 2] = A[1, 3] = 1.0
    A[2, 0], A[2, 1], A[2, 2] = -K / (g * g * J_d_star), K / (g * J_d_star), -plant.c_d / J_d_star
    A[3, 0], A[3, 1], A[3, 3] = K / (g * J_l), -K / J_l, -plant.c_l / J_l
    if friction_states:
        for row, col, f, speed, J in ((2, 4, plant.lugre_drive, plant.mean_speed_drive, J_d_star),
                                      (3, 5, plant.lugre_load, plant.mean_speed_load, J_l)):
            a = f.linearization_gain(speed)
            A[row, row] -= f.sigma1 / J  # sigma1 * omega
            A[row, col] = -(f.sigma0 - f.sigma1 * a) / J  # (sigma0 - sigma1 a) z
            A[col, row] = 1.0  # z' = omega - a z
            A[col, col] = -a
    B1 = np.zeros((n, 1))
    B1[2, 0], B1[3, 0] = -K / (g * J_d_star), K / J_l
    B2 = np.zeros((n, 1))
    B2[2, 0] = 1.0 / J_d_star
    C = np.zeros((1, n))
    C[0, 1] = 1.0
    names = STATE_NAMES if friction_states else RIGID_STATE_NAMES
    return LinearModel(names, float(J_d_star), float(J_l),
                       _frozen(A), _frozen(B1), _frozen(B2), _frozen(C))


def belt_mode(plant: PlantParams, J_d_star: float, J_l: float) -> tuple[float, float]:
    """Natural frequency (rad/s) and damping ratio of the two-mass belt mode.

    ``omega_n^2 = K_L (1/J_l + 1/(g_dl^2 J_d*))``; the damping ratio is that of
    the complex pair of the friction-free design model (viscous ``c_d``, ``c_l`` only).
    """
    ev = design_model(plant, J_d_star, J_l, friction_states=False).poles()
    g = plant.transmission.g_dl
    wn = math.sqrt(plant.K_L * (1.0 / J_l + 1.0 / (g * g * J_d_star)))
    pair = ev[np.argmax(np.abs(ev.imag))]
    return wn, float(-pair.real / abs(pair))


class ReducedPlant:
    """The reduced model's nonlinear ODE at one inertia case.

    State ``[theta_d, theta_l, omega_d, omega_l, z_d, z_l]``; input the motor
    torque ``tau`` at the drive disc (N m). The belt torque is
    ``K_L D_alpha(theta_d/g_dl - theta_l)`` with the dead zone of eq. 11 (or
    without it, ``options.dead_zone = False``); the bristle states follow eq. 18
    (``options.lugre = nonlinear``), eq. 22 (``linear``) or stay at zero (``off``).
    Written with scalar ``math`` for speed: it is called at every integration step.
    """

    def __init__(self, plant: PlantParams, case: InertiaCase, options: ReducedOptions):
        self.plant, self.case, self.options = plant, case, options
        self._g = plant.transmission.g_dl
        self._backlash = plant.backlash if options.dead_zone else 0.0
        self._a_d = plant.linearization_gain_drive
        self._a_l = plant.linearization_gain_load

    def belt_torque(self, theta_d: float, theta_l: float) -> float:
        """``K_L D_alpha(delta)``: torque the load belt transmits, at the load (N m)."""
        delta = theta_d / self._g - theta_l
        backlash = self._backlash
        if delta > backlash:
            return self.plant.K_L * (delta - backlash)
        if delta < -backlash:
            return self.plant.K_L * (delta + backlash)
        return 0.0

    def backlash_angle(self, theta_d: float, theta_l: float) -> float:
        """``-d_alpha``: position inside the backlash, load side (rad), in ``[-backlash, backlash]``."""
        delta = theta_d / self._g - theta_l
        return min(max(delta, -self._backlash), self._backlash)

    def _bristle(self, f, z: float, v: float, a_lin: float) -> tuple[float, float]:
        """``(z', friction torque)`` of one disc's LuGre, without the viscous part."""
        mode = self.options.lugre
        if mode is LuGreMode.OFF:
            return 0.0, 0.0
        if mode is LuGreMode.LINEAR:
            zdot = v - a_lin * z
        else:
            g = f.coulomb + (f.static - f.coulomb) * math.exp(
                -abs(v / f.stribeck_velocity) ** f.stribeck_exponent)
            zdot = v - f.sigma0 * abs(v) * z / g
        return zdot, f.sigma0 * z + f.sigma1 * zdot

    def friction(self, x) -> tuple[float, float]:
        """LuGre friction torques ``(F_d, F_l)`` (N m) at state ``x``, viscous part excluded."""
        p = self.plant
        _, f_d = self._bristle(p.lugre_drive, x[4], x[2], self._a_d)
        _, f_l = self._bristle(p.lugre_load, x[5], x[3], self._a_l)
        return f_d, f_l

    def derivatives(self, x, tau: float) -> list[float]:
        """``x'`` at state ``x`` under motor torque ``tau`` (corrected eq. 9-10 and 18)."""
        p, J_d, J_l = self.plant, self.case.J_d_star, self.case.J_l
        theta_d, theta_l, omega_d, omega_l, z_d, z_l = x
        T = self.belt_torque(theta_d, theta_l)
        zd_dot, F_d = self._bristle(p.lugre_drive, z_d, omega_d, self._a_d)
        zl_dot, F_l = self._bristle(p.lugre_load, z_l, omega_l, self._a_l)
        return [
            omega_d,
            omega_l,
            (tau - p.c_d * omega_d - F_d - T / self._g) / J_d,
            (T - p.c_l * omega_l - F_l) / J_l,
            zd_dot,
            zl_dot,
        ]
