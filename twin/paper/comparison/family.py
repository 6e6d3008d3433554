"""The one-parameter family of each design: ``W_e`` free, every other weight common.

:func:`family_design_spec` is the scenario's ``[design]`` section holding the
family member ``W_e`` of a design, passed to the design pass as an argument
(:func:`twin.design.designs.design_one`; the scenario is never rewritten): ``W_x`` from the comparison settings
(``hinf`` adds ``W_x_friction`` on its bristle states), the common ``W_u``,
each design's own pole region (and ``robust_lq``'s initial covariance);
``hinf``'s law is ``comparison.bristle_feedback`` and
``comparison.friction_free_vertices`` (by default the structured law without
feedback of the bristle estimates, designed from no friction to the
linearized one: it cannot rely on cancelling the friction). The
input bound and the design-model torque check are off: the effort is set on
the nonlinear plants (:mod:`twin.paper.comparison.matching`), because the design
model's linearized friction overstates the torque a step needs 10-15 times.
``K`` is extracted ``comparison.backoff`` (1 %) off the LMI optimum, then,
with ``comparison.synthesis = "refined"`` (default), refined on the true
worst case of the design's own objective (:mod:`controllers.refined`).
"""

from __future__ import annotations

import dataclasses

from controllers.design import Design
from controllers.registry import controller_kind
from controllers.spec import DesignSpec, HinfSpec, LQSpec
from twin.design.designs import design_one
from twin.engine.scalar import run_closed_loop
from twin.runs.metrics import StepMetrics, trajectory_metrics
from twin.runs.trajectory import Trajectory
from twin.scenario import Scenario
from twin.scenario.parameters import InertiaCase


def family_spec(scenario: Scenario, name: str, W_e: float) -> HinfSpec | LQSpec:
    """The family member ``W_e`` of design ``name`` (its kind's ``family_spec``, :mod:`controllers.registry`)."""
    cmp = scenario.comparison
    return controller_kind(name).family_spec(
        scenario.design.spec_of(name), W_e=float(W_e), W_x=cmp.W_x, W_x_friction=cmp.W_x_friction, W_u=cmp.W_u,
        bristle_feedback=cmp.bristle_feedback, friction_free_vertices=cmp.friction_free_vertices,
        refine=cmp.synthesis == "refined")


def family_design_spec(scenario: Scenario, name: str, W_e: float, **options) -> DesignSpec:
    """The scenario's ``[design]`` with design ``name`` its family member ``W_e`` (``options``: more fields)."""
    return dataclasses.replace(scenario.design, torque_margin=0.0, linear_torque_check=False,
                               backoff=scenario.comparison.backoff, **options).with_spec(
        name, family_spec(scenario, name, W_e))


def family_design(scenario: Scenario, name: str, W_e: float, *, strict: bool = True,
                  certified: bool = True, **options) -> Design:
    """Design the family member ``W_e`` of ``name``, with both certificates unless ``certified=False``.

    ``options`` are further fields of the design specification (the front's ``partition_boxes``).
    """
    return design_one(scenario, name, spec=family_design_spec(scenario, name, W_e, **options), strict=strict,
                      certified=certified)


def effort_effects(scenario: Scenario):
    """The scenario's effects with exact angles: the runs that measure effort and the fronts.

    With the encoders' counts, a one-count change of an angle is a 0.39 rad/s
    spike of the backward-difference velocity, 0.05-0.09 N m of torque through
    the velocity gains: the peak would wobble by 5 % between neighbouring
    ``W_e`` (measured on ``hinf_backlash`` near ``W_e = 11``) and the map
    would not be monotone. Everything else (saturation, sampling, the
    mechanism) is the scenario's.
    """
    return dataclasses.replace(scenario.effects, encoder_quantization=False)


def step_run(scenario: Scenario, design: Design, plant_kind: str, case: InertiaCase, *,
             effects=None) -> tuple[Trajectory, StepMetrics]:
    """The scenario's step on ``plant_kind`` at ``case``: trajectory and metrics."""
    traj = run_closed_loop(scenario=scenario, design=design, plant_kind=plant_kind, case=case, effects=effects)
    return traj, trajectory_metrics(traj)
