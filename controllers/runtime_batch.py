"""Many sampled runtime controllers stepped together, vectorized over simulations with numpy.

:class:`BatchController` runs ``M`` :class:`~controllers.runtime.RuntimeController`
laws side by side: the same update as the scalar controller (velocity
estimation, the eq. 22 bristle filter, the trapezoidal integral, saturation
with conditional-integration anti-windup), written with elementwise numpy
operations in the same order as the scalar code, so that every simulation's
torque is the scalar controller's to the last bit (``tests/engine/test_engine_backends.py``).
Each simulation may have its own gains, bristle poles (or LuGre bristle
observer, stepped per law with the scalar :meth:`BristleCurve.advance
<controllers.runtime.BristleCurve.advance>`), sample time, torque limit and
velocity filter; the velocity source (estimated or exact) is shared.

The constants (``phi = exp(-a T)``, ...) are computed per controller with
:mod:`math`, as the scalar controller does, never with ``np.exp`` (whose last
bit may differ).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from controllers.augmentation import INTEGRATOR_NAME
from controllers.errors import SpecError
from controllers.runtime import RuntimeController, VelocitySource

MEMORY_SIZE = 8  # the scalar controller's memory: previous angles (or speeds), estimates, q, e_prev
_GAIN_ORDER = ("theta_d", "theta_l", "omega_d", "omega_l", "z_d", "z_l", INTEGRATOR_NAME)


def _constants(c: RuntimeController) -> tuple[float, ...]:
    """``(beta, phi_d, phi_l, g0_d, g0_l, c0_d, c0_l, c1_d, c1_l)`` of one scalar controller."""
    T, tau = c.sample_time, c.velocity_filter_time_constant
    beta = math.exp(-T / tau) if tau > 0 else 0.0
    if c.bristle_poles is None:
        return (beta, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    phi = tuple(math.exp(-a * T) for a in c.bristle_poles)
    g0 = tuple((1.0 - p) / a for p, a in zip(phi, c.bristle_poles))
    c1 = tuple(g - (1.0 - p * (1.0 + a * T)) / (a * a * T) for g, p, a in zip(g0, phi, c.bristle_poles))
    c0 = tuple(g - c for g, c in zip(g0, c1))
    return (beta, *phi, *g0, *c0, *c1)


class BatchController:
    """``M`` runtime controllers as one vectorized law.

    Build with :meth:`from_controllers` from scalar controllers (their public
    attributes define the law); :meth:`step` then takes arrays of shape
    ``(M,)`` and returns the ``M`` torques.

    Raises
    ------
    SpecError
        No controllers, or controllers with different velocity sources.
    """

    def __init__(self, controllers: Sequence[RuntimeController], *, exact_observer: bool = True):
        controllers = list(controllers)
        if not controllers:
            raise SpecError("controllers", controllers, "at least one RuntimeController")
        for i, c in enumerate(controllers):
            if not isinstance(c, RuntimeController):
                raise SpecError(f"controllers[{i}]", type(c).__name__, "a RuntimeController")
        sources = {c.velocity for c in controllers}
        if len(sources) != 1:
            raise SpecError("controllers", sorted(s.value for s in sources), "one velocity source for all")
        self.velocity = sources.pop()
        self.size = len(controllers)
        gains = []
        for c in controllers:
            g = dict(zip(c.state_names, c.K))
            gains.append([g.get(name, 0.0) for name in _GAIN_ORDER])
        self._k = [np.array(col) for col in zip(*gains)]  # seven (M,) gain arrays
        consts = np.array([_constants(c) for c in controllers])
        (self._beta, self._phi_d, self._phi_l, self._g0_d, self._g0_l,
         self._c0_d, self._c0_l, self._c1_d, self._c1_l) = consts.T.copy()
        self._one_minus_beta = 1.0 - self._beta
        self._T = np.array([c.sample_time for c in controllers])
        self._half_T = 0.5 * self._T
        limits = [c.torque_limit for c in controllers]
        self._limited = np.array([lim is not None for lim in limits])
        self._limit = np.array([np.inf if lim is None else lim for lim in limits])
        self._anti_windup = np.array([c.anti_windup for c in controllers])
        # LuGre bristle observers (RuntimeController.bristle_friction): stepped per law with the
        # scalar code itself, BristleCurve.advance, since they are not linear
        self._observers = [(i, c.bristle_friction, c.sample_time) for i, c in enumerate(controllers)
                           if c.bristle_friction is not None]
        self._observed = np.array([c.bristle_friction is not None for c in controllers])
        self._vector_observer = None
        if self._observers and not exact_observer:
            idx = np.array([i for i, _, _ in self._observers])
            curves = [pair for _, pair, _ in self._observers]
            fields = ("sigma0", "coulomb", "static", "stribeck_velocity", "stribeck_exponent")
            per = {f: np.array([[getattr(c, f) for c in pair] for pair in curves]).T for f in fields}
            per["rise"] = per["static"] - per["coulomb"]
            per["rate"] = per["sigma0"] * self._T[idx]  # sigma0 T
            self._vector_observer = (None if idx.size == self.size else idx, per)
            self._observers = []
        # the scalar observers as lists (one call each per sample, no per-law numpy indexing)
        self._obs_idx = np.array([i for i, _, _ in self._observers], dtype=int)
        self._obs_drive = [pair[0].advance for _, pair, _ in self._observers]
        self._obs_load = [pair[1].advance for _, pair, _ in self._observers]
        self._obs_T = [T for _, _, T in self._observers]
        self.reset()

    @property
    def linear(self) -> bool:
        """Whether every law is linear between saturations (no LuGre bristle observer)."""
        return not self._observers and self._vector_observer is None

    def _vector_advance(self, zd, zl, pd, pl, vd, vl) -> None:
        """The LuGre observers' ``BristleCurve.advance`` in numpy (``exact_observer=False``)."""
        idx, per = self._vector_observer
        for row, (z_out, z, v) in enumerate(((zd, pd, vd), (zl, pl, vl))):
            if idx is not None:
                z, v = z[idx], v[idx]
            speed = np.abs(v)
            g = per["coulomb"][row] + per["rise"][row] * np.exp(
                -(speed / per["stribeck_velocity"][row]) ** per["stribeck_exponent"][row])
            target = np.copysign(g / per["sigma0"][row], v)
            with np.errstate(divide="ignore", invalid="ignore"):
                moved = target + (z - target) * np.exp(-per["rate"][row] * speed / g)
            moved = np.where(speed == 0.0, z, moved)
            if idx is None:
                z_out[:] = moved
            else:
                z_out[idx] = moved

    @classmethod
    def from_controllers(cls, controllers: Sequence[RuntimeController], *,
                         exact_observer: bool = True) -> "BatchController":
        """The batch of ``controllers`` (see the class docstring).

        ``exact_observer=False`` steps the LuGre bristle observers with numpy
        (``np.exp``, whose last bit may differ from :func:`math.exp`) instead
        of one scalar call per law: for predictions that need speed, not bits.
        """
        return cls(controllers, exact_observer=exact_observer)

    def reset(self) -> None:
        """Every law back to rest: the next :meth:`step` starts from ``q = z = v = 0``."""
        self._first = True
        self._p = np.zeros((MEMORY_SIZE, self.size))
        self.saturated = np.zeros(self.size, dtype=bool)

    @property
    def memory(self) -> np.ndarray:
        """A copy of every law's memory, shape ``(MEMORY_SIZE, M)`` (the scalar controller's eight numbers)."""
        return self._p.copy()

    def linear_update(self, memory, theta_d, theta_l, reference, omega_d=None,
                      omega_l=None) -> tuple[np.ndarray, np.ndarray]:
        """The unsaturated update from ``memory``: ``(new memory, torque)``; the law's own state is untouched.

        Between saturations a :attr:`linear` law is this affine map of its memory
        and its inputs (used to step a linear closed loop exactly,
        :mod:`twin.engine.reduced_batch`).
        """
        saved, first = self._p, self._first
        try:
            self._p = np.array(memory, dtype=float).reshape(MEMORY_SIZE, self.size)
            self._first = False
            reference = np.broadcast_to(np.asarray(reference, dtype=float), (self.size,))
            u = self._advance(np.asarray(theta_d, dtype=float), np.asarray(theta_l, dtype=float),
                              reference, omega_d, omega_l)
            return self._p, u
        finally:
            self._p, self._first = saved, first

    @property
    def integrator(self) -> np.ndarray:
        """``q = int(r - theta_l) dt`` of each law after the last step, rad s."""
        return self._p[6].copy()

    def _start(self, theta_d, theta_l, reference, omega_d, omega_l) -> None:
        p = self._p
        if self.velocity is VelocitySource.ESTIMATED:
            p[0], p[1] = theta_d, theta_l
        else:
            p[0], p[1] = omega_d, omega_l
            with np.errstate(divide="ignore", invalid="ignore"):
                for row, g0, phi, w in ((4, self._g0_d, self._phi_d, omega_d),
                                        (5, self._g0_l, self._phi_l, omega_l)):
                    p[row] = np.where(phi > 0, -g0 * w / phi, 0.0)
            p[4, self._observed] = 0.0  # the LuGre observer starts at z = 0
            p[5, self._observed] = 0.0
        p[2] = 0.0
        p[3] = 0.0
        p[6] = 0.0
        p[7] = -(reference - theta_l)
        self._first = False

    def _observe(self, zd, zl, vd, vl, *, indexed: bool = False) -> None:
        """The scalar LuGre observers (:meth:`BristleCurve.advance <controllers.runtime.BristleCurve.advance>`)
        of the observed laws into ``zd``, ``zl``, at speeds ``vd``, ``vl`` (of every law, or of the
        observed ones with ``indexed``): plain floats, the scalar controller's arithmetic."""
        idx, p = self._obs_idx, self._p
        if not indexed:
            vd, vl = vd[idx], vl[idx]
        zd[idx] = [f(z, v, T) for f, z, v, T in zip(self._obs_drive, p[4, idx].tolist(), vd.tolist(), self._obs_T)]
        zl[idx] = [f(z, v, T) for f, z, v, T in zip(self._obs_load, p[5, idx].tolist(), vl.tolist(), self._obs_T)]

    def _advance(self, theta_d, theta_l, reference, omega_d, omega_l) -> np.ndarray:
        p = self._p
        if self.velocity is VelocitySource.ESTIMATED:
            vd = (theta_d - p[0]) / self._T
            vl = (theta_l - p[1]) / self._T
            wd = self._beta * p[2] + self._one_minus_beta * vd
            wl = self._beta * p[3] + self._one_minus_beta * vl
            zd = self._phi_d * p[4] + self._g0_d * vd
            zl = self._phi_l * p[5] + self._g0_l * vl
            if self._observers:  # the interval's mean speeds vd, vl
                self._observe(zd, zl, vd, vl)
            if self._vector_observer is not None:
                self._vector_advance(zd, zl, p[4], p[5], vd, vl)
            p[0], p[1] = theta_d, theta_l
        else:
            wd, wl = np.array(omega_d, dtype=float), np.array(omega_l, dtype=float)
            zd = self._phi_d * p[4] + self._c0_d * p[0] + self._c1_d * wd
            zl = self._phi_l * p[5] + self._c0_l * p[1] + self._c1_l * wl
            if self._observers:  # the mean of the interval's end speeds
                idx = self._obs_idx
                self._observe(zd, zl, 0.5 * (p[0, idx] + wd[idx]), 0.5 * (p[1, idx] + wl[idx]), indexed=True)
            if self._vector_observer is not None:
                self._vector_advance(zd, zl, p[4], p[5], 0.5 * (p[0] + wd), 0.5 * (p[1] + wl))
            p[0], p[1] = wd, wl
        e = reference - theta_l
        q = p[6] + self._half_T * (p[7] + e)
        p[2], p[3], p[4], p[5], p[6], p[7] = wd, wl, zd, zl, q, e
        k = self._k
        return (k[0] * theta_d + k[1] * theta_l + k[2] * wd + k[3] * wl
                + k[4] * zd + k[5] * zl + k[6] * q)

    def step(self, theta_d, theta_l, reference, omega_d=None, omega_l=None) -> np.ndarray:
        """One sample of every law: measured angles (and exact velocities) in, torques out.

        Parameters
        ----------
        theta_d, theta_l
            Measured angles, shape ``(M,)``, rad.
        reference
            ``r`` per law (or one for all), rad.
        omega_d, omega_l
            Exact velocities, required with ``velocity = "exact"``.
        """
        theta_d = np.asarray(theta_d, dtype=float)
        theta_l = np.asarray(theta_l, dtype=float)
        if np.ndim(reference) == 0:
            reference = np.full(theta_l.shape, float(reference))
        if self.velocity is VelocitySource.EXACT and (omega_d is None or omega_l is None):
            raise SpecError("omega_d, omega_l", (omega_d, omega_l), "both velocities with velocity = exact")
        if self._first:
            self._start(theta_d, theta_l, reference, omega_d, omega_l)
        q_old = self._p[6].copy()
        u = self._advance(theta_d, theta_l, reference, omega_d, omega_l)
        limit = self._limit
        out = self._limited & ((u > limit) | (u < -limit))
        if out.any():
            aw = out & self._anti_windup
            if aw.any():
                kq = self._k[6]
                du = kq * (self._p[6] - q_old)
                push = aw & (du * u > 0.0)
                edge = np.where(u > 0.0, limit, -limit)
                before = u - du
                inside = push & (before * edge < limit * limit)
                with np.errstate(divide="ignore", invalid="ignore"):
                    q_edge = q_old + (edge - before) / kq
                self._p[6] = np.where(inside, q_edge, np.where(push & ~inside, q_old, self._p[6]))
                u = np.where(inside, edge, np.where(push & ~inside, before, u))
            high, low = self._limited & (u > limit), self._limited & (u < -limit)
            u = np.where(high, limit, np.where(low, -limit, u))
            self.saturated = high | low
        else:
            self.saturated = np.zeros(self.size, dtype=bool)
        return u
