"""Effort matching: tune each design's ``W_e`` so that the paper's step peaks at the torque budget.

The map ``W_e -> peak torque`` of the paper's step at the paper's case is
evaluated on the *nonlinear* plants (dead zone, LuGre, saturation, the
sampled runtime law), never on the linearized design model:

1. **Root search on the nonlinear reduced model** (cheap: the first
   ``tuning_horizon`` seconds of the step, where the peak is; it comes within
   0.15 s for every design, measured): from ``W_e_start``, secant steps on
   ``log peak`` against ``log W_e`` (at most a factor 4 each) until two points
   bracket the budget, then regula falsi (Illinois variant) on ``log(peak / budget)`` against
   ``log W_e`` until the peak is within ``tolerance`` of the budget. Every
   evaluated point is kept; if the peaks are not increasing in ``W_e`` (by
   more than :data:`MONOTONE_SLACK`) the map is not monotone and the search
   stops with an error naming the design and the two points. If the bracket
   cannot be made within ``W_e_bounds``, the budget is not reachable: the
   error names the design and the best reachable torque.
2. **Confirmation on the twin**: the reduced model's ``W_e`` is run on the
   twin; while the twin's peak is more than ``twin_tolerance`` off the budget,
   ``W_e`` is corrected by a secant step with the slope of the reduced
   model's bracket (at most ``twin_confirmations`` twin runs of the whole
   duration, so a later peak would show there). The design is
   accepted only within ``acceptance`` of the budget on the twin.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from controllers.design import Design
from twin.errors import ParameterError
from twin.paper.comparison.family import effort_effects, family_design, family_scenario, step_run
from twin.runs.metrics import StepMetrics
from twin.runs.trajectory import Trajectory
from twin.scenario import Scenario

FIRST_SLOPE = 0.5  # d log(peak) / d log(W_e) assumed before two points are known (measured 0.45-0.55)
MIN_SLOPE = 0.05
BRACKET_FACTOR = 4.0  # largest change of W_e in one bracketing step
MONOTONE_SLACK = 0.02  # relative: a peak this much below a smaller W_e's counts as a fall
# (the peak of a quantized, sampled loop with backlash impacts wobbles by about 1 % between
# neighbouring W_e: measured on hinf_backlash near W_e = 11)


@dataclass(frozen=True)
class Evaluation:
    """One point of the map ``W_e -> peak torque``."""

    W_e: float
    plant: str  # "reduced" or "twin"
    peak_torque_nm: float

    def to_dict(self) -> dict:
        return {"W_e": self.W_e, "plant": self.plant, "peak_torque_nm": self.peak_torque_nm}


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


def _peak(scenario: Scenario, name: str, W_e: float, plant: str, *, horizon: float | None = None):
    d = family_design(scenario, name, W_e, certified=False)
    run = family_scenario(scenario, name, W_e)
    if horizon is not None and horizon < run.duration:
        run = dataclasses.replace(run, duration=horizon)
    traj, m = step_run(run, d, plant, scenario.box.paper_case(), effects=effort_effects(scenario))
    return d, traj, m


def _check_monotone(name: str, points: list[Evaluation]) -> None:
    ordered = sorted(points, key=lambda e: e.W_e)
    for a, b in zip(ordered, ordered[1:]):
        if b.peak_torque_nm < a.peak_torque_nm * (1 - MONOTONE_SLACK):
            raise ParameterError(
                f"comparison.{name}", f"W_e {a.W_e:.4g} -> {a.peak_torque_nm:.4g} N m, "
                f"{b.W_e:.4g} -> {b.peak_torque_nm:.4g} N m",
                "a peak torque increasing with W_e (the map is not monotone: no bracketed root search)")


def match_design(scenario: Scenario, name: str) -> MatchedDesign:
    """Tune design ``name`` to ``budget_fraction x torque_limit`` (module docstring).

    Raises
    ------
    ParameterError
        ``comparison.<name>``: the budget is not reachable within ``W_e_bounds``
        (with the best reachable torque), the map is not monotone, or the twin
        misses the budget by more than ``acceptance``.
    """
    cmp = scenario.comparison
    budget = cmp.budget_fraction * scenario.plant.torque_limit
    lo_bound, hi_bound = cmp.W_e_bounds
    reduced: list[Evaluation] = []

    def evaluate(W_e: float) -> float:
        if len(reduced) >= cmp.max_evaluations:
            best = min(reduced, key=lambda e: abs(e.peak_torque_nm - budget))
            raise ParameterError(f"comparison.{name}", f"{len(reduced)} evaluations",
                                 f"a root within comparison.max_evaluations = {cmp.max_evaluations} "
                                 f"(closest: {best.peak_torque_nm:.4g} N m at W_e = {best.W_e:.4g} "
                                 f"for the budget {budget:.4g} N m)")
        _, _, m = _peak(scenario, name, W_e, "reduced", horizon=cmp.tuning_horizon)
        reduced.append(Evaluation(W_e, "reduced", m.peak_torque_nm))
        _check_monotone(name, reduced)
        return m.peak_torque_nm

    # 1. bracket peak(a) < budget <= peak(b): secant steps in log-log (first slope 0.5),
    #    each at most a factor BRACKET_FACTOR, until the budget lies between two points
    W = cmp.W_e_start
    p = evaluate(W)
    slope = FIRST_SLOPE
    while True:
        below = [e for e in reduced if e.peak_torque_nm < budget]
        above = [e for e in reduced if e.peak_torque_nm >= budget]
        if below and above:
            break
        step = math.exp(math.log(budget / p) / slope)
        step = min(max(step, 1.0 / BRACKET_FACTOR), BRACKET_FACTOR)
        if above:  # aim a little below the budget, so that the next point brackets it
            step = min(step, 0.97)
        else:
            step = max(step, 1.03)
        W_next = min(max(W * step, lo_bound), hi_bound)
        if W_next == W:
            word, reach = (("best reachable", max(e.peak_torque_nm for e in reduced)) if not above
                           else ("least reachable", min(e.peak_torque_nm for e in reduced)))
            raise ParameterError(f"comparison.{name}", f"budget {budget:.4g} N m",
                                 f"a torque reachable with W_e in {list(cmp.W_e_bounds)} on the reduced "
                                 f"model ({word}: {reach:.4g} N m)")
        p_next = evaluate(W_next)
        if 0 < p < scenario.plant.torque_limit and 0 < p_next < scenario.plant.torque_limit:
            slope = max(math.log(p_next / p) / math.log(W_next / W), MIN_SLOPE)
        W, p = W_next, p_next
    # 2. regula falsi (Illinois) on log(peak / budget) over log(W_e), inside the tightest bracket
    a = max(below, key=lambda e: e.W_e)
    b = min(above, key=lambda e: e.W_e)
    xa, fa = math.log(a.W_e), math.log(a.peak_torque_nm / budget)
    xb, fb = math.log(b.W_e), math.log(b.peak_torque_nm / budget)
    root = (b.W_e, b.peak_torque_nm) if abs(fb) <= abs(fa) else (a.W_e, a.peak_torque_nm)
    side = 0
    while abs(root[1] / budget - 1) > cmp.tolerance and len(reduced) < cmp.max_evaluations:
        x = xb - fb * (xb - xa) / (fb - fa)
        W = math.exp(x)
        p = evaluate(W)
        fx = math.log(p / budget)
        if abs(fx) < abs(math.log(root[1] / budget)):
            root = (W, p)
        if fx < 0:
            xa, fa = x, fx
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            xb, fb = x, fx
            if side == 1:
                fa *= 0.5
            side = 1
    # the slope for the twin's correction: the widest unsaturated secant around the root
    # (neighbouring points are too close for the peak's wobble)
    lower = [e for e in reduced if e.peak_torque_nm < budget]
    upper = [e for e in reduced if budget <= e.peak_torque_nm < scenario.plant.torque_limit]
    slope = FIRST_SLOPE
    if lower and upper:
        e0, e1 = min(lower, key=lambda e: e.W_e), max(upper, key=lambda e: e.W_e)
        if e1.W_e > e0.W_e * 1.05:
            slope = max(math.log(e1.peak_torque_nm / e0.peak_torque_nm) / math.log(e1.W_e / e0.W_e), MIN_SLOPE)
    W_reduced, reduced_peak = root
    # 3. confirm on the twin
    twin: list[Evaluation] = []
    W = W_reduced
    best = None
    for _ in range(cmp.twin_confirmations):
        d, traj, m = _peak(scenario, name, W, "twin")
        twin.append(Evaluation(W, "twin", m.peak_torque_nm))
        if best is None or abs(m.peak_torque_nm - budget) < abs(best[3].peak_torque_nm - budget):
            best = (W, d, traj, m)
        if abs(m.peak_torque_nm / budget - 1) <= cmp.twin_tolerance:
            break
        W = W * (budget / m.peak_torque_nm) ** (1.0 / slope)
        W = min(max(W, lo_bound), hi_bound)
    W, d, traj, m = best
    if abs(m.peak_torque_nm / budget - 1) > cmp.acceptance:
        raise ParameterError(f"comparison.{name}", f"twin peak {m.peak_torque_nm:.4g} N m at W_e = {W:.4g}",
                             f"within {100 * cmp.acceptance:g} % of the budget {budget:.4g} N m after "
                             f"{len(twin)} twin runs (best reachable on the twin: {m.peak_torque_nm:.4g} N m)")
    design = family_design(scenario, name, W)  # the same gains, now with both certificates
    return MatchedDesign(name=name, W_e=W, budget=budget, design=design, reduced_peak=reduced_peak,
                         twin_peak=m.peak_torque_nm, slope=slope, evaluations=tuple(reduced + twin),
                         twin_trajectory=traj, twin_metrics=m)
