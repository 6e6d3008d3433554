"""The plant linearized where the loop runs, for the certificate of the runtime loop and its margins.

The design model (:func:`twin.reduced.model.design_model`) carries the paper's
linearization of the LuGre friction at its mean speeds (eq. 22-23). The loop
that runs sees the friction linearized elsewhere. Per disc, at steady sliding
at ``v0`` (``z0 = sgn(v0) g(v0) / sigma0``; ``z0 = 0`` at rest), the Jacobian
of eq. 18 ``z' = v - sigma0 |v| z / g(v)`` is::

    dz' = b dv - a dz,   a = sigma0 |v0| / g(v0),   b = |v0| g'(v0) / g(v0)

(at rest ``a = 0``, ``b = 1``: ``z' = v``, the pre-sliding bristle spring), and
the friction torque ``sigma0 z + sigma1 z'`` becomes ``(sigma0 - sigma1 a) dz
+ sigma1 b dv``. The paper's eq. 22 is this with ``b = 1`` and ``a = sigma0
|v_avg| / F_c``.

The certificate linearizes at rest, the equilibrium the position loop
converges to, and nowhere else:

- sliding at the step's speed (6 rad/s at the drive, 1.5 rad/s at the load)
  the Stribeck slope ``g'`` is zero to machine precision: the bristles
  decouple and the loop is the friction-free one exactly (equal spectral
  radii, tests/controllers/test_loop_certificate.py): that check added nothing;
- sliding where the Stribeck slope is steepest (``|v| = v_s ((n-1)/n)^(1/n)``,
  0.014 rad/s at the load) the friction's negative damping makes the frozen
  loop unstable for every design (spectral radius 1.008: the stick-slip
  mechanism). Steady sliding at a constant reference is no equilibrium of the
  position loop, so a linearization there certifies nothing either way.

:func:`loop_certificate` builds these plants on a dense grid of the inertia
box and certifies a design's runtime law on them
(:func:`controllers.loop_certificate.certify_loop`); :func:`with_margins` adds
the loop's robustness margins (:mod:`controllers.margins`) to a final design.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from controllers.design import Design
from controllers.loop_certificate import LoopCertificate, LoopPlant, OperatingPoint, certify_loop, sliding_jacobian
from controllers.margins import loop_margins
from controllers.runtime import VelocitySource
from twin.reduced.model import design_model
from twin.runs.closed_loop import bristle_curves
from twin.scenario import Scenario
from twin.scenario.parameters import InertiaCase, PlantParams

REST = "rest"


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
    """Where the loop is certified: at rest (module docstring)."""
    return (OperatingPoint(REST, (0.0, 0.0)),)


def _runtime_law(scenario: Scenario, design: Design) -> dict:
    """The runtime law as the scenario runs it and the plants at every operating point of the dense grid."""
    velocity = VelocitySource.ESTIMATED if scenario.effects.encoder_quantization else VelocitySource.EXACT
    points, ops = dense_grid(scenario), operating_points(scenario)
    return dict(K=design.K, state_names=design.state_names, sample_time=design.sample_time,
                bristle_poles=design.bristle_poles, velocity=velocity,
                velocity_filter_time_constant=design.velocity_filter_time_constant,
                bristle_friction=(bristle_curves(scenario.plant) if scenario.design.bristle_observer == "lugre"
                                  else None),
                operating_points=ops,
                plants={op.name: [linearized_plant(scenario.plant, c, op.speeds) for c in points] for op in ops})


def _friction_free(scenario: Scenario) -> list[LoopPlant]:
    return [linearized_plant(scenario.plant, c, None) for c in dense_grid(scenario)]


def loop_certificate(scenario: Scenario, design: Design) -> LoopCertificate:
    """Certify ``design``'s runtime law, as the scenario runs it, on the dense grid."""
    return certify_loop(**_runtime_law(scenario, design), friction_free=_friction_free(scenario),
                        min_decay_rate=scenario.design.loop.min_decay_rate)


def with_margins(scenario: Scenario, design: Design) -> Design:
    """``design`` with its loop certificate carrying the loop's margins on the dense grid.

    At rest with the plant's friction (the pre-sliding spring) and without it
    (for a law that feeds back no bristle estimate, exactly the loop sliding at
    the step's speed: module docstring). The margins are part of the
    certificate's record: a design without a loop certificate is returned as it is.
    """
    if design.loop_certificate is None:
        return design
    return dataclasses.replace(design, loop_certificate=dataclasses.replace(
        design.loop_certificate, margins=loop_margins(**_runtime_law(scenario, design),
                                                      friction_free=_friction_free(scenario))))
