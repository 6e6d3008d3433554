"""The PID baseline's tuning rule and synthesis (registered as ``pid`` by :mod:`controllers.kinds.pid`).

**The law** (the runtime law of every design, :class:`~controllers.runtime.RuntimeController`,
with three gains): PI on the load angle with drive-velocity damping,

    u = K_i q - K_p theta_l - K_d omega_d_hat,        q = int(r - theta_l) dt,

the proportional term on the measured angle (set-point weight 0: the I-P form,
no proportional kick at the step), ``omega_d_hat`` the backward difference of the
drive encoder through the derivative filter, a first-order low-pass of time
constant ``tau_f = 1 / (N omega_c)`` (``N = derivative_filter_ratio``). The
runtime law's conditional integration is its anti-windup. ``K`` on ``x_e =
[theta_d, theta_l, omega_d, omega_l, int_e]`` is ``[0, -K_p, -K_d, 0, K_i]``.

**The rule** (pole placement on the rigid-body reduced model). With the belt
rigid, ``theta_d = g theta_l`` and the loop sees one inertia at the load,
``J = g^2 J_d* + J_l``, viscous ``c = g^2 c_d + c_l``, torque ``g u``, so the
loop's characteristic polynomial is ``J s^3 + (c + g^2 K_d) s^2 + g K_p s + g K_i``.
Its three poles are placed at ``-omega_c`` (a triple real pole, the
critically damped pattern):

    K_i = W_e / W_u,   omega_c = (g K_i / J)^(1/3),   K_p = 3 J omega_c^2 / g,   K_d = (3 J omega_c - c) / g^2,

at the centre of the inertia box (the mean of the vertices' ``J_d*`` and ``J_l``;
``g``, ``c_d``, ``c_l``, ``J_d*``, ``J_l`` are read off the four-state design
models). ``W_e`` is the one effort knob, the integral gain against the torque
weight as in the LMI designs, so the effort-matched comparison tunes it like
theirs. The belt, the backlash, the friction, the sampling and the filter are
left to the certificates: the design-model certificate (stability, pole region,
step torque at every vertex and grid point; the H-infinity level of its output
is measured at every point, no bound is claimed, so ``gamma`` is ``None``) and
the loop certificate of the law that runs.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.augmentation import DesignModel, performance_output, servo_model, servo_state_names
from controllers.certificate import certify
from controllers.design import Design, checked_problem
from controllers.errors import DesignError
from controllers.registry import ControllerKind
from controllers.runtime import RIGID_NAMES
from controllers.spec import DesignSpec, PIDSpec


@dataclass(frozen=True)
class RigidBody:
    """The rigid-body reduced model at the load: ``J theta_l'' = g u - c omega_l``."""

    g: float  # theta_d / theta_l
    J: float  # kg m^2, g^2 J_d* + J_l
    c: float  # N m s/rad, g^2 c_d + c_l


@dataclass(frozen=True)
class PIDTuning:
    """The rule's result: the gains, the bandwidth and the derivative filter."""

    K_i: float  # N m / (rad s)
    K_p: float  # N m / rad
    K_d: float  # N m s / rad
    bandwidth: float  # omega_c, rad/s
    filter_time_constant: float  # tau_f, s

    @property
    def K(self) -> tuple[float, ...]:
        """The gain on ``x_e = [theta_d, theta_l, omega_d, omega_l, int_e]``."""
        return (0.0, -self.K_p, -self.K_d, 0.0, self.K_i)


def rigid_body(models: Sequence[DesignModel]) -> RigidBody:
    """The rigid-body model at the mean of the four-state ``models``' inertias."""
    parts = []
    for m in models:
        A, B2 = np.asarray(m.A), np.asarray(m.B2)
        g = -A[3, 1] / A[3, 0]  # K/J_l over K/(g J_l)
        J_d = 1.0 / B2[2, 0]
        J_l = A[2, 1] * g * J_d / -A[3, 1]  # K = A[2,1] g J_d, K / J_l = -A[3,1]
        parts.append((g, J_d, J_l, -A[2, 2] * J_d, -A[3, 3] * J_l))
    g, J_d, J_l, c_d, c_l = (float(np.mean(col)) for col in zip(*parts))
    return RigidBody(g=g, J=g * g * J_d + J_l, c=g * g * c_d + c_l)


def tune(spec: PIDSpec, body: RigidBody) -> PIDTuning:
    """The triple-pole rule (module docstring)."""
    K_i = spec.W_e / spec.W_u
    w = (body.g * K_i / body.J) ** (1.0 / 3.0)
    return PIDTuning(K_i=K_i, K_p=3.0 * body.J * w * w / body.g, K_d=(3.0 * body.J * w - body.c) / body.g ** 2,
                     bandwidth=w, filter_time_constant=1.0 / (spec.derivative_filter_ratio * w))


def synthesize(kind: ControllerKind, spec: PIDSpec, design_spec: DesignSpec, *,
               vertices: Sequence[DesignModel], grid: Sequence[DesignModel], sample_time: float,
               torque_limit: float, reference: float, encoder_resolution: float,
               vertex_names: Sequence[str] | None = None, grid_names: Sequence[str] | None = None,
               strict: bool = True, certified: bool = True, **_) -> Design:
    """Tune by the rule, then certify like every design (:func:`controllers.certificate.certify`)."""
    T, limit, r, resolution = checked_problem(kind.name, len(RIGID_NAMES), vertices=vertices, grid=grid,
                                              sample_time=sample_time, torque_limit=torque_limit,
                                              reference=reference, encoder_resolution=encoder_resolution)
    t0 = time.perf_counter()
    tuning = tune(spec, rigid_body(vertices))
    K = np.array(tuning.K)
    K.setflags(write=False)
    synthesis_time = time.perf_counter() - t0
    names = servo_state_names(RIGID_NAMES)
    servo = tuple(servo_model(m) for m in vertices)
    output = performance_output(W_x=spec.W_x, W_e=spec.W_e, W_u=spec.W_u)
    designed = functools.partial(
        Design, name=kind.name, state_names=names, K=K, sample_time=T, bound_name="gamma", gamma=None,
        cost_bound=None, solver=None, lmi_residual=None, synthesis_time=synthesis_time, vertices=servo,
        output=output, bristle_poles=None, velocity_filter_time_constant=tuning.filter_time_constant, spec=spec,
        W_u_requested=spec.W_u, torque_limit=limit, reference=r)
    if not certified:
        return designed(certificate=None)
    vertex_names = list(vertex_names or (f"vertex{i + 1}" for i in range(len(vertices))))
    cert = certify(K=K, state_names=names, vertices=servo, grid=[servo_model(m) for m in grid], output=output,
                   bound_name="gamma", bound=math.inf, region=spec.region, sample_time=T, torque_limit=limit,
                   reference=r, encoder_resolution=resolution,
                   velocity_filter_time_constant=tuning.filter_time_constant, vertex_names=vertex_names,
                   grid_names=grid_names, torque_check=design_spec.linear_torque_check)
    if strict and not cert.ok:
        raise DesignError(kind.name, "the certificate failed: " + "; ".join(cert.failures[:3]))
    return designed(certificate=dataclasses.replace(cert, bound=None))  # no bound claimed: the norms are measured
