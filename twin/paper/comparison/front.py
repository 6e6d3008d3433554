"""Trade-off fronts and the backlash sensitivity of the matched designs.

**Front.** For each design, its family swept over ``front_points`` values of
``W_e`` spaced geometrically from ``front_span[0]`` to ``front_span[1]`` times
the matched ``W_e`` (gentle to saturating), plus the matched point. Each point
is designed and certified (the design model's certificate and the loop that
runs); a point whose certificate fails is run and shown as ``uncertified``
with the first failure, a point the LMIs cannot give is shown as
``infeasible``, a run that diverges as ``diverged``: none is dropped. Each is
run on the twin at the paper's case and at the design's worst vertex (the
vertex where the matched design's IAE is largest), with the scenario's
effects but exact angles, like the effort matching
(:func:`~twin.paper.comparison.family.effort_effects`): the peak torque on the
front is the effort the budget is set on. Each run's
:class:`~twin.paper.comparison.effort.Effort` (peak, ``integral tau^2 dt``,
samples at the limit) is kept: a point whose run reaches the torque limit is
*saturated* there, and its peak measures no effort. A refined point's bound is
certified on the whole box alone (:data:`FRONT_PARTITION_BOXES`: the front
reports its status, not its bound; the partition that makes the matched
designs' bound tight costs up to 13 dilated solves a point).

**Backlash sensitivity.** The matched design on the twin at the paper's case
with the backlash against the same twin with the backlash closed (the slack hinge
engaged, ``physical_backlash = false``): the IAE increase (rad s and %) and
the RMS and largest load-angle deviation the backlash causes.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from controllers.design import Design
from twin.errors import ParameterError
from twin.paper.comparison.effort import Effort, run_effort
from twin.design.design_set import design_checks
from twin.errors import RunDiverged
from twin.paper.comparison.family import effort_effects, family_design, step_run
from twin.runs.metrics import StepMetrics
from twin.runs.trajectory import Trajectory
from twin.scenario import Scenario
from twin.scenario.parameters import InertiaCase

CERTIFIED, UNCERTIFIED, INFEASIBLE, DIVERGED = "certified", "uncertified", "infeasible", "diverged"

FRONT_PARTITION_BOXES = 1  # a front point's refined bound: the whole box, no partition (module docstring)


def front_weights(scenario: Scenario, W_e: float) -> tuple[float, ...]:
    """The front's ``W_e`` values (the matched one included), increasing."""
    cmp = scenario.comparison
    lo, hi = cmp.front_span
    values = {float(v) for v in W_e * np.geomspace(lo, hi, cmp.front_points)} | {float(W_e)}
    return tuple(sorted(values))


@dataclass(frozen=True)
class FrontPoint:
    """One point of a design's front."""

    W_e: float
    matched: bool
    status: str  # certified, uncertified, infeasible, diverged
    reason: str | None  # why not certified / infeasible / diverged
    relies_on_friction: bool | None
    paper_case: StepMetrics | None
    worst_vertex: StepMetrics | None
    paper_case_effort: Effort | None = None
    worst_vertex_effort: Effort | None = None

    def to_dict(self) -> dict:
        efforts = {"paper_case": self.paper_case_effort, "worst_vertex": self.worst_vertex_effort}
        return {"W_e": self.W_e, "matched": self.matched, "status": self.status, "reason": self.reason,
                "certified": self.status == CERTIFIED, "relies_on_friction": self.relies_on_friction,
                "saturated": {k: None if e is None else e.saturated for k, e in efforts.items()},
                "metrics": {"paper_case": None if self.paper_case is None else self.paper_case.to_dict(),
                            "worst_vertex": None if self.worst_vertex is None else self.worst_vertex.to_dict()},
                "effort": {k: None if e is None else e.to_dict() for k, e in efforts.items()}}


def certificate_status(design: Design) -> tuple[str, str | None]:
    """``(status, reason)`` of a design from all its certificates (:func:`twin.design.design_set.design_checks`)."""
    failed = [c for c in design_checks(design) if c.holds is not True]
    return (CERTIFIED, None) if not failed else (UNCERTIFIED, failed[0].line)


def front_point_task(scenario: Scenario, name: str, W_e: float, matched: float,
                     cases: tuple[InertiaCase, InertiaCase]) -> FrontPoint:
    """Design, certify and run one front point (a task for any executor)."""
    try:
        design = family_design(scenario, name, W_e, strict=False, partition_boxes=FRONT_PARTITION_BOXES)
    except ParameterError as err:
        return FrontPoint(W_e, W_e == matched, INFEASIBLE, err.expected, None, None, None)
    status, reason = certificate_status(design)
    metrics, efforts = [], []
    for case in cases:
        try:
            traj, m = step_run(scenario, design, "twin", case, effects=effort_effects(scenario))
        except RunDiverged as err:
            return FrontPoint(W_e, W_e == matched, DIVERGED, str(err), None, None, None)
        metrics.append(m)
        efforts.append(run_effort(traj, scenario.plant.torque_limit))
    relies = None if design.loop_certificate is None else design.loop_certificate.relies_on_friction
    return FrontPoint(W_e, W_e == matched, status, reason, relies, metrics[0], metrics[1], efforts[0], efforts[1])


@dataclass(frozen=True)
class BacklashSensitivity:
    """What the backlash costs a design on the twin at the paper's case (module docstring)."""

    iae_with_backlash: float  # rad s
    iae_backlash_closed: float  # rad s
    rms_deviation_rad: float  # RMS of theta_l(backlash) - theta_l(closed)
    max_deviation_rad: float

    @property
    def iae_increase(self) -> float:
        return self.iae_with_backlash - self.iae_backlash_closed

    @property
    def iae_increase_pct(self) -> float:
        return 100.0 * self.iae_increase / self.iae_backlash_closed if self.iae_backlash_closed > 0 else math.inf

    def to_dict(self) -> dict:
        return {"iae_with_backlash": self.iae_with_backlash, "iae_backlash_closed": self.iae_backlash_closed,
                "iae_increase": self.iae_increase, "iae_increase_pct": self.iae_increase_pct,
                "rms_deviation_rad": self.rms_deviation_rad, "max_deviation_rad": self.max_deviation_rad}


def backlash_sensitivity(with_backlash: Trajectory, backlash_closed: Trajectory, *, iae_with_backlash: float,
                         iae_backlash_closed: float) -> BacklashSensitivity:
    """The sensitivity from the two runs (same sample instants)."""
    d = np.asarray(with_backlash.theta_l) - np.asarray(backlash_closed.theta_l)
    return BacklashSensitivity(iae_with_backlash=float(iae_with_backlash), iae_backlash_closed=float(iae_backlash_closed),
                               rms_deviation_rad=float(np.sqrt(np.mean(d * d))),
                               max_deviation_rad=float(np.abs(d).max()))


def case_run_task(scenario: Scenario, design: Design, case: InertiaCase, backlash_closed: bool = False,
                  exact_angles: bool = False) -> tuple[Trajectory, StepMetrics]:
    """The matched design's step on the twin at ``case`` (a task for any executor).

    ``backlash_closed``: the backlash's slack hinge engaged; ``exact_angles``: no
    encoder counts (:func:`~twin.paper.comparison.family.effort_effects`, the fronts' runs).
    """
    effects = effort_effects(scenario) if exact_angles else scenario.effects
    if backlash_closed:
        effects = dataclasses.replace(effects, physical_backlash=False)
    return step_run(scenario, design, "twin", case, effects=effects)
