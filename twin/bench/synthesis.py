"""Synthesis bench: each controller's LMI design and certificate, first call and repeated; its loop's margins;
its refinement."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from controllers.registry import paper_names
from controllers.spec import DesignSpec
from twin.bench.timing import timed
from twin.design.designs import design_one
from twin.design.loop_models import with_margins
from twin.scenario import Scenario


@dataclass(frozen=True)
class SynthesisBench:
    """One controller's :func:`~twin.design.designs.design_one`: first call and repeated (s)."""

    controller: str
    first_s: float  # the first call in this process (wall: synthesis + certificate)
    repeated_s: float  # best of the repeated calls
    synthesis_s: float  # Design.synthesis_time of the best repeated call (scaling, LMI solve, residual)
    certificate_s: float  # repeated_s - synthesis_s: the certificate and the bookkeeping
    solver_iterations: int  # Clarabel's iterations
    margins_s: float  # the loop's margins on the dense grid (with_margins), best of two calls (one: quick)
    refinement_s: float  # the refined design (refine = true): refinement and its partitioned certificate
    refined_tightness: float  # its certified bound / true worst case on the vertices and the dense grid


def _refined(spec: DesignSpec) -> DesignSpec:
    """``spec`` with every design refined (the design-model torque check off: refinement may spend more)."""
    return dataclasses.replace(spec, torque_margin=0.0, linear_torque_check=False,
                               **{n: dataclasses.replace(getattr(spec, n), refine=True) for n in paper_names()})


def _refinement(scenario: Scenario, name: str, spec: DesignSpec) -> dict:
    r = design_one(scenario, name, spec=spec, loop=False).synthesis_record
    return {"refinement_s": r.refinement_time_s, "refined_tightness": r.tightness}


def bench_synthesis(scenario: Scenario, *, repeats: int) -> tuple[tuple[SynthesisBench, ...], dict]:
    """Each of the paper's LMI designs (:func:`controllers.registry.paper_names`): first call, then ``repeats`` more.

    Returns the measurements and the designs (of the last call), keyed by name.
    """
    out, designs = [], {}
    refined = _refined(scenario.design)
    for name in paper_names():
        first, design = timed(lambda: design_one(scenario, name))
        best, best_design = math.inf, design
        for _ in range(repeats):
            seconds, design = timed(lambda: design_one(scenario, name))
            if seconds < best:
                best, best_design = seconds, design
        out.append(SynthesisBench(controller=name, first_s=first, repeated_s=best,
                                  synthesis_s=best_design.synthesis_time,
                                  certificate_s=best - best_design.synthesis_time,
                                  solver_iterations=int(best_design.solver.iterations),
                                  margins_s=min(timed(lambda: with_margins(scenario, design))[0]
                                                for _ in range(min(2, repeats))),
                                  **_refinement(scenario, name, refined)))
        designs[name] = design
    return tuple(out), designs
