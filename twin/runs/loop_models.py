"""The plant linearized where the loop runs, for the certificate of the runtime loop.

The design model (:func:`twin.reduced.model.design_model`) carries the paper's
linearization of the LuGre friction at its mean speeds (eq. 22-23). The loop
that runs sees the friction linearized elsewhere: at rest (the pre-sliding
bristle spring) and at the step's speed (steady sliding). Per disc, at
steady sliding at ``v0`` (``z0 = sgn(v0) g(v0) / sigma0``; ``z0 = 0`` at rest),
the Jacobian of eq. 18 ``z' = v - sigma0 |v| z / g(v)`` is::

    dz' = b dv - a dz,   a = sigma0 |v0| / g(v0),   b = |v0| g'(v0) / g(v0)

(at rest ``a = 0``, ``b = 1``: ``z' = v``), and the friction torque
``sigma0 z + sigma1 z'`` becomes ``(sigma0 - sigma1 a) dz + sigma1 b dv``.
The paper's eq. 22 is this with ``b = 1`` and ``a = sigma0 |v_avg| / F_c``.

:func:`loop_certificate` builds these plants on a dense grid of the inertia
box and certifies a design's runtime law on them
(:func:`controllers.loop_certificate.certify_loop`).
"""

from __future__ import annotations

import math

import numpy as np

from controllers.design import Design
from controllers.loop_certificate import LoopCertificate, LoopPlant, OperatingPoint, certify_loop, sliding_jacobian
from controllers.runtime import VelocitySource
from twin.reduced.model import design_model
from twin.runs.closed_loop import bristle_curves
from twin.scenario import Scenario
from twin.scenario.parameters import InertiaCase, PlantParams

REST = "rest"
MANOEUVRE = "manoeuvre"


def linearized_plant(plant: PlantParams, case: InertiaCase, speeds: tuple[float, float] | None) -> LoopPlant:
    """The reduced model at ``case`` with the LuGre friction linearized at ``speeds`` (``None``: removed)."""
    base = design_model(plant, case.J_d_star, case.J_l, friction_states=False)
    if speeds is None:
        return LoopPlant(case.name, np.array(base.A), np.array(base.B2))
    A = np.zeros((6, 6))
    A[:4, :4] = base.A
    B = np.zeros((6, 1))
    B[:4] = base.B2
    curves = bristle_curves(plant)
    for row, col, f, curve, v, J in ((2, 4, plant.lugre_drive, curves[0], speeds[0], case.J_d_star),
                                     (3, 5, plant.lugre_load, curves[1], speeds[1], case.J_l)):
        a, b = sliding_jacobian(curve, v)
        A[row, row] -= f.sigma1 * b / J
        A[row, col] = -(f.sigma0 - f.sigma1 * a) / J
        A[col, row] = b
        A[col, col] = -a
    return LoopPlant(case.name, A, B)


def dense_grid(scenario: Scenario) -> tuple[InertiaCase, ...]:
    """``n x n`` points spanning the inertia box edge to edge (its vertices included)."""
    n = scenario.design.loop.grid_points
    (dmin, dmax), (lmin, lmax) = scenario.box.J_d_star, scenario.box.J_l
    return tuple(InertiaCase(f"box_{i + 1}_{j + 1}", float(d), float(l))
                 for i, d in enumerate(np.linspace(dmin, dmax, n))
                 for j, l in enumerate(np.linspace(lmin, lmax, n)))


def operating_points(scenario: Scenario) -> tuple[OperatingPoint, ...]:
    """At rest, and sliding at the manoeuvre's speed (the load's, the drive's through ``g_dl``)."""
    v = math.copysign(scenario.design.loop.manoeuvre_load_speed, scenario.reference)
    return (OperatingPoint(REST, (0.0, 0.0)),
            OperatingPoint(MANOEUVRE, (scenario.plant.transmission.g_dl * v, v)))


def loop_certificate(scenario: Scenario, design: Design) -> LoopCertificate:
    """Certify ``design``'s runtime law, as the scenario runs it, on the dense grid."""
    velocity = VelocitySource.ESTIMATED if scenario.effects.encoder_quantization else VelocitySource.EXACT
    observer = bristle_curves(scenario.plant) if scenario.design.bristle_observer == "lugre" else None
    points = dense_grid(scenario)
    ops = operating_points(scenario)
    plants = {op.name: [linearized_plant(scenario.plant, c, op.speeds) for c in points] for op in ops}
    return certify_loop(
        K=design.K, state_names=design.state_names, sample_time=design.sample_time,
        bristle_poles=design.bristle_poles,
        velocity=velocity,
        velocity_filter_time_constant=design.velocity_filter_time_constant,
        bristle_friction=observer, operating_points=ops, plants=plants,
        friction_free=[linearized_plant(scenario.plant, c, None) for c in points],
        min_decay_rate=scenario.design.loop.min_decay_rate)
