"""The synthesis options applied after the paper's common-``X`` LMI, and the bound of the final gain.

A design's spec selects (:class:`~controllers.spec.HinfSpec`,
:class:`~controllers.spec.LQSpec`):

- ``lyapunov = "common"``: the paper's synthesis, one Lyapunov matrix for
  the whole polytope; the gain and bound are the LMI's.
- ``lyapunov = "vertex"``: from the common-``X`` gain, the dilated LMIs with
  one Lyapunov matrix per vertex (:func:`controllers.vertex_lmi.vertex_synthesis`);
  the bound is certified over the whole polytope by those LMIs.
- ``refine = true``: from the LMI gain (either option), the true worst case
  over the vertices and the dense grid is minimized
  (:func:`controllers.refinement.refine`); the refined gain's bound is
  certified by the dilated LMIs on a partition of the box refined until the
  bound is within :data:`PARTITION_GOAL` of the true worst case or
  :data:`MAX_BOXES` sub-boxes were analysed (:func:`controllers.vertex_lmi.box_analysis`).
  A refined gain whose certificate cannot be computed (a sub-box's LMIs
  infeasible or not solved to optimality) is refused: the LMI gain and its
  bound are kept, and the record says the refinement was not accepted.

:class:`SynthesisRecord` keeps both ends for the report: the LMI gain's
bound and true worst case, the final gain's, and their ratio (the tightness).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.augmentation import PerformanceOutput, ServoModel
from controllers.errors import DesignError
from controllers.lti import hinf_norm
from controllers.refinement import lq_value_and_gradient, refine
from controllers.robust_lq import _cost_scale
from controllers.sampled_objective import HeldPoint, sampled_hinf_value, sampled_lq_value_and_gradient
from controllers.scaling import Scaling
from controllers.spec import OBJECTIVE_LOOPS, HinfSpec, LQSpec, PoleRegion
from controllers.vertex_lmi import Problem, box_analysis, vertex_synthesis

PARTITION_GOAL = 1.05  # the partition stops refining once the bound is within this factor of the true worst case
MAX_BOXES = 13  # sub-boxes the refined gain's certificate may analyse (1 + 4 + 4 + 4): DesignSpec.partition_boxes


@dataclass(frozen=True)
class SynthesisRecord:
    """What the synthesis options did to one design: bounds and true worst cases, before and after.

    ``lmi_bound`` is the bound of the LMI gain (the common-``X`` or the
    vertex-dependent synthesis), ``lmi_worst`` that gain's true worst case on
    the points (vertices and dense grid) of the continuous-time design model
    (what a bound is about); ``bound`` and ``worst`` the same for the final
    gain (refined or not), ``tightness = bound / worst``.
    ``lmi_objective_worst`` and ``objective_worst``: the true worst cases of
    the design's objective on the loop ``objective_loop`` names (the
    refinement's objective: it never ends above its start).
    ``boxes`` sub-boxes certified the final bound (0: the LMI's own bound).
    """

    lyapunov: str
    refined: bool
    objective: str  # "hinf_norm" or "lq_cost"
    objective_loop: str  # "sampled" or "continuous": the loop of objective_worst, the refinement's objective
    lmi_bound: float
    lmi_worst: float
    bound: float
    worst: float
    lmi_objective_worst: float
    objective_worst: float
    points: int
    boxes: int
    refinement_accepted: bool
    refinement_iterations: int
    lmi_time_s: float
    refinement_time_s: float

    @property
    def tightness(self) -> float:
        """``bound / worst``: 1 is exact, larger is the LMI's conservatism on this gain."""
        return self.bound / self.worst

    def to_dict(self) -> dict:
        """JSON-ready (the wall times left out: a file must not change between runs)."""
        return {"lyapunov": self.lyapunov, "refined": self.refined, "objective": self.objective,
                "objective_loop": self.objective_loop,
                "lmi_bound": self.lmi_bound, "lmi_true_worst_case": self.lmi_worst,
                "certified_bound": self.bound, "true_worst_case": self.worst, "tightness": self.tightness,
                "lmi_objective_worst_case": self.lmi_objective_worst,
                "objective_worst_case": self.objective_worst,
                "points": self.points, "partition_boxes": self.boxes,
                "refinement_accepted": self.refinement_accepted,
                "refinement_iterations": self.refinement_iterations}


def _problem_kwargs(spec, output, scaling, sample_time, fed_back, vertices):
    kw = dict(output=output, scaling=scaling, region=spec.region, sample_time=sample_time, fed_back=fed_back)
    if isinstance(spec, LQSpec):
        F = np.diag(np.sqrt(np.asarray(spec.initial_covariance, dtype=float)))
        kw.update(initial_covariance=spec.initial_covariance, cost_normalization=_cost_scale(vertices, output, F))
    return kw


def worst_case(points: Sequence[ServoModel], output: PerformanceOutput, K: np.ndarray,
               initial_covariance: Sequence[float] | None = None, *, loop: str = "continuous",
               sample_time: float | None = None) -> float:
    """The true worst case of ``K`` over ``points``: H-infinity norm, or LQ cost with ``initial_covariance``.

    ``loop = "continuous"``: of the continuous-time design model; ``"sampled"``:
    of the loop sampled at ``sample_time`` with the torque held
    (:mod:`controllers.sampled_objective`).
    """
    K = np.atleast_2d(K)
    S = None if initial_covariance is None else np.diag(np.asarray(initial_covariance, dtype=float))
    if loop == "sampled":
        held = [HeldPoint.of(m, output, sample_time) for m in points]
        if S is None:
            return max(sampled_hinf_value(p, output, K) for p in held)
        return max(sampled_lq_value_and_gradient(p, K, S)[0] for p in held)
    if loop != "continuous":
        raise ValueError(f"loop {loop!r}: one of {', '.join(OBJECTIVE_LOOPS)}")
    if S is None:
        return max(hinf_norm(m.A + m.B2 @ K, m.B1, output.C2 + output.D2 @ K) for m in points)
    return max(lq_value_and_gradient(m, output, K, S)[0] for m in points)


def apply_options(*, spec: HinfSpec | LQSpec, vertices: Sequence[ServoModel], dense: Sequence[ServoModel],
                  output: PerformanceOutput, K: np.ndarray, bound: float, scaling: Scaling, sample_time: float,
                  fed_back: Sequence[bool] | None, margin: float, tolerance: float, design: str,
                  certified: bool = True, max_boxes: int = MAX_BOXES) -> tuple[np.ndarray, float, SynthesisRecord]:
    """The final gain and its certified bound, from the common-``X`` LMI's ``K`` and ``bound``.

    ``dense`` are the grid points (with the vertices they are the points of
    the true worst case). ``certified=False`` (a search's gain) skips the
    partitioned certificate of a refined gain: its bound is then ``nan``.
    """
    lq = isinstance(spec, LQSpec)
    cov = spec.initial_covariance if lq else None
    kw = _problem_kwargs(spec, output, scaling, sample_time, fed_back, vertices)
    t0 = time.perf_counter()
    if spec.lyapunov == "vertex":
        vb = vertex_synthesis(Problem.scaled(vertices=vertices, **kw), K, margin=margin, tolerance=tolerance,
                              design=design)
        K, bound = vb.K, vb.bound
    lmi_time = time.perf_counter() - t0
    points = [*vertices, *dense]
    K = np.atleast_2d(np.asarray(K, dtype=float))
    lmi_bound = bound
    t1 = time.perf_counter()
    loop = spec.objective_loop
    lmi_worst = worst = worst_case(points, output, K, cov)
    if spec.refine:
        t_call = time.perf_counter()
        r = refine(points=points, n_vertices=len(vertices), output=output, K0=K, scaling=scaling,
                   region=spec.region, sample_time=sample_time, fed_back=fed_back, initial_covariance=cov,
                   loop=loop)
        reused = r.seconds - (time.perf_counter() - t_call)  # > 0: handed back from the memo, at its own time
        lmi_objective, objective, accepted, its = r.start_worst, r.worst, r.accepted, r.iterations
        boxes = 0
        if r.accepted:
            refined_worst = worst_case(points, output, r.K, cov)
        if r.accepted and certified:
            try:
                bound, _, boxes = box_analysis(vertices, r.K, goal=PARTITION_GOAL * refined_worst,
                                               max_boxes=max_boxes, margin=margin, tolerance=tolerance,
                                               design=design, **{**kw, "region": PoleRegion.none()})
                K, worst = r.K, refined_worst
            except DesignError:  # not certified: the refinement is refused, the LMI gain kept
                accepted, objective = False, lmi_objective
        elif r.accepted:
            K, bound, worst = r.K, math.nan, refined_worst
    else:
        lmi_objective = objective = (worst if loop == "continuous" else
                                     worst_case(points, output, K, cov, loop=loop, sample_time=sample_time))
        accepted, its, boxes = False, 0, 0
        reused = 0.0
    record = SynthesisRecord(
        lyapunov=spec.lyapunov, refined=spec.refine, objective="lq_cost" if lq else "hinf_norm",
        objective_loop=loop, lmi_objective_worst=lmi_objective, objective_worst=objective,
        lmi_bound=lmi_bound, lmi_worst=lmi_worst, bound=bound, worst=worst, points=len(points), boxes=boxes,
        refinement_accepted=accepted, refinement_iterations=its, lmi_time_s=lmi_time,
        refinement_time_s=time.perf_counter() - t1 + max(reused, 0.0))
    return K, bound, record
