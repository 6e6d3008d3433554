"""The physics step: MuJoCo's integrator, and which steps resolve the twin's fastest dynamics.

Two dynamics of the twin set how coarse a step may be:

- **The backlash stop** (the slack hinge's limit): MuJoCo's soft constraint
  with ``solreflimit = (tc, zeta)`` and impedance ``d`` moves the slack, while
  in contact, as ``r'' + (2/tc) r' + r/(tc zeta)^2 = (1 - d) a_u`` (MuJoCo's
  "Computation: soft constraints"), whose fastest pole has
  ``|lambda| = 1/(tc zeta)`` for ``zeta <= 1`` and ``(1 + sqrt(1 - 1/zeta^2))/tc``
  above. Its position and velocity enter the constraint's reference
  acceleration explicitly in both integrators, so the stop is resolved when
  ``h |lambda| <= STOP_H_LAMBDA = 0.5``: for the critically damped stop that is
  ``h <= tc / 2``, MuJoCo's own rule (``refsafe``). Measured on a free impact
  (``tests/plant/test_twin_backlash.py``): the restitution of the default stop
  (0.135) comes out 0.148 at ``h = tc/5`` with ``implicitfast`` and 0.144 with
  ``rk4``, but 0.243 with ``rk4`` at ``h = tc`` (and a bouncier stop of
  restitution 0.5 gains energy there: 2.2), so RK4's larger
  stability region does not buy a coarser step on the stop.
- **The drive-belt mode**: the stiff 12T-24T belt between the drive disc and
  the idler hub, ``omega^2 = K_db (1/J_hub + 1/(g_di^2 J_drive))`` with the
  36-tooth pulley free inside the backlash (its highest value: 2.3e3 rad/s at the
  paper's minimum inertia, 1.7e3 rad/s with the backlash closed). MuJoCo integrates
  tendon stiffness explicitly in both integrators, so the stability bound on
  ``omega h`` is 2 (``implicitfast``, semi-implicit Euler) and 2.83 (``rk4``);
  the mode is resolved at half of it, ``omega h <= MODE_OMEGA_H[integrator]``
  (``implicitfast`` at 1e-3 s, ``omega h`` = 2.3, is unstable: NaN in 24 ms).

A step that does not resolve either is refused (:func:`check_step`,
:class:`~twin.errors.ParameterError` naming ``physics_timestep``); nothing
here or in the builder softens the stop to fit a step (the builder turns
MuJoCo's ``refsafe`` clamp off, so the time constant the scenario asks for is
the one MuJoCo integrates). Which step each purpose uses is chosen by the
convergence study (:mod:`twin.convergence`, ``belt-twin convergence``).
"""

from __future__ import annotations

import enum
import math

from twin.errors import ParameterError


class Integrator(enum.StrEnum):
    """MuJoCo's integrator of the twin (``mjOption.integrator``)."""

    IMPLICITFAST = "implicitfast"  # semi-implicit Euler, damping implicit (first order)
    RK4 = "rk4"  # fourth-order Runge-Kutta (first order across the stop's impacts)


#: Largest ``h |lambda|`` on the stop's fastest pole, both integrators (module docstring).
STOP_H_LAMBDA = 0.5
#: Largest ``omega h`` of the drive-belt mode each integrator resolves: half its stability bound.
MODE_OMEGA_H = {Integrator.IMPLICITFAST: 1.0, Integrator.RK4: 2.0 * math.sqrt(2.0) / 2.0}


def integrator(value, name: str = "physics_integrator") -> Integrator:
    """The :class:`Integrator` called ``value``; :class:`ParameterError` naming ``name`` otherwise."""
    try:
        return Integrator(value)
    except ValueError:
        raise ParameterError(name, value, "one of " + ", ".join(i.value for i in Integrator)) from None


def drive_belt_mode(*, K_drive_belt: float, J_hub: float, J_drive: float, g_di: float) -> float:
    """Natural frequency (rad/s) of the drive belt between the drive body and the idler hub alone.

    ``omega^2 = K (1/J_hub + 1/(g_di^2 J_drive))``: the two-inertia mode with
    the 36-tooth pulley free inside the backlash, the highest the twin has.
    """
    return math.sqrt(K_drive_belt * (1.0 / J_hub + 1.0 / (g_di**2 * J_drive)))


def stop_pole(*, timeconst: float, dampratio: float) -> float:
    """``|lambda|`` (1/s) of the fastest pole of the stop's contact dynamics (module docstring)."""
    if dampratio <= 1.0:
        return 1.0 / (timeconst * dampratio)
    return (1.0 + math.sqrt(1.0 - 1.0 / dampratio**2)) / timeconst


def largest_step(*, integrator: Integrator, stop_pole: float | None, mode_frequency: float | None) -> float:
    """The coarsest step that resolves the stop (pole ``stop_pole``) and the drive-belt mode (``None``: absent)."""
    steps = [math.inf]
    if stop_pole is not None:
        steps.append(STOP_H_LAMBDA / stop_pole)
    if mode_frequency is not None:
        steps.append(MODE_OMEGA_H[Integrator(integrator)] / mode_frequency)
    return min(steps)


def check_step(*, physics_timestep: float, integrator: Integrator, stop_timeconst: float | None,
               stop_dampratio: float = 1.0, mode_frequency: float | None, name: str = "physics_timestep") -> None:
    """Refuse a ``physics_timestep`` that does not resolve the stop or the drive-belt mode (module docstring).

    Raises
    ------
    ParameterError
        Naming ``name``, the step, the dynamics it cannot resolve and the largest step that would.
    """
    integrator = Integrator(integrator)
    rel = 1e-9  # a step equal to the bound (2.5e-4 for tc = 5e-4) is accepted despite round-off
    if stop_timeconst is not None:
        pole = stop_pole(timeconst=stop_timeconst, dampratio=stop_dampratio)
        bound = STOP_H_LAMBDA / pole
        if physics_timestep > bound * (1 + rel):
            raise ParameterError(
                name, physics_timestep,
                f"<= {bound:.6g} s with {integrator.value}: the backlash stop's time constant "
                f"plant.backlash_timeconst = {stop_timeconst:.6g} s (damping ratio {stop_dampratio:.3g}, "
                f"fastest pole {pole:.4g} 1/s) needs h |lambda| <= {STOP_H_LAMBDA:g} "
                "(a finer step, or a slower stop)")
    if mode_frequency is not None:
        bound = MODE_OMEGA_H[integrator] / mode_frequency
        if physics_timestep > bound * (1 + rel):
            raise ParameterError(
                name, physics_timestep,
                f"<= {bound:.6g} s with {integrator.value}: the drive-belt mode at "
                f"{mode_frequency:.4g} rad/s needs omega h <= {MODE_OMEGA_H[integrator]:.3g} "
                "(half the integrator's stability bound)")
