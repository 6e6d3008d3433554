"""The backlash's cost is measured against a run that really has the backlash closed.

The comparison (``case_run_task(..., backlash_closed=True)``) and ``reproduce``'s backlash
costs (:func:`twin.paper.reproduce.backlash_costs`) each compare a run with the backlash
against "the same plant with the backlash removed". A reference that forgot to remove it
would be the run itself, and every cost zero. Here the reference is checked on its own
trajectory: its ``backlash_angle`` stays at 0 (the twin's slack hinge engaged, the reduced
model without its dead zone), while the run with the backlash crosses the backlash (its
``backlash_angle`` reaches the half-width ``alpha``), and the two load angles part by more
than half the half-width: from rest in the middle of the backlash, the closed plant's load moves
at once while the other's waits for the drive to take up the lost motion.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import twin.paper.reproduce as reproduce_module
from twin.design.designs import design_one
from twin.paper.comparison.front import case_run_task
from twin.runs.folder import RunKey
from twin.runs.metrics import trajectory_metrics
from twin.scenario import Scenario

# its module-scoped fixtures are built once: the whole file runs on one xdist worker (pyproject.toml)
pytestmark = pytest.mark.xdist_group("backlash_reference_runs")

# 0.6 s of the paper's step: the transient through the backlash (0.14 s of twin, 0.06 s of reduced model a run)
SCENARIO = Scenario(duration=0.6)
ALPHA = SCENARIO.plant.backlash


@pytest.fixture(scope="module")
def design():
    return design_one(Scenario(), "robust_lq")


def _parted(a, b) -> float:
    return float(np.abs(np.asarray(a.theta_l) - np.asarray(b.theta_l)).max())


@pytest.mark.parametrize("exact_angles", [True, False], ids=["exact-angles", "quantized"])
def test_the_comparison_s_backlash_closed_run_never_enters_the_backlash(design, exact_angles):
    case = SCENARIO.box.paper_case()
    closed, _ = case_run_task(SCENARIO, design, case, True, exact_angles)
    with_backlash, _ = case_run_task(SCENARIO, design, case, False, exact_angles)
    assert np.abs(np.asarray(closed.backlash_angle)).max() == 0.0  # the slack hinge engaged throughout
    assert np.abs(np.asarray(with_backlash.backlash_angle)).max() >= 0.95 * ALPHA  # the backlash is crossed
    assert _parted(with_backlash, closed) > 0.5 * ALPHA


def test_reproduce_s_backlash_costs_are_against_runs_with_the_backlash_closed(design, monkeypatch):
    """Both plants: the reference runs ``backlash_costs`` makes (seen by wrapping its ``run_closed_loop``)
    never enter the backlash, and the costs it reports are those of the two trajectories, recomputed here."""
    case = SCENARIO.box.paper_case()
    run = reproduce_module.run_closed_loop
    full = {pk: run(scenario=SCENARIO, design=design, plant_kind=pk, case=case) for pk in ("twin", "reduced")}
    trajectories = {RunKey("robust_lq", pk, case.name): t for pk, t in full.items()}
    metrics = {k: trajectory_metrics(t) for k, t in trajectories.items()}
    seen, asked = {}, {}

    def spy(**kwargs):
        out = run(**kwargs)
        seen[kwargs["plant_kind"]], asked[kwargs["plant_kind"]] = out, kwargs
        return out

    monkeypatch.setattr(reproduce_module, "run_closed_loop", spy)
    costs = reproduce_module.backlash_costs(SCENARIO, {"robust_lq": design}, trajectories, metrics, case=case)
    assert set(seen) == {"twin", "reduced"}
    for pk, shut in seen.items():
        assert np.abs(np.asarray(shut.backlash_angle)).max() == 0.0, pk
        assert np.abs(np.asarray(full[pk].backlash_angle)).max() >= 0.95 * ALPHA, pk
        b = costs[pk]["robust_lq"]
        deviation = np.asarray(full[pk].theta_l) - np.asarray(shut.theta_l)
        assert b["max_deviation_rad"] == pytest.approx(np.abs(deviation).max(), rel=1e-12) and \
            b["max_deviation_rad"] > 0.5 * ALPHA, (pk, b)
        assert b["rms_deviation_rad"] == pytest.approx(np.sqrt(np.mean(deviation ** 2)), rel=1e-12)
        assert b["iae_backlash_closed"] == pytest.approx(trajectory_metrics(shut).iae, rel=1e-12)
        assert b["iae_backlash_closed"] != b["iae_with_backlash"], (pk, b)
    # the backlash removed and nothing else: the twin keeps the scenario's other effects, the reduced
    # model its LuGre mode and its parameters
    assert asked["twin"]["effects"] == dataclasses.replace(SCENARIO.effects, physical_backlash=False)
    assert asked["reduced"]["scenario"] == dataclasses.replace(
        SCENARIO, reduced=dataclasses.replace(SCENARIO.reduced, dead_zone=False))
