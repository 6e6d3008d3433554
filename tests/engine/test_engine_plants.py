"""The plant interface: both plants answer the same four calls, and a hold records what record() reads."""

from __future__ import annotations

import math

import pytest

from twin.engine.loop import PlantKind
from twin.engine.plants import open_plant
from twin.scenario import Scenario

SCENARIO = Scenario(duration=0.05)


@pytest.mark.parametrize("kind", list(PlantKind))
def test_a_hold_records_the_state_it_starts_from_bit_for_bit(kind):
    """``hold(tau, n)`` returns ``record(tau)`` of the state before its steps, exactly, then moves the plant."""
    plant = open_plant(kind, SCENARIO, SCENARIO.box.paper_case(), SCENARIO.effects)
    assert plant.state() == (0.0, 0.0, 0.0, 0.0) and plant.fault() is None
    for tau in (0.3, 0.3, -0.2, 0.05):  # a start-up, a reversal: the friction and the gap change
        before = plant.state()
        recorded = plant.record(tau)
        assert plant.state() == before  # reading changes nothing
        held = plant.hold(tau, SCENARIO.control_substeps)
        assert held == recorded and held[0] == tau and all(math.isfinite(v) for v in held)
        assert plant.state() != before
    assert plant.state()[2] != 0.0 and plant.fault() is None
