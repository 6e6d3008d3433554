"""A scenario's design problem for one controller, assembled in one pass.

Everything ``controllers`` needs to synthesize a controller and certify it,
built once from the scenario and the design's specification: the design model
(:func:`twin.reduced.model.design_model`) at the four vertices of the inertia
box, on the interior grid (the design-model certificate) and on the dense grid
(the true worst case), the friction-free vertices of a friction design, the
sample time, the torque limit, the reference and the encoder resolution, and
the loop that runs (:class:`twin.design.loop_models.LoopModels`: the plants the
loop certificate linearizes, the bristle curves of the observer).

The specification is an argument (:class:`~controllers.spec.DesignSpec`,
default the scenario's ``[design]``): a study that designs with other weights
(the comparison's family, a tracking weight ``W_e`` swept) passes them here and
never writes them into the scenario.
"""

from __future__ import annotations

from dataclasses import dataclass

from controllers.augmentation import DesignModel
from controllers.registry import controller_kind, controller_names
from controllers.spec import DesignSpec
from twin.design.loop_models import LoopModels, dense_grid, loop_models
from twin.errors import ParameterError
from twin.reduced.model import LinearModel, design_model
from twin.scenario import Scenario
from twin.scenario.parameters import InertiaCase, PlantParams


def grid_cases(scenario: Scenario, spec: DesignSpec | None = None) -> tuple[InertiaCase, ...]:
    """Interior grid of the inertia box: ``grid_points`` per axis at ``(k + 1)/(grid_points + 1)``."""
    k = (scenario.design if spec is None else spec).grid_points
    (dmin, dmax), (lmin, lmax) = scenario.box.J_d_star, scenario.box.J_l
    fractions = [(i + 1) / (k + 1) for i in range(k)]
    return tuple(InertiaCase(f"grid_{i + 1}_{j + 1}", dmin + a * (dmax - dmin), lmin + b * (lmax - lmin))
                 for i, a in enumerate(fractions) for j, b in enumerate(fractions))


def _model(m: LinearModel) -> DesignModel:
    return DesignModel(A=m.A, B1=m.B1, B2=m.B2, C=m.C)


def design_models(plant: PlantParams, cases, *, friction: bool) -> list[DesignModel]:
    """The design model at each of ``cases`` (with the bristle states if ``friction``)."""
    return [_model(design_model(plant, c.J_d_star, c.J_l, friction_states=friction)) for c in cases]


@dataclass(frozen=True)
class DesignProblem:
    """One controller's synthesis and certificates: plain matrices and numbers for ``controllers``."""

    name: str
    spec: DesignSpec
    vertices: list[DesignModel]
    vertex_names: list[str]
    grid: list[DesignModel]
    grid_names: list[str]
    dense_grid: list[DesignModel]  # the loop certificate's dense grid (the true worst case's points)
    friction_free: list[DesignModel] | None  # a friction design's vertices without the bristle states
    bristle_poles: tuple[float, float] | None  # 1/s, a friction design's linearization gains
    sample_time: float  # s
    torque_limit: float  # N m
    reference: float  # rad
    encoder_resolution: float  # rad per count
    loop: LoopModels

    def synthesis_arguments(self) -> dict:
        """The keyword arguments of :func:`controllers.design.design` (``strict``, ``certified`` aside)."""
        return dict(vertices=self.vertices, grid=self.grid, spec=self.spec, sample_time=self.sample_time,
                    torque_limit=self.torque_limit, reference=self.reference,
                    encoder_resolution=self.encoder_resolution, bristle_poles=self.bristle_poles,
                    vertex_names=self.vertex_names, grid_names=self.grid_names,
                    friction_free=self.friction_free, dense_grid=self.dense_grid)


def design_problem(scenario: Scenario, name: str, spec: DesignSpec | None = None) -> DesignProblem:
    """The design problem of controller ``name`` for ``scenario`` under ``spec`` (default ``scenario.design``).

    Raises
    ------
    ParameterError
        ``design``: ``name`` is not a registered controller (:mod:`controllers.registry`).
    """
    if name not in controller_names():
        raise ParameterError("design", name, "one of " + ", ".join(controller_names()))
    spec = scenario.design if spec is None else spec
    plant, friction = scenario.plant, controller_kind(name).friction_states
    vertices, grid = scenario.box.vertices(), grid_cases(scenario, spec)
    return DesignProblem(
        name=name, spec=spec,
        vertices=design_models(plant, vertices, friction=friction), vertex_names=[c.name for c in vertices],
        grid=design_models(plant, grid, friction=friction), grid_names=[c.name for c in grid],
        dense_grid=design_models(plant, dense_grid(scenario, spec), friction=friction),
        friction_free=design_models(plant, vertices, friction=False) if friction else None,
        bristle_poles=(plant.linearization_gain_drive, plant.linearization_gain_load) if friction else None,
        sample_time=scenario.control_period, torque_limit=plant.torque_limit, reference=scenario.reference,
        encoder_resolution=plant.encoder_resolution, loop=loop_models(scenario, spec))
