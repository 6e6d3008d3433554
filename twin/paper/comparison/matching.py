"""Effort matching: tune each design's ``W_e`` so that the paper's step peaks at the torque budget.

The map ``W_e -> peak torque`` of the paper's step at the paper's case is
evaluated on the *nonlinear* plants (dead zone, LuGre, saturation, the
sampled runtime law), never on the linearized design model:

1. **Root search on the nonlinear reduced model** (cheap: the first
   ``tuning_horizon`` seconds of the step, where the peak is; it comes within
   0.15 s for every design, measured): a crossing of the budget is bracketed
   and closed in on (:func:`twin.paper.comparison.budget_search.budget_crossing`)
   until the peak is within ``tolerance`` of the budget. The map need not be
   monotone (a refined family is one local optimum per member: on a calibrated
   scenario ``hinf`` peaks at 0.4482 N m at ``W_e`` 16.48 and 0.4377 N m at
   17.22): the search finds *a* ``W_e`` at the budget, not the unique one. If
   no crossing can be bracketed within ``W_e_bounds``, the budget is not
   reachable: the error names the design and the best reachable torque.
2. **Confirmation on the twin**: the reduced model's ``W_e`` is run on the
   twin; while the twin's peak is more than ``twin_tolerance`` off the budget,
   ``W_e`` is corrected by a secant step with the slope of the reduced
   model's widest secant across the budget (at most ``twin_confirmations``
   twin runs of the whole duration, so a later peak would show there). The
   design is accepted only within ``acceptance`` of the budget on the twin:
   what "matched" promises is a twin peak equal to the budget within the
   acceptance.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from controllers.design import Design
from twin.errors import ParameterError
from twin.paper.comparison.budget_search import matched_point
from twin.paper.comparison.family import effort_effects, family_design, step_run
from twin.runs.metrics import StepMetrics
from twin.runs.trajectory import Trajectory
from twin.scenario import Scenario

@dataclass(frozen=True)
class Evaluation:
    """One point of the map ``W_e -> peak torque``."""

    W_e: float
    plant_kind: str  # "reduced" or "twin"
    peak_torque_nm: float

    def to_dict(self) -> dict:
        return {"W_e": self.W_e, "plant_kind": self.plant_kind, "peak_torque_nm": self.peak_torque_nm}


@dataclass(frozen=True, eq=False)
class MatchedDesign:
    """A design tuned to the budget, with its evidence."""

    name: str
    W_e: float
    budget: float  # N m
    design: Design  # certified, with the loop certificate
    reduced_peak: float  # N m, at the reduced model's root
    twin_peak: float  # N m, at W_e (the accepted twin run)
    slope: float  # d log(peak) / d log(W_e) of the reduced bracket
    evaluations: tuple[Evaluation, ...]
    twin_trajectory: Trajectory  # the paper's step on the twin at the paper's case
    twin_metrics: StepMetrics


def _peak(scenario: Scenario, name: str, W_e: float, plant_kind: str, *, horizon: float | None = None):
    d = family_design(scenario, name, W_e, certified=False)
    run = scenario
    if horizon is not None and horizon < run.duration:
        run = dataclasses.replace(run, duration=horizon)
    traj, m = step_run(run, d, plant_kind, scenario.box.paper_case(), effects=effort_effects(scenario))
    return d, traj, m


def match_design(scenario: Scenario, name: str) -> MatchedDesign:
    """Tune design ``name`` to ``budget_fraction x torque_limit`` (module docstring).

    Raises
    ------
    ParameterError
        ``comparison.<name>``: the budget is not reachable within ``W_e_bounds``
        (with the best reachable torque), or the twin misses the budget by
        more than ``acceptance``.
    """
    cmp = scenario.comparison
    budget = cmp.budget_fraction * scenario.plant.torque_limit

    def reduced_peak(W_e: float) -> float:
        return _peak(scenario, name, W_e, "reduced", horizon=cmp.tuning_horizon)[2].peak_torque_nm

    runs = {}

    def twin_peak(W_e: float) -> float:
        runs[W_e] = _peak(scenario, name, W_e, "twin")
        return runs[W_e][2].peak_torque_nm

    match = matched_point(reduced_peak, twin_peak, budget, cmp, ceiling=scenario.plant.torque_limit, name=name)
    W, root = match.W_e, match.reduced
    _, traj, m = runs[W]
    design = family_design(scenario, name, W)  # the same gains, now with both certificates
    evaluations = ([Evaluation(w, "reduced", p) for w, p in root.points]
                   + [Evaluation(w, "twin", p) for w, p in match.confirmations])
    return MatchedDesign(name=name, W_e=W, budget=budget, design=design, reduced_peak=root.peak,
                         twin_peak=match.peak, slope=root.slope, evaluations=tuple(evaluations),
                         twin_trajectory=traj, twin_metrics=m)
