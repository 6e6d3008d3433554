"""The mismatch budget: each entry is zero with its effect off and non-zero with it on."""

from __future__ import annotations

import dataclasses
import math

import pytest

from twin.design.designs import design_one
from twin.scenario import Scenario
from twin.validation.budget import CONFIGS, ENTRIES, compute_budget

# its module-scoped fixtures are built once: the whole file runs on one xdist worker (pyproject.toml)
pytestmark = pytest.mark.xdist_group("validation_budget")

# A run where every effect acts: a 6 rad step saturates the 0.5 N m motor, a 2 ms controller
# period makes the sampling visible; 0.6 s covers the transient through the backlash.
ACTIVE = dataclasses.replace(Scenario(duration=0.6), reference=6.0, control_period=2e-3)
# "Zero" and "non-zero" in encoder counts (16000 per turn, ECP 220), not in the code's settings:
# with the effect off the twin (MuJoCo's Euler step) and the reduced model (RK4) differ
# only by their integrators, within two counts on this saturating 6 rad step (measured
# 5.9e-4 rad); an effect on must move the load by at least a quarter count.
COUNT = 2 * math.pi / 16000  # rad
TOLERANCE = 2 * COUNT
RESOLVED = COUNT / 4


@pytest.fixture(scope="module")
def budget():
    designs = {"robust_lq": design_one(Scenario(), "robust_lq")}
    return compute_budget(ACTIVE, designs)


def test_every_entry_is_zero_with_its_effect_off(budget):
    """The twin with the entry's effect off matches the entry's reference within the consistency tolerance."""
    for entry in budget["entries"]:
        if entry["residual_effects"] is None:
            continue
        for case, cell in entry["results"]["robust_lq"].items():
            assert cell["residual"] is not None, (entry["name"], case)
            assert cell["residual"]["max_rad"] <= TOLERANCE, (entry["name"], case, cell["residual"])


def test_every_entry_is_non_zero_with_its_effect_on(budget):
    """Switching the effect on changes the twin's load angle by more than a quarter count at some case,
    and moves its gap to the reference away from the effect-off residual."""
    for entry in budget["entries"]:
        cells = entry["results"]["robust_lq"].values()
        assert all(c["on"] is not None for c in cells), entry["name"]
        if entry["residual_effects"] is None:
            assert max(c["on"]["max_rad"] for c in cells) > TOLERANCE  # the nonlinear reduced model's gap
            continue
        assert max(c["shift"]["max_rad"] for c in cells) >= RESOLVED, entry["name"]
        assert any(c["on"]["max_rad"] != c["residual"]["max_rad"] for c in cells), entry["name"]


def test_entries_cover_every_effect_alone_and_together(budget):
    effects = set(vars(CONFIGS["none"]))
    single = {e.name for e in ENTRIES if e.single}
    assert single == effects
    for e in ENTRIES:  # each single entry switches its own effect on, relative to its off configuration
        if e.single:
            on, off = vars(CONFIGS[e.on]), vars(CONFIGS[e.off])
            assert {k for k in on if on[k] != off[k]} == {e.name}
    assert all(vars(CONFIGS["all"]).values())
    assert budget["dominant"]["robust_lq"] in single


def test_each_entry_s_shift_is_against_the_twin_its_residual_measures(budget):
    """The shift (twin with the effect on minus the twin with it off) and the two mismatches to the one
    reference obey the triangle inequality, sample by sample and so in their maxima:
    ``|on - residual| <= shift <= on + residual`` (the off twin's instants include the on twin's).
    A shift taken against another twin than the residual's (one with more effects removed) breaks it."""
    for entry in budget["entries"]:
        if entry["residual_effects"] is None:
            continue
        for case, cell in entry["results"]["robust_lq"].items():
            on, residual, shift = (cell[k]["max_rad"] for k in ("on", "residual", "shift"))
            slack = 1e-12 * max(on, residual)
            assert on - residual - slack <= shift <= on + residual + slack, (entry["name"], case, on, residual, shift)
