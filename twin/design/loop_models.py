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
  radii, tests/design/test_loop_certificate.py): that check added nothing;
- sliding where the Stribeck slope is steepest (``|v| = v_s ((n-1)/n)^(1/n)``,
  0.014 rad/s at the load) the friction's negative damping makes the frozen
  loop unstable for every design (spectral radius 1.008: the stick-slip
  mechanism). Steady sliding at a constant reference is no equilibrium of the
  position loop, so a linearization there certifies nothing either way.

:func:`loop_models` builds these plants on a dense grid of the inertia box,
once, with the runtime law's settings (:class:`LoopModels`);
:func:`certify` certifies a design's runtime law on them
(:func:`controllers.loop_certificate.certify_loop`) and :func:`add_margins`
adds the loop's robustness margins (:mod:`controllers.margins`) to a final design.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from controllers.design import Design
from controllers.loop_certificate import LoopCertificate, LoopPlant, OperatingPoint, certify_loop, sliding_jacobian
from controllers.margins import loop_margins
from controllers.runtime import BristleCurve, VelocitySource
from controllers.spec import DesignSpec
from twin.design.bristle import bristle_curves
from twin.reduced.model import design_model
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


def dense_grid(scenario: Scenario, spec: DesignSpec | None = None) -> tuple[InertiaCase, ...]:
    """``n x n`` points spanning the inertia box edge to edge (its vertices included); ``n`` from ``spec.loop``."""
    n = (scenario.design if spec is None else spec).loop.grid_points
    (dmin, dmax), (lmin, lmax) = scenario.box.J_d_star, scenario.box.J_l
    return tuple(InertiaCase(f"box_{i + 1}_{j + 1}", float(d), float(l))
                 for i, d in enumerate(np.linspace(dmin, dmax, n))
                 for j, l in enumerate(np.linspace(lmin, lmax, n)))


def operating_points(scenario: Scenario) -> tuple[OperatingPoint, ...]:
    """Where the loop is certified: at rest (module docstring)."""
    return (OperatingPoint(REST, (0.0, 0.0)),)


@dataclass(frozen=True)
class LoopModels:
    """The loop that runs, for its certificate and margins: how the law runs and the plants it sees."""

    velocity: VelocitySource  # estimated from encoder counts, or exact
    bristle_friction: tuple[BristleCurve, BristleCurve] | None  # the LuGre observer's curves; None: eq. 22
    operating_points: tuple[OperatingPoint, ...]
    plants: Mapping[str, list[LoopPlant]]  # per operating point, the plant with its friction on the dense grid
    friction_free: list[LoopPlant]  # the plant without the friction on the dense grid
    min_decay_rate: float  # 1/s

    def law(self, design) -> dict:
        """``design``'s runtime law on these plants: the arguments of ``certify_loop`` and ``loop_margins``."""
        return dict(K=design.K, state_names=design.state_names, sample_time=design.sample_time,
                    bristle_poles=design.bristle_poles, velocity=self.velocity,
                    velocity_filter_time_constant=design.velocity_filter_time_constant,
                    bristle_friction=self.bristle_friction, operating_points=self.operating_points,
                    plants=self.plants, friction_free=self.friction_free)


def loop_models(scenario: Scenario, spec: DesignSpec | None = None) -> LoopModels:
    """The loop as ``scenario`` runs it, under the loop settings of ``spec`` (default ``scenario.design``)."""
    spec = scenario.design if spec is None else spec
    velocity = VelocitySource.ESTIMATED if scenario.effects.encoder_quantization else VelocitySource.EXACT
    points, ops = dense_grid(scenario, spec), operating_points(scenario)
    return LoopModels(
        velocity=velocity,
        bristle_friction=bristle_curves(scenario.plant) if spec.bristle_observer == "lugre" else None,
        operating_points=ops,
        plants={op.name: [linearized_plant(scenario.plant, c, op.speeds) for c in points] for op in ops},
        friction_free=[linearized_plant(scenario.plant, c, None) for c in points],
        min_decay_rate=spec.loop.min_decay_rate)


def certify(loop: LoopModels, design) -> LoopCertificate:
    """Certify ``design``'s runtime law on ``loop``'s plants."""
    return certify_loop(**loop.law(design), min_decay_rate=loop.min_decay_rate)


def add_margins(loop: LoopModels, design: Design) -> Design:
    """``design`` with its loop certificate carrying the loop's margins on ``loop``'s plants.

    At rest with the plant's friction (the pre-sliding spring) and without it
    (for a law that feeds back no bristle estimate, exactly the loop sliding at
    the step's speed: module docstring). The margins are part of the
    certificate's record: a design without a loop certificate is returned as it is.
    """
    if design.loop_certificate is None:
        return design
    return dataclasses.replace(design, loop_certificate=dataclasses.replace(
        design.loop_certificate, margins=loop_margins(**loop.law(design))))


def loop_certificate(scenario: Scenario, design) -> LoopCertificate:
    """Certify ``design``'s runtime law, as the scenario runs it, on the dense grid."""
    return certify(loop_models(scenario), design)


def with_margins(scenario: Scenario, design: Design) -> Design:
    """``design`` with the loop's margins on the dense grid, as the scenario runs it (:func:`add_margins`)."""
    return add_margins(loop_models(scenario), design)
