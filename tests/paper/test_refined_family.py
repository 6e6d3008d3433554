"""The refined family is continuous in its knob: neighbouring W_e end at neighbouring optima.

The matching searches the family by W_e; a refinement that stops early at one member
makes the map from W_e to the design jump. Measured on the sampled-loop refinement of
``hinf_backlash`` (the effort-matched family of the paper's scenario): with 6 halvings of the
proximal weight the member at W_e 20.2 stopped after 14 steps at 4.48 while 20.15 reached 3.97.
"""

from __future__ import annotations

import pytest

from twin.paper.comparison.family import family_design
from twin.scenario import Scenario


def test_neighbouring_members_of_the_refined_family_end_at_neighbouring_optima():
    s = Scenario()
    assert s.design.hinf_backlash.objective_loop == "sampled" and s.comparison.synthesis == "refined"
    worst = {W_e: family_design(s, "hinf_backlash", W_e, certified=False).synthesis_record
             for W_e in (20.15, 20.2)}
    for r in worst.values():
        assert r.refinement_accepted and r.objective_worst < 0.75 * r.lmi_objective_worst
    assert worst[20.2].objective_worst == pytest.approx(worst[20.15].objective_worst, rel=0.01)
