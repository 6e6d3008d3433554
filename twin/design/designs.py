"""The controllers of a scenario: its design problem handed to ``controllers``, once per controller.

``controllers`` never imports ``twin``; this module is the bridge. The design
problem (:func:`twin.design.problem.design_problem`: the design model at the
vertices and on the grids, the loop's plants) is assembled in one pass and
handed as plain matrices and numbers to :func:`controllers.design.design`
and the loop certificate (:func:`twin.design.loop_models.certify`); a
:class:`controllers.errors.ControllerError` becomes a
:class:`~twin.errors.ParameterError` naming ``design.<name>`` (exit code 2 on
the command line).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable, Sequence

from controllers.augmentation import servo_model
from controllers.design import Design, design
from controllers.registry import default_names
from controllers.errors import DesignError, SpecError
from controllers.spec import DesignSpec
from twin.design.loop_models import add_margins, certify
from twin.design.problem import DesignProblem, design_problem
from twin.errors import ParameterError
from twin.scenario import Scenario


def solve(problem: DesignProblem, *, strict: bool = True, loop: bool = True, certified: bool = True) -> Design:
    """Synthesize and certify ``problem``'s controller (:func:`design_one` says what the flags do)."""
    name = problem.name
    try:
        d = design(name, **problem.synthesis_arguments(), strict=strict, certified=certified)
        return dataclasses.replace(d, loop_certificate=certify(problem.loop, d)) if loop and certified else d
    except DesignError as err:
        raise ParameterError(f"design.{name}", "specification",
                             f"a feasible, certifiable design ({err.reason})") from None
    except SpecError as err:
        raise ParameterError(f"design.{name}.{err.name}", err.value, err.expected) from None


def design_one(scenario: Scenario, name: str, *, spec: DesignSpec | None = None, strict: bool = True,
               loop: bool = True, certified: bool = True) -> Design:
    """Synthesize and certify one named controller for ``scenario`` under ``spec`` (default ``scenario.design``).

    The design carries both certificates: the design model's
    (:mod:`controllers.certificate`) and the loop that runs
    (:func:`twin.design.loop_models.certify`, on the dense grid).
    ``strict=False`` returns a design whose design-model certificate failed,
    with that certificate, instead of raising; ``loop=False`` leaves the loop
    certificate out (``None``), ``certified=False`` both certificates (the
    gains of a search that certifies only its result).

    Raises
    ------
    ParameterError
        ``design.<name>``: an infeasible or uncertifiable specification, or bad input.
    """
    return solve(design_problem(scenario, name, spec), strict=strict, loop=loop, certified=certified)


def dense_servo_models(scenario: Scenario, name: str) -> list:
    """The servo-augmented design models of ``name`` on the loop certificate's dense grid (the true worst case's points)."""
    return [servo_model(m) for m in design_problem(scenario, name).dense_grid]


def design_all(scenario: Scenario, names: Sequence[str] | None = None, *,
               on_design: Callable[[str, Design, float], None] | None = None) -> dict[str, Design]:
    """The registry's default controllers (or ``names``) for ``scenario``, in that order.

    The final designs: each loop certificate carries the loop's margins
    (:func:`twin.design.loop_models.add_margins`). ``on_design(name, design,
    seconds)`` is called after each design with the time it took (synthesis,
    certificates and margins), e.g. for a progress line.
    """
    designs = {}
    for name in default_names() if names is None else names:
        start = time.perf_counter()
        problem = design_problem(scenario, name)
        designs[name] = add_margins(problem.loop, solve(problem))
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
