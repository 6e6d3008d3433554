"""The budget search on fake effort maps: a non-monotone map is matched, a jump across the budget is judged.

The maps are plain functions ``W_e -> N m`` shaped like the measured ones
(``peak ~ W_e^0.5``), so that every branch is reached without a simulation.
"""

from __future__ import annotations

import math

import pytest

from twin.errors import ParameterError
from twin.paper.comparison.budget_search import budget_crossing, matched_point
from twin.scenario.comparison_settings import ComparisonSettings

SETTINGS = ComparisonSettings()  # tolerance 0.01, twin_tolerance 0.02, acceptance 0.03, start 4
BUDGET = 0.45  # N m
CEILING = 0.5


def rising(W: float) -> float:
    return 0.3 * (W / 4.0) ** 0.5


def dipping(W: float) -> float:
    """``rising`` less a bump centred on W_e = 11: the peak falls from 0.43 N m at 9 to 0.38 at 11, then rises."""
    return rising(W) - 0.12 * math.exp(-(math.log(W / 11.0) / 0.15) ** 2)


def _jump(size: float):
    """A map that jumps across the budget at W_e = 9: from ``(1 - size) budget`` to ``(1 + size) budget``."""
    return lambda W: BUDGET * (1 - size if W < 9.0 else 1 + size) * (W / 9.0) ** 1e-3


def _search(peak):
    s = SETTINGS
    return budget_crossing(peak, BUDGET, start=s.W_e_start, bounds=s.W_e_bounds, tolerance=s.tolerance,
                           max_evaluations=s.max_evaluations, ceiling=CEILING, name="hinf")


def test_a_monotone_map_gives_its_root_within_the_tolerance():
    r = _search(rising)
    assert abs(r.peak / BUDGET - 1) <= SETTINGS.tolerance
    assert r.W_e == pytest.approx(4.0 * (BUDGET / 0.3) ** 2, rel=2 * SETTINGS.tolerance)  # the analytic root
    assert r.slope == pytest.approx(0.5, rel=1e-9)  # the map's own exponent
    assert r.points[0][0] == SETTINGS.W_e_start


def test_a_non_monotone_map_is_matched_at_one_of_its_crossings():
    r = _search(dipping)
    ordered = sorted(r.points)
    assert any(b[1] < a[1] for a, b in zip(ordered, ordered[1:]))  # the search saw the map fall
    assert abs(dipping(r.W_e) / BUDGET - 1) <= SETTINGS.tolerance
    m = matched_point(dipping, dipping, BUDGET, SETTINGS, ceiling=CEILING, name="hinf")
    assert abs(m.peak / BUDGET - 1) <= SETTINGS.twin_tolerance and m.peak == dipping(m.W_e)


@pytest.mark.parametrize("size, accepted", [(0.8 * SETTINGS.acceptance, True), (1.25 * SETTINGS.acceptance, False)])
def test_a_jump_across_the_budget_is_accepted_only_within_the_acceptance(size, accepted):
    """No W_e is within the tolerance: the nearest point is returned and the acceptance judges it."""
    r = _search(_jump(size))
    assert abs(r.peak / BUDGET - 1) > SETTINGS.tolerance
    assert r.W_e == pytest.approx(9.0, rel=1e-3)  # closed in on the jump
    if accepted:
        m = matched_point(_jump(size), _jump(size), BUDGET, SETTINGS, ceiling=CEILING, name="hinf")
        assert SETTINGS.tolerance < abs(m.peak / BUDGET - 1) <= SETTINGS.acceptance
        assert len(m.confirmations) == SETTINGS.twin_confirmations
    else:
        with pytest.raises(ParameterError) as err:
            matched_point(_jump(size), _jump(size), BUDGET, SETTINGS, ceiling=CEILING, name="hinf")
        assert err.value.name == "comparison.hinf"
        assert "within 3 % of the budget 0.45 N m" in str(err.value) and "twin runs" in str(err.value)


def test_an_unreachable_budget_names_the_best_torque():
    with pytest.raises(ParameterError) as err:
        budget_crossing(lambda W: 0.2 * math.tanh(W), BUDGET, start=4.0, bounds=(0.05, 500.0), tolerance=0.01,
                        max_evaluations=16, ceiling=CEILING, name="robust_lq")
    assert err.value.name == "comparison.robust_lq" and "best reachable: 0.2 N m" in str(err.value)


def test_the_evaluations_are_bounded():
    """Bracketing from 0.05 takes five steps of at most x4 (root 9): three evaluations are not enough."""
    with pytest.raises(ParameterError) as err:
        budget_crossing(rising, BUDGET, start=0.05, bounds=(0.05, 500.0), tolerance=0.01, max_evaluations=3,
                        ceiling=CEILING, name="hinf")
    assert "comparison.max_evaluations = 3" in str(err.value)
