"""The controllers of a scenario (:mod:`controllers.registry`): build the design-model matrices, call ``controllers``.

``controllers`` never imports ``twin``; this module is the bridge. It builds
the design model (:func:`twin.reduced.model.design_model`) at the four
vertices of the inertia box and on an interior grid (for the certificate),
hands plain matrices and numbers to :func:`controllers.design.design`, and
turns a :class:`controllers.errors.ControllerError` into a
:class:`~twin.errors.ParameterError` naming ``design.<name>`` (exit code 2 on
the command line).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable, Sequence

from controllers.augmentation import DesignModel
from controllers.design import Design, design
from controllers.errors import DesignError, SpecError
from controllers.registry import controller_kind, controller_names, default_names
from twin.errors import ParameterError
from twin.reduced.model import LinearModel, design_model
from twin.runs.loop_models import dense_grid, loop_certificate, with_margins
from twin.scenario import Scenario
from twin.scenario.parameters import InertiaCase


def grid_cases(scenario: Scenario) -> tuple[InertiaCase, ...]:
    """Interior grid of the inertia box: ``grid_points`` per axis at ``(k + 1)/(grid_points + 1)``."""
    k = scenario.design.grid_points
    (dmin, dmax), (lmin, lmax) = scenario.box.J_d_star, scenario.box.J_l
    fractions = [(i + 1) / (k + 1) for i in range(k)]
    return tuple(InertiaCase(f"grid_{i + 1}_{j + 1}", dmin + a * (dmax - dmin), lmin + b * (lmax - lmin))
                 for i, a in enumerate(fractions) for j, b in enumerate(fractions))


def _model(m: LinearModel) -> DesignModel:
    return DesignModel(A=m.A, B1=m.B1, B2=m.B2, C=m.C)


def design_one(scenario: Scenario, name: str, *, strict: bool = True, loop: bool = True,
               certified: bool = True) -> Design:
    """Synthesize and certify one named controller for ``scenario``.

    The design carries both certificates: the design model's
    (:mod:`controllers.certificate`) and the loop that runs
    (:func:`twin.runs.loop_models.loop_certificate`, on the dense grid).
    ``strict=False`` returns a design whose design-model certificate failed,
    with that certificate, instead of raising; ``loop=False`` leaves the loop
    certificate out (``None``), ``certified=False`` both certificates (the
    gains of a search that certifies only its result).

    Raises
    ------
    ParameterError
        ``design.<name>``: an infeasible or uncertifiable specification, or bad input.
    """
    if name not in controller_names():
        raise ParameterError("design", name, "one of " + ", ".join(controller_names()))
    plant, friction = scenario.plant, controller_kind(name).friction_states
    vertices = scenario.box.vertices()
    grid = grid_cases(scenario)

    def models(cases):
        return [_model(design_model(plant, c.J_d_star, c.J_l, friction_states=friction)) for c in cases]

    try:
        d = design(
            name, vertices=models(vertices), grid=models(grid), spec=scenario.design,
            sample_time=scenario.control_period, torque_limit=plant.torque_limit,
            reference=scenario.reference, encoder_resolution=plant.encoder_resolution,
            bristle_poles=(plant.linearization_gain_drive, plant.linearization_gain_load) if friction else None,
            vertex_names=[c.name for c in vertices], grid_names=[c.name for c in grid],
            friction_free=[_model(design_model(plant, c.J_d_star, c.J_l, friction_states=False))
                           for c in vertices] if friction else None, strict=strict, certified=certified,
            dense_grid=models(dense_grid(scenario)))
        return dataclasses.replace(d, loop_certificate=loop_certificate(scenario, d)) if loop and certified else d
    except DesignError as err:
        raise ParameterError(f"design.{name}", "specification",
                             f"a feasible, certifiable design ({err.reason})") from None
    except SpecError as err:
        raise ParameterError(f"design.{name}.{err.name}", err.value, err.expected) from None


def dense_servo_models(scenario: Scenario, name: str) -> list:
    """The servo-augmented design models of ``name`` on the loop certificate's dense grid (the true worst case's points)."""
    from controllers.augmentation import servo_model

    friction = controller_kind(name).friction_states
    return [servo_model(_model(design_model(scenario.plant, c.J_d_star, c.J_l, friction_states=friction)))
            for c in dense_grid(scenario)]


def design_all(scenario: Scenario, names: Sequence[str] | None = None, *,
               on_design: Callable[[str, Design, float], None] | None = None) -> dict[str, Design]:
    """The registry's default controllers (or ``names``) for ``scenario``, in that order.

    The final designs: each loop certificate carries the loop's margins
    (:func:`twin.runs.loop_models.with_margins`). ``on_design(name, design,
    seconds)`` is called after each design with the time it took (synthesis,
    certificates and margins), e.g. for a progress line.
    """
    designs = {}
    for name in default_names() if names is None else names:
        start = time.perf_counter()
        designs[name] = with_margins(scenario, design_one(scenario, name))
        if on_design is not None:
            on_design(name, designs[name], time.perf_counter() - start)
    return designs


def _finite_json(value):
    """``value`` with non-finite floats as the strings ``"inf"``, ``"-inf"``, ``"nan"`` (strict JSON)."""
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, dict):
        return {k: _finite_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_json(v) for v in value]
    return value


def controllers_json(designs: dict[str, Design]) -> bytes:
    """The ``controllers.json`` payload: one entry per design (:meth:`Design.to_dict`), strict JSON."""
    data = {name: _finite_json(d.to_dict()) for name, d in designs.items()}
    return (json.dumps(data, indent=1, allow_nan=False) + "\n").encode()
