"""The search for a ``W_e`` whose peak torque equals the budget: bracket a crossing, then close in on it.

Pure: the peak torque is a callable ``W_e -> N m`` (the nonlinear reduced
model's step, or the twin's, in :mod:`twin.paper.comparison.matching`; a
fake map in the tests). The map need not be monotone: a refined family's
gains are local optima, one per member, and the peak of a sampled loop with
backlash impacts wobbles between neighbouring ``W_e``. What is promised is
*a* ``W_e`` whose peak equals the budget within the tolerance, not the unique
one (there may be several):

1. **Bracket** (:func:`budget_crossing`): from ``start``, secant steps on
   ``log peak`` against ``log W_e`` (first slope :data:`FIRST_SLOPE`, at most
   a factor :data:`BRACKET_FACTOR` each) toward the budget, until two
   evaluated points neighbouring in ``W_e`` lie on opposite sides of it (a
   crossing, rising or falling). If no crossing can be made within
   ``bounds`` the budget is not reachable.
2. **Close in**: regula falsi (Illinois variant) on ``log(peak / budget)``
   against ``log W_e`` inside the narrowest crossing, every new point
   replacing the end on its own side, so that the interval always holds a
   crossing, until a point is within ``tolerance`` or ``max_evaluations`` are
   spent; the point nearest the budget is returned. A map with a jump across
   the budget (no ``W_e`` within the tolerance) ends there with the nearest
   point: the caller's acceptance decides.
3. **Confirm** (:func:`confirm`): on a second map (the twin), secant
   corrections from the first map's ``W_e`` with its slope, until within
   ``tolerance`` or ``runs`` evaluations; the point nearest the budget is returned.
4. **Accept** (:func:`matched_point`): that point only if its peak is within
   ``acceptance`` of the budget: the promise is "a ``W_e`` whose peak equals
   the budget within the acceptance".
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from twin.errors import ParameterError
from twin.scenario.comparison_settings import ComparisonSettings

FIRST_SLOPE = 0.5  # d log(peak) / d log(W_e) assumed before two points are known (measured 0.45-0.55)
MIN_SLOPE = 0.05
BRACKET_FACTOR = 4.0  # largest change of W_e in one bracketing step

Peak = Callable[[float], float]


@dataclass(frozen=True)
class Crossing:
    """The result of the search on one map: the point nearest the budget and every point evaluated."""

    W_e: float
    peak: float  # N m at W_e
    slope: float  # d log(peak) / d log(W_e) of the widest secant across the budget (for :func:`confirm`)
    points: tuple[tuple[float, float], ...]  # (W_e, peak) in evaluation order


def _crossings(points: list[tuple[float, float]], budget: float) -> list[tuple[tuple, tuple]]:
    """Neighbouring points (in ``W_e``) on opposite sides of the budget, as (below, at or above)."""
    ordered = sorted(points)
    out = []
    for p, q in zip(ordered, ordered[1:]):
        if (p[1] < budget) != (q[1] < budget):
            out.append((p, q) if p[1] < budget else (q, p))
    return out


def _secant_slope(points: list[tuple[float, float]], budget: float, ceiling: float) -> float:
    """The widest unsaturated secant across the budget (neighbouring points are too close for the wobble)."""
    lower = [p for p in points if p[1] < budget]
    upper = [p for p in points if budget <= p[1] < ceiling]
    if lower and upper:
        (w0, p0), (w1, p1) = min(lower), max(upper)
        if w1 > w0 * 1.05:
            return max(math.log(p1 / p0) / math.log(w1 / w0), MIN_SLOPE)
    return FIRST_SLOPE


def budget_crossing(peak: Peak, budget: float, *, start: float, bounds: tuple[float, float], tolerance: float,
                    max_evaluations: int, ceiling: float, name: str) -> Crossing:
    """A ``W_e`` with ``peak(W_e)`` within ``tolerance`` of ``budget`` if the search finds one (module docstring).

    ``ceiling`` (the torque limit) marks saturated peaks, left out of the
    slopes. Raises :class:`ParameterError` ``comparison.<name>`` when no
    crossing can be bracketed within ``bounds`` (with the best reachable
    torque) or ``max_evaluations`` run out before one is.
    """
    points: list[tuple[float, float]] = []

    def evaluate(W: float) -> float:
        if len(points) >= max_evaluations:
            W0, p0 = min(points, key=lambda e: abs(e[1] - budget))
            raise ParameterError(f"comparison.{name}", f"{len(points)} evaluations",
                                 f"a root within comparison.max_evaluations = {max_evaluations} "
                                 f"(closest: {p0:.4g} N m at W_e = {W0:.4g} for the budget {budget:.4g} N m)")
        p = float(peak(W))
        points.append((W, p))
        return p

    W = start
    p = evaluate(W)
    slope = FIRST_SLOPE
    lo_bound, hi_bound = bounds
    while not _crossings(points, budget):
        above = p >= budget
        step = math.exp(math.log(budget / p) / slope)
        step = min(max(step, 1.0 / BRACKET_FACTOR), BRACKET_FACTOR)
        step = min(step, 0.97) if above else max(step, 1.03)  # aim a little past the budget
        W_next = min(max(W * step, lo_bound), hi_bound)
        if W_next == W:
            word, reach = (("least reachable", min(e[1] for e in points)) if above
                           else ("best reachable", max(e[1] for e in points)))
            raise ParameterError(f"comparison.{name}", f"budget {budget:.4g} N m",
                                 f"a torque reachable with W_e in {list(bounds)} on the reduced "
                                 f"model ({word}: {reach:.4g} N m)")
        p_next = evaluate(W_next)
        if 0 < p < ceiling and 0 < p_next < ceiling:
            slope = max(math.log(p_next / p) / math.log(W_next / W), MIN_SLOPE)
        W, p = W_next, p_next
    # the narrowest crossing; the Illinois regula falsi keeps one end on each side
    a, b = min(_crossings(points, budget), key=lambda ab: abs(math.log(ab[1][0] / ab[0][0])))
    xa, fa = math.log(a[0]), math.log(a[1] / budget)
    xb, fb = math.log(b[0]), math.log(b[1] / budget)
    side = 0

    def nearest():
        return min(points, key=lambda e: abs(math.log(e[1] / budget)))

    while abs(nearest()[1] / budget - 1) > tolerance and len(points) < max_evaluations:
        x = xb - fb * (xb - xa) / (fb - fa)
        fx = math.log(evaluate(math.exp(x)) / budget)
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
    W, p = nearest()
    return Crossing(W_e=W, peak=p, slope=_secant_slope(points, budget, ceiling), points=tuple(points))


def confirm(peak: Peak, budget: float, *, start: float, slope: float, bounds: tuple[float, float],
            tolerance: float, runs: int) -> tuple[list[tuple[float, float]], tuple[float, float]]:
    """Secant corrections of ``W_e`` on ``peak`` from ``start``: every (W_e, peak) run and the nearest the budget."""
    points: list[tuple[float, float]] = []
    W = start
    for _ in range(runs):
        p = float(peak(W))
        points.append((W, p))
        if abs(p / budget - 1) <= tolerance:
            break
        W = min(max(W * (budget / p) ** (1.0 / slope), bounds[0]), bounds[1])
    return points, min(points, key=lambda e: abs(e[1] - budget))


@dataclass(frozen=True)
class Match:
    """The accepted ``W_e``: the search on the first map, the confirmation runs on the second."""

    reduced: Crossing
    confirmations: tuple[tuple[float, float], ...]  # (W_e, peak) on the second map, in run order
    W_e: float
    peak: float  # N m on the second map at W_e


def matched_point(reduced: Peak, twin: Peak, budget: float, settings: ComparisonSettings, *, ceiling: float,
                  name: str) -> Match:
    """Search on ``reduced``, confirm on ``twin``, accept within ``settings.acceptance`` (module docstring).

    Raises :class:`ParameterError` ``comparison.<name>`` as
    :func:`budget_crossing` does, or when the twin's nearest peak misses the
    budget by more than the acceptance.
    """
    s = settings
    root = budget_crossing(reduced, budget, start=s.W_e_start, bounds=s.W_e_bounds, tolerance=s.tolerance,
                           max_evaluations=s.max_evaluations, ceiling=ceiling, name=name)
    runs, (W, peak) = confirm(twin, budget, start=root.W_e, slope=root.slope, bounds=s.W_e_bounds,
                              tolerance=s.twin_tolerance, runs=s.twin_confirmations)
    if abs(peak / budget - 1) > s.acceptance:
        raise ParameterError(f"comparison.{name}", f"twin peak {peak:.4g} N m at W_e = {W:.4g}",
                             f"within {100 * s.acceptance:g} % of the budget {budget:.4g} N m after "
                             f"{len(runs)} twin runs (best reachable on the twin: {peak:.4g} N m)")
    return Match(reduced=root, confirmations=tuple(runs), W_e=W, peak=peak)
