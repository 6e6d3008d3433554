"""Fixed-step integration of the reduced model's nonlinear ODE, for closed-loop runs.

:class:`ReducedSimulator` steps :class:`~twin.reduced.model.ReducedPlant` at a
fixed physics timestep ``h`` under a torque held constant between control
samples (zero-order hold): ``advance(tau, nsteps)``.

Method
------
The ODE is stiff only through the LuGre bristle states: at frozen speed ``v``
``z' = v - k(v) z`` with ``k(v) = sigma0 |v| / g(v)`` (eq. 18), which reaches
``10 * 20 / 0.01 = 2e4`` 1/s on the drive disc at 20 rad/s; explicit RK4 at
``h = 1e-4`` (``h k = 2``) would sit at the edge of its stability interval.
The vector field splits exactly into a bristle part (only ``z'``) and a
mechanical part (only ``theta'``, ``omega'``, with ``z`` frozen), and each step
is the Strang composition

    bristle(h/2) . mechanics(h) . bristle(h/2)

- *bristle*: with ``omega`` frozen the bristle equation is linear in ``z`` and
  is solved exactly, ``z <- z e^{-k h/2} + v (1 - e^{-k h/2}) / k``. This is
  unconditionally stable and, as a convex combination of ``z`` and the
  steady state ``g(v) sgn(v) / sigma0``, keeps ``|z| <= F_s / sigma0``.
  The paper's linear lag (eq. 22) is the same update with ``k = a``.
- *mechanics*: classical RK4 on ``(theta_d, theta_l, omega_d, omega_l)`` with
  the friction torque ``sigma0 z + sigma1 (omega - k(omega) z)`` at frozen
  ``z``. The belt dead zone is a Lipschitz, piecewise-linear map; it is
  evaluated as is, without event location (the local error of a step that
  crosses a kink is one order lower; ``tests/reduced/test_reduced_sim.py`` measures
  the resulting global error against a tight-tolerance reference).

With the dead zone and LuGre off the bristle part is void and the scheme is
RK4 on the linear model (global error ``~ T w (h w)^4 / 120`` on the belt mode
``w``); with them on it is second order (Strang).

Accuracy at ``h = 1e-4``, nominal case (``tests/reduced/test_reduced_sim.py``):
linear (dead zone, LuGre off) against the matrix exponential, 1 s of
constant torque: 6e-13 rad. Full nonlinear model, 0.5 s of held torques
``+-0.2`` N m with reversals through the backlash and through ``v = 0``, against
Radau at ``rtol = 1e-10``: 3.6e-7 rad (``theta_d``), 8.7e-8 rad
(``theta_l``), 1.9e-6 rad/s (``omega_d``); the dead zone alone (LuGre off)
costs 1.0e-7 rad and 3e-6 rad/s. One encoder count is 3.9e-4 rad.

The inner loop is written with scalar ``math`` and local variables: pure
Python, no per-step allocation.
"""

from __future__ import annotations

import math

import numpy as np

from twin.errors import ParameterError, require_positive
from twin.reduced.model import ReducedPlant, design_model
from twin.scenario import LuGreMode, ReducedOptions
from twin.scenario.parameters import InertiaCase, PlantParams

#: Largest accepted ``h * w_max``, with ``w_max`` the fastest mechanical
#: rate (belt mode, bristle spring ``sqrt(sigma0 / J)``, damping ``c / J``).
#: 0.2 is about 30 steps per period of the fastest oscillation.
MAX_STEP_RATE = 0.2


def mechanical_rate(plant: PlantParams, case: InertiaCase, options: ReducedOptions) -> float:
    """Fastest rate (1/s) the fixed step must resolve, bristle relaxation excluded.

    The larger of the spectral radius of the friction-free mechanical model
    (viscous damping plus ``sigma1``) and the bristle-spring frequencies
    ``sqrt(sigma0 / J)`` of each disc (when LuGre is on). The bristle
    relaxation ``k(v)`` is integrated exactly and does not count.
    """
    A = np.array(design_model(plant, case.J_d_star, case.J_l, friction_states=False).A)
    rates = []
    if options.lugre is not LuGreMode.OFF:
        A[2, 2] -= plant.lugre_drive.sigma1 / case.J_d_star
        A[3, 3] -= plant.lugre_load.sigma1 / case.J_l
        rates += [math.sqrt(plant.lugre_drive.sigma0 / case.J_d_star),
                  math.sqrt(plant.lugre_load.sigma0 / case.J_l)]
    rates.append(float(np.max(np.abs(np.linalg.eigvals(A)))))
    return max(rates)


class ReducedSimulator:
    """The reduced model stepped at a fixed ``physics_timestep`` under a held torque.

    Parameters
    ----------
    plant, case, options
        As for :class:`~twin.reduced.model.ReducedPlant`: parameters, inertia
        case and which nonlinearities (dead zone, LuGre mode) are on.
    physics_timestep
        Physics step ``h`` in s (the scenario's ``physics_timestep``).

    Raises
    ------
    ParameterError
        ``physics_timestep`` not a finite number > 0, or too coarse:
        ``h * mechanical_rate(...) > MAX_STEP_RATE``.

    Notes
    -----
    State ``[theta_d, theta_l, omega_d, omega_l, z_d, z_l]`` (rad, rad, rad/s,
    rad/s, rad, rad), starting at rest at zero. ``time`` counts steps times
    ``h`` (no accumulated rounding). Signals are evaluated at the current
    state through the same :class:`ReducedPlant` the ODE is defined by.
    """

    def __init__(self, plant: PlantParams, case: InertiaCase, options: ReducedOptions, *,
                 physics_timestep: float):
        require_positive("physics_timestep", physics_timestep)
        rate = mechanical_rate(plant, case, options)
        if physics_timestep * rate > MAX_STEP_RATE:
            raise ParameterError(
                "physics_timestep", physics_timestep,
                f"<= {MAX_STEP_RATE / rate:.3g} s for the reduced model at case {case.name} "
                f"(fastest mechanical rate {rate:.4g} 1/s)")
        self.plant, self.case, self.options = plant, case, options
        self.model = ReducedPlant(plant, case, options)
        self.physics_timestep = float(physics_timestep)
        self._x = [0.0] * 6
        self._steps = 0

    # --- state ----------------------------------------------------------------
    def reset(self, x0=None) -> None:
        """Back to ``time = 0`` at state ``x0`` (six finite numbers; default: rest at zero)."""
        if x0 is None:
            x = [0.0] * 6
        else:
            try:
                x = [float(v) for v in x0]
            except (TypeError, ValueError):
                raise ParameterError("x0", x0, "six finite numbers") from None
            if len(x) != 6 or not all(math.isfinite(v) for v in x):
                raise ParameterError("x0", x0, "six finite numbers")
        self._x = x
        self._steps = 0

    @property
    def state(self) -> list[float]:
        """A copy of the state ``[theta_d, theta_l, omega_d, omega_l, z_d, z_l]``."""
        return list(self._x)

    @property
    def time(self) -> float:
        """Simulated time since :meth:`reset`, s."""
        return self._steps * self.physics_timestep

    @property
    def steps(self) -> int:
        """Physics steps taken since :meth:`reset`."""
        return self._steps

    @property
    def finite(self) -> bool:
        """Whether every state component is finite (``False`` after a divergence)."""
        return all(math.isfinite(v) for v in self._x)

    # --- signals (run-folder columns) ------------------------------------------
    @property
    def theta_d(self) -> float:
        """Drive disc angle, rad."""
        return self._x[0]

    @property
    def theta_l(self) -> float:
        """Load disc angle, rad."""
        return self._x[1]

    @property
    def omega_d(self) -> float:
        """Drive disc speed, rad/s."""
        return self._x[2]

    @property
    def omega_l(self) -> float:
        """Load disc speed, rad/s."""
        return self._x[3]

    @property
    def backlash_angle(self) -> float:
        """Position inside the backlash ``-d_alpha``, load side rad, in ``[-backlash, backlash]``."""
        return self.model.backlash_angle(self._x[0], self._x[1])

    @property
    def friction_d(self) -> float:
        """LuGre friction torque at the drive disc, N m (viscous part excluded)."""
        return self.model.friction(self._x)[0]

    @property
    def friction_l(self) -> float:
        """LuGre friction torque at the load disc, N m (viscous part excluded)."""
        return self.model.friction(self._x)[1]

    # --- stepping ---------------------------------------------------------------
    def advance(self, tau: float, nsteps: int) -> None:
        """Take ``nsteps`` physics steps at constant motor torque ``tau`` (N m).

        Raises
        ------
        ParameterError
            ``tau`` not a finite number or ``nsteps`` not a whole number >= 0.
        """
        if isinstance(tau, bool) or not isinstance(tau, (int, float, np.floating)) \
                or not math.isfinite(tau):
            raise ParameterError("tau", tau, "a finite torque in N m")
        if isinstance(nsteps, bool) or not isinstance(nsteps, (int, np.integer)) or nsteps < 0:
            raise ParameterError("nsteps", nsteps, "a whole number of steps >= 0")
        self._x = _integrate(self, float(tau), int(nsteps))
        self._steps += int(nsteps)


def _integrate(sim: ReducedSimulator, tau: float, nsteps: int) -> list[float]:
    """The Strang-split steps of the module docstring; returns the new state."""
    p, case, options = sim.plant, sim.case, sim.options
    h = sim.physics_timestep
    hh, h6 = 0.5 * h, h / 6.0
    ig = 1.0 / p.transmission.g_dl
    K = p.K_L
    backlash = p.backlash if options.dead_zone else 0.0
    iJd, iJl = 1.0 / case.J_d_star, 1.0 / case.J_l
    fd, fl = p.lugre_drive, p.lugre_load
    mode = options.lugre
    friction = mode is not LuGreMode.OFF
    nonlinear = mode is LuGreMode.NONLINEAR
    # Stribeck curves g(v) = Fc + dF exp(-|v/vs|^n)
    Fcd, dFd, ivsd, nd = fd.coulomb, fd.static - fd.coulomb, 1.0 / fd.stribeck_velocity, fd.stribeck_exponent
    Fcl, dFl, ivsl, nl = fl.coulomb, fl.static - fl.coulomb, 1.0 / fl.stribeck_velocity, fl.stribeck_exponent
    s0d, s1d, s0l, s1l = fd.sigma0, fd.sigma1, fl.sigma0, fl.sigma1
    a_d, a_l = p.linearization_gain_drive, p.linearization_gain_load
    if not friction:
        s0d = s1d = s0l = s1l = 0.0
    # viscous coefficient of the mechanical part: c + sigma1 (the sigma1 * omega of sigma1 z')
    cdd, cll = p.c_d + s1d, p.c_l + s1l
    exp, expm1 = math.exp, math.expm1
    td, tl, wd, wl, zd, zl = sim._x
    # bristle relaxation rates k(w) at the current speeds (reused: the bristle
    # half steps do not change w, so k at the end of a step starts the next one)
    if nonlinear:
        kd = s0d * abs(wd) / (Fcd + dFd * exp(-abs(wd * ivsd) ** nd))
        kl = s0l * abs(wl) / (Fcl + dFl * exp(-abs(wl * ivsl) ** nl))
    else:
        kd, kl = a_d, a_l

    for _ in range(nsteps):
        # ---- bristle half step, exact at frozen speed --------------------------
        if friction:
            if kd > 0.0:
                e = -expm1(-kd * hh)
                zd += e * (wd / kd - zd)
            if kl > 0.0:
                e = -expm1(-kl * hh)
                zl += e * (wl / kl - zl)
        # ---- mechanics, RK4 at frozen z ------------------------------------------
        # friction = sigma0 z + sigma1 (w - k(w) z) = bd + s1 w - q |w| / g(w) (nonlinear)
        #          = (sigma0 - sigma1 a) z + s1 w                              (linear)
        if nonlinear:
            bd, bl = s0d * zd, s0l * zl
            qd, ql = s1d * s0d * zd, s1l * s0l * zl
        else:
            bd, bl = (s0d - s1d * a_d) * zd, (s0l - s1l * a_l) * zl
            qd = ql = 0.0
        ud = tau - bd
        # stage 1
        d = td * ig - tl
        tau_belt = K * (d - backlash) if d > backlash else (K * (d + backlash) if d < -backlash else 0.0)
        ad1 = ud - cdd * wd - tau_belt * ig
        al1 = tau_belt - cll * wl - bl
        if nonlinear:  # q |w| / g(w) = sigma1 z k(w)
            ad1 += s1d * zd * kd
            al1 += s1l * zl * kl
        ad1 *= iJd
        al1 *= iJl
        # stage 2
        td2, tl2 = td + hh * wd, tl + hh * wl
        wd2, wl2 = wd + hh * ad1, wl + hh * al1
        d = td2 * ig - tl2
        tau_belt = K * (d - backlash) if d > backlash else (K * (d + backlash) if d < -backlash else 0.0)
        ad2 = ud - cdd * wd2 - tau_belt * ig
        al2 = tau_belt - cll * wl2 - bl
        if nonlinear:
            ad2 += qd * abs(wd2) / (Fcd + dFd * exp(-abs(wd2 * ivsd) ** nd))
            al2 += ql * abs(wl2) / (Fcl + dFl * exp(-abs(wl2 * ivsl) ** nl))
        ad2 *= iJd
        al2 *= iJl
        # stage 3
        td3, tl3 = td + hh * wd2, tl + hh * wl2
        wd3, wl3 = wd + hh * ad2, wl + hh * al2
        d = td3 * ig - tl3
        tau_belt = K * (d - backlash) if d > backlash else (K * (d + backlash) if d < -backlash else 0.0)
        ad3 = ud - cdd * wd3 - tau_belt * ig
        al3 = tau_belt - cll * wl3 - bl
        if nonlinear:
            ad3 += qd * abs(wd3) / (Fcd + dFd * exp(-abs(wd3 * ivsd) ** nd))
            al3 += ql * abs(wl3) / (Fcl + dFl * exp(-abs(wl3 * ivsl) ** nl))
        ad3 *= iJd
        al3 *= iJl
        # stage 4
        td4, tl4 = td + h * wd3, tl + h * wl3
        wd4, wl4 = wd + h * ad3, wl + h * al3
        d = td4 * ig - tl4
        tau_belt = K * (d - backlash) if d > backlash else (K * (d + backlash) if d < -backlash else 0.0)
        ad4 = ud - cdd * wd4 - tau_belt * ig
        al4 = tau_belt - cll * wl4 - bl
        if nonlinear:
            ad4 += qd * abs(wd4) / (Fcd + dFd * exp(-abs(wd4 * ivsd) ** nd))
            al4 += ql * abs(wl4) / (Fcl + dFl * exp(-abs(wl4 * ivsl) ** nl))
        ad4 *= iJd
        al4 *= iJl
        td += h6 * (wd + 2.0 * (wd2 + wd3) + wd4)
        tl += h6 * (wl + 2.0 * (wl2 + wl3) + wl4)
        wd += h6 * (ad1 + 2.0 * (ad2 + ad3) + ad4)
        wl += h6 * (al1 + 2.0 * (al2 + al3) + al4)
        # ---- bristle half step ---------------------------------------------------
        if friction:
            if nonlinear:
                kd = s0d * abs(wd) / (Fcd + dFd * exp(-abs(wd * ivsd) ** nd))
                kl = s0l * abs(wl) / (Fcl + dFl * exp(-abs(wl * ivsl) ** nl))
            if kd > 0.0:
                e = -expm1(-kd * hh)
                zd += e * (wd / kd - zd)
            if kl > 0.0:
                e = -expm1(-kl * hh)
                zl += e * (wl / kl - zl)
    return [td, tl, wd, wl, zd, zl]
