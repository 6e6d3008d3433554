"""The sampled runtime controller: ``u_k = K x_hat_k`` held over one sample (zero-order hold).

Size: one class, the runtime law (velocity estimate, bristle observer, integrator, anti-windup),
and its linear realization, which the certificate checks against it to 1e-9.

At every sample ``k`` (period ``T``) :meth:`RuntimeController.step` takes the
measured angles, the reference and (optionally) exact velocities, and returns
the motor torque to hold until the next sample. It builds the states it cannot
measure:

- **Velocities** (``velocity = "estimated"``): backward difference of the
  (possibly quantized) encoder angles, ``v_k = (theta_k - theta_{k-1}) / T``,
  then an optional first-order low-pass ``w_k = beta w_{k-1} + (1 - beta) v_k``,
  ``beta = exp(-T / tau_f)`` (``tau_f = 0``: the raw difference). One count of
  16000/rev at 1 ms is 0.39 rad/s of velocity noise; the backward difference
  is the interval mean, half a sample late. With ``velocity = "exact"`` the
  caller passes the velocities (a twin without encoder quantization).
- **Bristle states** (designs with friction states): the linear filter of
  eq. 22, ``z' = omega - a z`` per disc (``a = sigma0 |omega_avg| / F_c``, the
  numbers of the design model), discretized exactly: with estimated
  velocities the raw difference ``v_k`` is the mean velocity over the sample,
  so ``z_k = phi z_{k-1} + (1 - phi)/a v_k`` with ``phi = exp(-a T)`` is the
  exact response to the measured angle increment; with exact velocities the
  velocity is taken linear over the sample (first-order hold).
- **Error integral** ``q = int(r - theta_l) dt`` by the trapezoidal rule.

At reset the law starts from the continuous law's initial conditions:
``v_0 = 0``, ``z_0 = 0``, ``q_0 = 0``.

**Saturation and anti-windup.** With a ``torque_limit`` the torque is clipped
to ``[-limit, limit]``. Anti-windup is *conditional integration* (clamping):
when the unsaturated torque exceeds the limit and this sample's integrator
increment pushes it further out (``K_q dq`` has the sign of ``u``), only the
part of the increment that brings the torque to the limit is kept (none if
the torque was already beyond it). The integrator therefore stops where the
torque reaches the limit, so ``|K_q q| <= limit + |K_x x_hat|`` under any
saturation, however long, and it integrates again as soon as the error
reverses.

The controller is linear between saturations: :func:`linear_realization`
extracts its discrete state-space matrices *from this very code* (by probing
the update on unit vectors), so the certificate's sampled loop is the loop
that runs. One :meth:`~RuntimeController.step` costs a few microseconds of
plain-float arithmetic (no numpy), for 5000 calls per 5 s run.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.augmentation import INTEGRATOR_NAME
from controllers.errors import SpecError
from controllers.states import FRICTION_NAMES, RIGID_NAMES  # noqa: F401 (re-exported: their names' home before)


@dataclass(frozen=True)
class BristleCurve:
    """LuGre bristle dynamics of one disc for the observer: ``z' = v - sigma0 |v| z / g(v)``.

    ``g(v) = coulomb + (static - coulomb) exp(-|v / stribeck_velocity|^stribeck_exponent)``
    (paper eq. 18-19), rotational units (N m/rad, N m, rad/s). Plain numbers:
    ``controllers`` does not know the plant's parameter objects.
    """

    sigma0: float
    coulomb: float
    static: float
    stribeck_velocity: float
    stribeck_exponent: float

    def __post_init__(self):
        for name in ("sigma0", "coulomb", "static", "stribeck_velocity", "stribeck_exponent"):
            if not _finite(name, getattr(self, name)) > 0:
                raise SpecError(name, getattr(self, name), "a finite number > 0")

    def advance(self, z: float, v: float, T: float) -> float:
        """``z`` after ``T`` seconds at constant speed ``v``: the exact solution of the bristle ODE."""
        if v == 0.0:
            return z
        g = self.coulomb + (self.static - self.coulomb) * math.exp(
            -abs(v / self.stribeck_velocity) ** self.stribeck_exponent)
        target = g / self.sigma0 if v > 0 else -g / self.sigma0  # z at steady sliding: v / k
        return target + (z - target) * math.exp(-self.sigma0 * abs(v) * T / g)


class VelocitySource(enum.StrEnum):
    """Where the velocities of the feedback come from."""

    ESTIMATED = "estimated"  # backward difference of the measured angles (+ optional low-pass)
    EXACT = "exact"  # passed by the caller


def _finite(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or not math.isfinite(value):
        raise SpecError(name, value, "a finite real number")
    return float(value)


class RuntimeController:
    """Sampled state feedback with estimated states, saturation and anti-windup.

    Parameters
    ----------
    K
        Gains of ``u = K x_e`` in the order of ``state_names``.
    state_names
        ``(theta_d, theta_l, omega_d, omega_l, int_e)`` or, with friction
        states, ``(theta_d, theta_l, omega_d, omega_l, z_d, z_l, int_e)``.
    sample_time
        ``T`` in s: the period at which :meth:`step` is called.
    bristle_poles
        ``(a_d, a_l)`` in 1/s, the eq. 22 filter poles; required with friction
        states, ignored without.
    torque_limit
        ``|u| <= torque_limit`` N m, or ``None`` for no saturation.
    velocity
        ``"estimated"`` or ``"exact"`` (:class:`VelocitySource`).
    velocity_filter_time_constant
        ``tau_f`` >= 0 s of the low-pass on estimated velocities.
    anti_windup
        Conditional integration under saturation (``False``: plain integration).
    bristle_friction
        ``(drive, load)`` :class:`BristleCurve`: build the bristle states with the
        LuGre dynamics (eq. 18) instead of the linear filter of eq. 22; the
        linear filter is that observer linearized at the mean speeds
        (:func:`linear_realization` and the certificate use it).

    Raises
    ------
    SpecError
        For inconsistent names, gains, periods, poles or limits.
    """

    def __init__(self, *, K: Sequence[float], state_names: Sequence[str], sample_time: float,
                 bristle_poles: Sequence[float] | None = None, torque_limit: float | None = None,
                 velocity: VelocitySource | str = VelocitySource.ESTIMATED,
                 velocity_filter_time_constant: float = 0.0, anti_windup: bool = True,
                 bristle_friction: Sequence[BristleCurve] | None = None):
        names = tuple(state_names)
        friction = names == (*RIGID_NAMES, *FRICTION_NAMES, INTEGRATOR_NAME)
        if not friction and names != (*RIGID_NAMES, INTEGRATOR_NAME):
            raise SpecError("state_names", names, f"{(*RIGID_NAMES, INTEGRATOR_NAME)} or "
                                                  f"{(*RIGID_NAMES, *FRICTION_NAMES, INTEGRATOR_NAME)}")
        gains = [_finite(f"K[{i}]", k) for i, k in enumerate(np.ravel(np.asarray(K, dtype=float)))]
        if len(gains) != len(names):
            raise SpecError("K", gains, f"{len(names)} gains, one per state of {names}")
        T = _finite("sample_time", sample_time)
        if T <= 0:
            raise SpecError("sample_time", sample_time, "a period > 0 s")
        try:
            self.velocity = VelocitySource(velocity)
        except ValueError:
            raise SpecError("velocity", velocity, "one of " + ", ".join(v.value for v in VelocitySource)) from None
        tau = _finite("velocity_filter_time_constant", velocity_filter_time_constant)
        if tau < 0:
            raise SpecError("velocity_filter_time_constant", tau, "a time constant >= 0 s")
        if torque_limit is not None and not _finite("torque_limit", torque_limit) > 0:
            raise SpecError("torque_limit", torque_limit, "a torque > 0 N m, or None for no limit")
        self.state_names = names
        self.K = tuple(gains)
        self.sample_time = T
        self.torque_limit = None if torque_limit is None else float(torque_limit)
        self.anti_windup = bool(anti_windup)
        self.velocity_filter_time_constant = tau
        g = dict(zip(names, gains))
        self._k = (g["theta_d"], g["theta_l"], g["omega_d"], g["omega_l"],
                   g.get("z_d", 0.0), g.get("z_l", 0.0), g[INTEGRATOR_NAME])
        self._beta = math.exp(-T / tau) if tau > 0 else 0.0
        self.bristle_poles = None
        self._phi = self._g0 = self._c0 = self._c1 = (0.0, 0.0)
        if friction:
            if bristle_poles is None or len(tuple(bristle_poles)) != 2:
                raise SpecError("bristle_poles", bristle_poles, "(a_d, a_l) in 1/s for the friction states")
            poles = tuple(_finite(f"bristle_poles[{i}]", a) for i, a in enumerate(bristle_poles))
            if min(poles) <= 0:
                raise SpecError("bristle_poles", poles, "poles a > 0 (1/s) of z' = omega - a z")
            self.bristle_poles = poles
            phi = tuple(math.exp(-a * T) for a in poles)
            g0 = tuple((1.0 - p) / a for p, a in zip(phi, poles))
            # first-order hold: z_k = phi z + c0 w_{k-1} + c1 w_k, c0 + c1 = g0
            c1 = tuple(g - (1.0 - p * (1.0 + a * T)) / (a * a * T) for g, p, a in zip(g0, phi, poles))
            self._phi, self._g0, self._c1 = phi, g0, c1
            self._c0 = tuple(g - c for g, c in zip(g0, c1))
        self.bristle_friction = None
        if bristle_friction is not None:
            curves = tuple(bristle_friction)
            if not friction or len(curves) != 2 or not all(isinstance(c, BristleCurve) for c in curves):
                raise SpecError("bristle_friction", bristle_friction,
                                "(drive, load) BristleCurve for a design with friction states")
            self.bristle_friction = curves
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget the past: the next :meth:`step` starts the law from rest (``q = z = v = 0``)."""
        self._first = True
        self._p = [0.0] * 8  # memory, see _memory_names
        self._saturated = False

    @property
    def integrator(self) -> float:
        """``q = int(r - theta_l) dt`` after the last step, rad s."""
        return self._p[6]

    @property
    def bristle_estimates(self) -> tuple[float, float]:
        """``(z_d, z_l)`` of the eq. 22 filter after the last step (0 without friction states)."""
        return self._p[4], self._p[5]

    @property
    def velocity_estimates(self) -> tuple[float, float]:
        """``(omega_d, omega_l)`` the feedback used at the last step, rad/s."""
        return self._p[2], self._p[3]

    @property
    def saturated(self) -> bool:
        """Whether the last torque was clipped to the limit."""
        return self._saturated

    def _memory_names(self) -> tuple[str, ...]:
        if self.velocity is VelocitySource.ESTIMATED:
            return ("theta_d_prev", "theta_l_prev", "omega_d_hat", "omega_l_hat", "z_d_hat", "z_l_hat",
                    "q", "e_prev")
        return ("omega_d_prev", "omega_l_prev", "omega_d_hat", "omega_l_hat", "z_d_hat", "z_l_hat",
                "q", "e_prev")

    # ------------------------------------------------------------------- step
    def step(self, theta_d: float, theta_l: float, reference: float,
             omega_d: float | None = None, omega_l: float | None = None) -> float:
        """One sample: measurements and reference in, torque (N m) out.

        Parameters
        ----------
        theta_d, theta_l
            Measured drive and load angles, rad (quantized or not).
        reference
            ``r``, rad, for the load angle.
        omega_d, omega_l
            Exact velocities, rad/s: required with ``velocity = "exact"``,
            ignored with ``"estimated"``.
        """
        exact = self.velocity is VelocitySource.EXACT
        if exact and (omega_d is None or omega_l is None):
            raise SpecError("omega_d, omega_l", (omega_d, omega_l), "both velocities with velocity = exact")
        if self._first:
            self._start(theta_d, theta_l, reference, omega_d, omega_l)
        q_old = self._p[6]
        u = self._advance(theta_d, theta_l, reference, omega_d, omega_l)
        limit = self.torque_limit
        self._saturated = False
        if limit is not None and (u > limit or u < -limit):
            if self.anti_windup:
                kq = self._k[6]
                du = kq * (self._p[6] - q_old)
                if du * u > 0.0:  # the increment pushed the torque out: keep only what fits
                    edge = limit if u > 0.0 else -limit
                    before = u - du  # torque with the old integrator
                    if before * edge < limit * limit:  # |before| < limit: integrate up to the edge
                        self._p[6] = q_old + (edge - before) / kq
                        u = edge
                    else:
                        self._p[6] = q_old
                        u = before
            if u > limit:
                u, self._saturated = limit, True
            elif u < -limit:
                u, self._saturated = -limit, True
        return u

    def _start(self, theta_d, theta_l, reference, omega_d, omega_l) -> None:
        """Memory such that the first sample has ``v = 0``, ``z = 0``, ``q = 0``."""
        e = reference - theta_l
        p = self._p
        if self.velocity is VelocitySource.ESTIMATED:
            p[0], p[1] = theta_d, theta_l
        else:
            p[0], p[1] = omega_d, omega_l
            # z_0 = phi z_prev + (c0 + c1) omega_0 = 0
            for i, w in ((0, omega_d), (1, omega_l)):
                p[4 + i] = -self._g0[i] * w / self._phi[i] if self._phi[i] > 0 else 0.0
            if self.bristle_friction is not None:  # the LuGre observer starts at z = 0
                p[4] = p[5] = 0.0
        p[2] = p[3] = 0.0
        p[6] = 0.0
        p[7] = -e  # trapezoid: q_0 = q_prev + T (e_prev + e_0) / 2 = 0
        self._first = False

    def _advance(self, theta_d, theta_l, reference, omega_d, omega_l) -> float:
        """The linear update: new memory and the unsaturated torque."""
        p, T = self._p, self.sample_time
        phi, k = self._phi, self._k
        if self.velocity is VelocitySource.ESTIMATED:
            vd = (theta_d - p[0]) / T
            vl = (theta_l - p[1]) / T
            b = self._beta
            wd = b * p[2] + (1.0 - b) * vd
            wl = b * p[3] + (1.0 - b) * vl
            if self.bristle_friction is None:
                zd = phi[0] * p[4] + self._g0[0] * vd
                zl = phi[1] * p[5] + self._g0[1] * vl
            else:  # the interval's mean speed vd, vl: exact for the measured increment
                zd = self.bristle_friction[0].advance(p[4], vd, T)
                zl = self.bristle_friction[1].advance(p[5], vl, T)
            p[0], p[1] = theta_d, theta_l
        else:
            wd, wl = omega_d, omega_l
            if self.bristle_friction is None:
                zd = phi[0] * p[4] + self._c0[0] * p[0] + self._c1[0] * wd
                zl = phi[1] * p[5] + self._c0[1] * p[1] + self._c1[1] * wl
            else:  # the speed over the interval taken as the mean of its ends
                zd = self.bristle_friction[0].advance(p[4], 0.5 * (p[0] + wd), T)
                zl = self.bristle_friction[1].advance(p[5], 0.5 * (p[1] + wl), T)
            p[0], p[1] = wd, wl
        e = reference - theta_l
        q = p[6] + 0.5 * T * (p[7] + e)
        p[2], p[3], p[4], p[5], p[6], p[7] = wd, wl, zd, zl, q, e
        return (k[0] * theta_d + k[1] * theta_l + k[2] * wd + k[3] * wl
                + k[4] * zd + k[5] * zl + k[6] * q)


@dataclass(frozen=True, eq=False)
class LinearRealization:
    """The controller between saturations: ``m_{k+1} = A m_k + B y_k``, ``u_k = C m_k + D y_k``.

    ``m`` is the controller memory (``memory`` names), ``y`` the inputs
    (``inputs`` names: measured angles, reference, and exact velocities).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    memory: tuple[str, ...]
    inputs: tuple[str, ...]


def linear_realization(controller: RuntimeController, *,
                       bristle_update: Sequence[tuple[float, float]] | None = None) -> LinearRealization:
    """Discrete state-space matrices of ``controller``'s linear update, probed from its code.

    ``bristle_update`` (friction designs): ``((phi_d, b_d), (phi_l, b_l))``, the
    bristle estimate's update linearized at an operating point, ``dz_k = phi
    dz_{k-1} + b dv``, with ``dv`` the interval's velocity (estimated: the
    backward difference; exact: the mean of the interval's two ends). It
    replaces the eq. 22 filter in the probe, so that the realization is the
    LuGre observer's linearization (:mod:`controllers.loop_certificate`);
    ``None``: the eq. 22 filter the controller was built with.
    """
    probe = RuntimeController(K=controller.K, state_names=controller.state_names,
                              sample_time=controller.sample_time, bristle_poles=controller.bristle_poles,
                              torque_limit=None, velocity=controller.velocity,
                              velocity_filter_time_constant=controller.velocity_filter_time_constant)
    if bristle_update is not None and probe.bristle_poles is not None:
        (phi_d, b_d), (phi_l, b_l) = bristle_update
        probe._phi, probe._g0 = (float(phi_d), float(phi_l)), (float(b_d), float(b_l))
        probe._c0 = probe._c1 = (0.5 * float(b_d), 0.5 * float(b_l))
    exact = controller.velocity is VelocitySource.EXACT
    inputs = ("theta_d", "theta_l", "reference") + (("omega_d", "omega_l") if exact else ())
    nm, ny = 8, len(inputs)
    A, B, C, D = np.zeros((nm, nm)), np.zeros((nm, ny)), np.zeros((1, nm)), np.zeros((1, ny))
    probe._first = False

    def run(memory, y):
        probe._p = list(memory)
        args = list(y) + ([0.0, 0.0] if not exact else [])
        u = probe._advance(*args)
        return np.array(probe._p), u

    for j in range(nm):
        m, u = run(np.eye(nm)[j], np.zeros(ny))
        A[:, j], C[0, j] = m, u
    for j in range(ny):
        m, u = run(np.zeros(nm), np.eye(ny)[j])
        B[:, j], D[0, j] = m, u
    return LinearRealization(A, B, C, D, probe._memory_names(), inputs)
